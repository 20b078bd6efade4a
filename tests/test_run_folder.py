"""An output folder holds one run (issue #21): a run into a folder holding an earlier run replaces all
of it (results, summary, FMUs, extracted system, figures, animation) and leaves alone, saying so, what
a user put there that no run writes; a refused run leaves the earlier run as it was."""

from __future__ import annotations

import json
from pathlib import Path

from uvms.orchestration.cli import main
from uvms.orchestration.cosim.ssp import EXTRACTED_MARK
from uvms.orchestration.run.folder import replace_earlier_run

EARLIER = ("results.csv", "results.parquet", "summary.json", "fig3_tasks.png", "fig4_actuators.png", "figures.md",
           "outputs_12.png", "body_sequence.png", "motion.gif", "motion.mp4", "viewer.html", "frame.png")


def _earlier_run(out: Path) -> None:
    out.mkdir(parents=True)
    for name in EARLIER:
        (out / name).write_text("of the earlier run\n")
    (out / "summary.json").write_text(json.dumps({"complete": True, "stop_s": 40.0}))
    (out / "fmus").mkdir()
    (out / "fmus" / "UVMSPlant_aiauv.fmu").write_text("earlier\n")
    (out / "system").mkdir()
    (out / "system" / EXTRACTED_MARK).write_text("")
    (out / "notes.txt").write_text("mine\n")  # the user's: no run writes these
    (out / "mine").mkdir()
    (out / "mine" / "results.csv").write_text("mine too\n")


def test_a_run_replaces_every_file_of_the_earlier_run_and_says_what_it_left(tmp_path, capsys):
    out = tmp_path / "out"
    _earlier_run(out)
    assert main(["simulate", "paper", "--stop", "0.2", "--out", str(out), "--no-feasibility-check"]) == 0
    err = capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["mine", "notes.txt", "results.csv", "results.parquet",
                                                    "summary.json"]
    assert json.loads((out / "summary.json").read_text())["stop_s"] == 0.2
    assert (out / "notes.txt").read_text() == "mine\n" and (out / "mine" / "results.csv").read_text() == "mine too\n"
    assert f"note: {out}: left 2 entries that no run writes: mine, notes.txt\n" in err


def test_a_refused_run_leaves_the_earlier_run_whole(tmp_path, capsys):
    out = tmp_path / "out"
    _earlier_run(out)
    before = sorted(p.name for p in out.rglob("*"))
    assert main(["simulate", "paper", "--stop", "0.055", "--out", str(out)]) == 2
    assert sorted(p.name for p in out.rglob("*")) == before
    assert "left" not in capsys.readouterr().err


def test_files_given_to_the_run_stay_even_inside_the_folders_a_run_writes(tmp_path):
    """A plant FMU given from OUT/fmus is the new run's: it stays, the earlier run's other FMUs go."""
    out = tmp_path / "out"
    _earlier_run(out)
    given = out / "fmus" / "MyPlant.fmu"
    given.write_text("given\n")
    (out / "fmus" / ".staging-1").mkdir()  # hidden: the run's own staging
    left = replace_earlier_run(out, keep=[given])
    assert left == ["mine", "notes.txt"]
    assert sorted(p.name for p in (out / "fmus").iterdir()) == [".staging-1", "MyPlant.fmu"]
    assert sorted(p.name for p in out.iterdir()) == ["fmus", "mine", "notes.txt"]


def test_a_system_folder_this_tool_did_not_extract_is_the_users(tmp_path):
    out = tmp_path / "out"
    (out / "system").mkdir(parents=True)
    (out / "system" / "my.ssd").write_text("")
    assert replace_earlier_run(out) == ["system"] and (out / "system" / "my.ssd").exists()
