"""Progress reporting for long runs (rich), silenced with ``--quiet`` or off a terminal's wishes.

Solvers receive a :class:`Progress` and call ``with progress.task(name, total) as advance:``;
``advance(n=1)`` moves the bar. A quiet instance costs nothing.
"""

from __future__ import annotations

import contextlib
from typing import Callable, Iterator


class Progress:
    def __init__(self, quiet: bool = False) -> None:
        self.quiet = quiet

    @contextlib.contextmanager
    def task(self, description: str, total: float | None) -> Iterator[Callable[..., None]]:
        if self.quiet:
            yield lambda n=1, **_: None
            return
        from rich.progress import BarColumn, MofNCompleteColumn, Progress as RichProgress
        from rich.progress import TextColumn, TimeElapsedColumn, TimeRemainingColumn

        columns = (
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TextColumn("eta"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[info]}"),
        )
        with RichProgress(*columns, transient=False) as bar:
            task_id = bar.add_task(description, total=total, info="")

            def advance(n: float = 1, info: str | None = None) -> None:
                if info is None:
                    bar.advance(task_id, n)
                else:
                    bar.update(task_id, advance=n, info=info)

            yield advance

    def message(self, text: str) -> None:
        if not self.quiet:
            from rich.console import Console

            Console(stderr=True).print(text)
