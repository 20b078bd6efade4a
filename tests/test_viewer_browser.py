"""viewer.html in a real browser: Debian's chromium, headless, driven by selenium through Debian's
chromium-driver (.ci/run installs both). The page must draw the body (not a blank canvas), play
(the time advances, pause stops it) and fetch nothing from any network."""

from __future__ import annotations

import io
import shutil
import tempfile
import time

import numpy as np
import pytest

from uvms.controller.scenario import load_scenario
from uvms.orchestration.cli import main
from uvms.orchestration.run.simulate import simulate

CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")
BODY = np.array([140, 140, 140])  # the body's grey, #8c8c8c
PANE = np.array([244, 244, 244])  # the scene's background, #f4f4f4


def _browser():
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (pip install -e '.[test]')")
    if CHROMIUM is None or DRIVER is None:
        pytest.skip("no browser to test viewer.html in: install Debian's chromium and chromium-driver "
                    "(apt-get install chromium chromium-driver; .ci/run does)")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    profile = tempfile.mkdtemp(prefix="uvms-chromium-")
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run", "--window-size=1000,760",
                 "--use-angle=swiftshader", "--enable-unsafe-swiftshader",  # WebGL in software, no GPU
                 f"--user-data-dir={profile}"):
        options.add_argument(flag)
    return webdriver.Chrome(service=Service(DRIVER), options=options), profile


def _wait(driver, script: str, timeout: float = 20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = driver.execute_script(script)
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for: {script}")


def test_the_viewer_draws_the_body_and_plays_in_chromium(tmp_path):
    from PIL import Image
    from selenium.webdriver.common.by import By

    simulate(load_scenario("paper"), tmp_path, stop=3.0, feasibility=False)
    assert main(["animate", str(tmp_path), "--format", "gif", "--fps", "2"]) == 0
    driver, profile = _browser()
    try:
        driver.get((tmp_path / "viewer.html").as_uri())
        _wait(driver, "return window.uvmsViewer && window.uvmsViewer.ready")
        shot = np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB")).astype(int)
        (tmp_path / "viewer.png").write_bytes(driver.get_screenshot_as_png())
        body = (np.abs(shot[:, 200:] - BODY).max(axis=2) <= 10).sum()  # right of the legend: the 3-D scene
        assert body > 400, f"the body is not drawn ({body} body-coloured pixels; screenshot {tmp_path / 'viewer.png'})"
        assert len(np.unique(shot.reshape(-1, 3), axis=0)) > 50  # not a blank canvas
        plot = driver.execute_script("return document.getElementById('plot').getBoundingClientRect().height")
        pane = (np.abs(shot[: int(plot)] - PANE).max(axis=2) <= 3).mean()  # the 3-D scene's background panes
        assert pane > 0.22, f"the scene's panes cover {pane:.0%} of the plot (15 % with the camera of old)"
        assert driver.execute_script("return window.uvmsViewer.time") == 0.0
        driver.find_element(By.ID, "play").click()
        _wait(driver, "return window.uvmsViewer.time > 0.3", timeout=15)
        label = driver.find_element(By.ID, "time").text
        assert label.startswith("t = ") and float(label.split()[2]) > 0.3
        driver.find_element(By.ID, "play").click()  # pause
        _wait(driver, "return !window.uvmsViewer.playing && document.getElementById('play').textContent == 'Play'")
        paused = driver.execute_script("return window.uvmsViewer.time")
        time.sleep(0.6)
        assert driver.execute_script("return window.uvmsViewer.time") == paused
        after = np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB")).astype(int)
        assert np.abs(after - shot).sum() > 0  # the picture changed with the time
        fetched = driver.execute_script("return performance.getEntriesByType('resource').map(e => e.name)")
        assert fetched == [], fetched  # nothing loaded from anywhere
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        assert not errors, errors
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
