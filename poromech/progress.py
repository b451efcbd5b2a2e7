"""Progress reporting for long runs, silenced with ``--quiet``.

Solvers receive a :class:`Progress` and call ``with progress.task(name, total) as advance:``;
``advance(n=1, info=None)`` moves the task on. On a terminal the task is a rich bar whose columns
stay legible in 80 columns (long descriptions and infos are cut with an ellipsis); off a terminal
(a CI log, ``nohup``, a pipe) it is a plain line on stderr at the start, whenever another tenth of
the task is done (at most one a second) or ``interval_s`` seconds have passed, and at the end, flushed at once so that a
log file shows the run while it goes on. A quiet instance costs nothing.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from typing import Callable, Iterator, TextIO


def _clock(seconds: float) -> str:
    minutes, secs = divmod(int(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}"


class _PlainLines:
    """One task reported as plain lines (see the module's docstring)."""

    def __init__(self, description: str, total: float | None, stream: TextIO, interval_s: float) -> None:
        self.description, self.total, self.stream, self.interval_s = description, total, stream, interval_s
        self.done = 0.0
        self.info = ""
        self.started = self.last_line = time.monotonic()
        self.last_tenth = 0
        self._line("started")

    def _line(self, state: str = "") -> None:
        elapsed = time.monotonic() - self.started
        if state == "started":
            text = "started" + (f", {self.total:g} to do" if self.total else "")
        elif self.total:
            fraction = min(self.done / self.total, 1.0)
            eta = f", eta {_clock(elapsed * (1 - fraction) / fraction)}" if 0 < fraction < 1 else ""
            text = f"{self.done:g}/{self.total:g} ({fraction:.0%}), {_clock(elapsed)}{eta}"
        else:
            text = f"{self.done:g} done, {_clock(elapsed)}"
        info = f"; {self.info}" if self.info and state != "started" else ""
        suffix = " (done)" if state == "done" else ""
        print(f"poromech: {self.description}: {text}{info}{suffix}", file=self.stream, flush=True)
        self.last_line = time.monotonic()

    def advance(self, n: float = 1, info: str | None = None) -> None:
        self.done += n
        if info is not None:
            self.info = info
        tenth = int(10 * self.done / self.total) if self.total else 0
        since = time.monotonic() - self.last_line
        if (tenth > self.last_tenth and since >= 1.0) or since >= self.interval_s:
            self.last_tenth = max(tenth, self.last_tenth)
            if not (self.total and self.done >= self.total):
                self._line()

    def finish(self, ok: bool = True) -> None:
        if ok:
            self._line("done")


class _QuietTask:
    def advance(self, n: float = 1, info: str | None = None) -> None:
        pass

    def finish(self, ok: bool = True) -> None:
        pass


class _RichTask:
    """One row of a :class:`Progress`'s shared rich display."""

    def __init__(self, owner: "Progress", description: str, total: float | None) -> None:
        self.owner = owner
        self.bar = owner._display()
        self.task_id = self.bar.add_task(description, total=total, info="")
        self.outermost = owner._rows == 1

    def advance(self, n: float = 1, info: str | None = None) -> None:
        with self.owner._lock:
            if info is None:
                self.bar.advance(self.task_id, n)
            else:
                self.bar.update(self.task_id, advance=n, info=info)

    def finish(self, ok: bool = True) -> None:
        with self.owner._lock:
            if not self.outermost:  # a finished inner row (a case of a study) leaves one line and its place
                task = next(t for t in self.bar.tasks if t.id == self.task_id)
                info = f"; {task.fields['info']}" if task.fields.get("info") else ""
                state = "done" if ok else "stopped"
                self.bar.console.print(f"{task.description}: {state} after {_clock(task.elapsed or 0.0)}{info}")
                self.bar.remove_task(self.task_id)
            self.owner._release()


class Progress:
    """Progress of long runs: rich bars on a terminal, plain timestamped lines every ``interval_s``
    seconds off one (logs, CI), nothing when ``quiet``.

    Tasks may nest and run side by side (a study's total and the bar of each running case): on a
    terminal they are rows of one display, which lasts as long as the outermost task."""

    def __init__(self, quiet: bool = False, plain: bool | None = None, interval_s: float = 10.0,
                 stream: TextIO | None = None) -> None:
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.plain = (not self.stream.isatty()) if plain is None else plain
        self.interval_s = interval_s
        self._lock = threading.RLock()  # rows may be added from another thread (a cluster's progress events)
        self._bar = None
        self._rows = 0

    def start(self, description: str, total: float | None):
        """A task of ``total`` units (None: unknown) that the caller ends: its ``advance(n=1,
        info=None)`` moves it on, ``finish(ok=True)`` ends it. :meth:`task` is the context form."""
        if self.quiet:
            return _QuietTask()
        if self.plain:
            return _PlainLines(description, total, self.stream, self.interval_s)
        with self._lock:
            return _RichTask(self, description, total)

    @contextlib.contextmanager
    def task(self, description: str, total: float | None) -> Iterator[Callable[..., None]]:
        """A context giving ``advance(n=1, info=None)`` for a task of ``total`` units (None:
        unknown), shown as a bar or as plain lines."""
        task = self.start(description, total)
        ok = False
        try:
            yield task.advance
            ok = True
        finally:
            task.finish(ok)

    def _display(self):
        if self._bar is None:
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, Progress as RichProgress
            from rich.progress import TextColumn, TimeElapsedColumn, TimeRemainingColumn
            from rich.table import Column

            columns = (
                TextColumn("[bold]{task.description}", table_column=Column(no_wrap=True, overflow="ellipsis", max_width=24)),
                BarColumn(bar_width=16),
                MofNCompleteColumn(table_column=Column(no_wrap=True)),
                TimeElapsedColumn(),
                TextColumn("eta"),
                TimeRemainingColumn(),
                TextColumn("{task.fields[info]}", table_column=Column(no_wrap=True, overflow="ellipsis", ratio=1, min_width=0)),
            )
            self._bar = RichProgress(*columns, transient=False, console=Console(file=self.stream), expand=True)
            self._bar.start()
        self._rows += 1
        return self._bar

    def _release(self) -> None:
        self._rows -= 1
        if self._rows == 0:
            self._bar.stop()
            self._bar = None

    def message(self, text: str) -> None:
        """A one-line message beside the bars (or a plain line)."""
        if self.quiet:
            return
        if self.plain:
            print(f"poromech: {text}", file=self.stream, flush=True)
            return
        with self._lock:
            if self._bar is not None:
                self._bar.console.print(text)
                return
        from rich.console import Console

        Console(file=self.stream).print(text)
