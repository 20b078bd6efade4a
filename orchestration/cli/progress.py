"""What the CLI shows on stderr while a command works: the bar of a run (simulated time, real-time
factor), of a study (points), of a picture (frames). On a terminal only, so that a script reading
stderr still gets one line per error."""

from __future__ import annotations

import logging
import sys
import time

import click


class Notice(logging.Handler):
    """A notice of the library as a plain line on stderr (what a run left in its folder, say)."""

    def __init__(self, always: bool, prefix: str = ""):
        super().__init__()
        self.always, self.prefix = always, prefix

    def emit(self, record: logging.LogRecord) -> None:
        if self.always or sys.stderr.isatty():
            click.echo(self.prefix + record.getMessage(), err=True)


class Progress:
    """A progress bar of a run (simulated time, real-time factor) on a terminal only. It starts with the
    run's loop (its first report), so its elapsed time, speed and ETA are the loop's, not the setup's."""

    def __init__(self, total: float):
        self.total, self.bar, self.t0 = total, None, time.perf_counter()

    def __enter__(self):
        return self

    def _start(self, total: float) -> None:
        from tqdm import tqdm

        self.t0 = time.perf_counter()
        self.bar = tqdm(total=total or self.total, unit="s", unit_scale=False, file=sys.stderr, delay=0.5,
                        bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s sim [{elapsed}<{remaining}{postfix}]")

    def __call__(self, t: float, total: float) -> None:
        if self.bar is None:
            if not sys.stderr.isatty():
                return
            self._start(total)
        if total and self.bar.total != total:
            self.bar.total = total
        if t - self.bar.n >= 0.1 or t >= total:
            wall = time.perf_counter() - self.t0
            self.bar.update(t - self.bar.n)
            self.bar.set_postfix_str(f"RTF {t / wall:.1f}" if wall > 0 else "", refresh=False)

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()
        return False


class Points(Progress):
    """The progress bar of a study: points finished out of those to run, with the ok / failed counts."""

    def __enter__(self):
        if sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=self.total, unit="point", file=sys.stderr, delay=1.0,
                            bar_format="{l_bar}{bar}| {n}/{total} points [{elapsed}<{remaining}{postfix}]")
        return self

    def __call__(self, done: int, total: int, counts: dict) -> None:
        if self.bar is None:
            return
        if self.bar.total != total:
            self.bar.total = total
        self.bar.update(done - self.bar.n)
        self.bar.set_postfix_str(f"ok {counts['ok']}, failed {counts['failed']}"
                                 + (f", lost {counts['lost']}" if counts["lost"] else ""))


class Bar:
    """A progress bar of ``total`` steps (frames, joints, cases) on a terminal only: ``bar(done, total)``."""

    def __init__(self, unit: str, delay: float = 1.0):
        self.unit, self.delay, self.bar = unit, delay, None

    def __enter__(self):
        return self

    def __call__(self, done: int, total: int) -> None:
        if self.bar is None and sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, unit=self.unit, file=sys.stderr, delay=self.delay, leave=False)
        if self.bar is not None:
            self.bar.update(done - self.bar.n)

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()
        return False


class Status:
    """A line on stderr for each phase a command enters (uvms.common.phases: "building the FMUs ..."),
    on a terminal only (or with -v): no step of a command is silent for long."""

    def __init__(self):
        self.always = False
        self.installed = False

    def install(self, always: bool) -> None:
        from uvms.common import phases

        self.always = always
        if not self.installed:
            phases.listen(self)
            self.installed = True

    def __call__(self, what: str) -> None:
        if self.always or sys.stderr.isatty():
            click.echo(f"{what} ...", err=True)


STATUS = Status()
