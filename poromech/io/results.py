"""The result directory: the contract between a run and the tools that read it.

Layout (every file written atomically)::

    DIR/summary.json        version, kind, wall time, key figures, SHA-256 of scenario.toml
    DIR/scenario.toml       the fully resolved scenario, so the run can be repeated exactly
    DIR/*.csv               curves; every column name carries its unit (``_Pa``, ``_m``, ``_s``)
    DIR/fields/*.vtu        fields for ParaView, with DIR/fields/series.pvd as the time series
    DIR/figures/*.png       matplotlib figures
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import tempfile
import textwrap
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from .atomic import TEMPORARY_PREFIX, OutputError, remove_temporaries, write_text, write_with


class ResultDirectoryError(OutputError):
    """The result directory cannot be used (holds a complete run, is not a directory, cannot be
    written); the message names it."""


def is_complete(path: str | Path) -> bool:
    """Whether ``path`` holds a complete run: ``summary.json`` is written last."""
    return (Path(path) / "summary.json").is_file()


def holds_unfinished_run(path: str | Path) -> bool:
    """Whether ``path`` holds a run that started (``scenario.toml``) and did not complete."""
    return (Path(path) / "scenario.toml").is_file() and not is_complete(path)


def prepare_directory(path: str | Path, overwrite: bool) -> Path:
    """Create ``path`` (or reuse it) for a new run and check that it can be written.

    The rule: a directory that holds a complete run (``summary.json``) is replaced only with
    ``overwrite``; one that holds an unfinished poromech run (``scenario.toml``, no summary, e.g.
    a run that failed or was killed) is reused without it, its checkpoints removed (the new run
    starts afresh; ``--resume`` continues the old one instead); any other non-empty directory is
    refused. Old files stay until each is replaced by its new version, so an interrupted run
    leaves a readable directory rather than an empty one."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ResultDirectoryError(f"result path {path} exists and is not a directory")
    if path.is_dir() and any(path.iterdir()) and not overwrite:
        if is_complete(path):
            raise ResultDirectoryError(f"result directory {path} holds a complete run; pass --overwrite to replace its files")
        if not holds_unfinished_run(path):
            raise ResultDirectoryError(f"result directory {path} exists, is not empty and is not a poromech result "
                                       "directory; choose another --out, or pass --overwrite")
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=path, prefix=TEMPORARY_PREFIX)
        probe.close()
    except OSError as exc:
        raise ResultDirectoryError(f"result directory {path} cannot be written: {exc.strerror or exc}") from None
    for stale in (path / "checkpoints").glob("*.npz"):
        stale.unlink()
    remove_temporaries(path)
    return path


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot serialise {type(value).__name__} to JSON")


def _non_finite(value: Any) -> bool:
    return isinstance(value, (float, np.floating)) and not math.isfinite(value)


def _clean_json(value: Any) -> Any:
    """Strict JSON: a non-finite float becomes null, and a mapping gains ``KEY_note`` beside
    each key whose value is (or holds) one, saying what it was."""
    if _non_finite(value):
        return None
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, Mapping):
        cleaned: dict[str, Any] = {}
        for key, item in value.items():
            cleaned[key] = _clean_json(item)
            flat = np.asarray(item, dtype=object).ravel() if isinstance(item, (list, tuple, np.ndarray)) else [item]
            bad = [v for v in flat if _non_finite(v)]
            if bad:
                cleaned[f"{key}_note"] = f"not finite ({', '.join(sorted({str(float(v)) for v in bad}))}): written as null"
        return cleaned
    if isinstance(value, (list, tuple)):
        return [_clean_json(v) for v in value]
    return value


def _wrap_titles(fig: Any) -> None:
    """Breaks each axes title that would run off the figure into lines that fit: constrained
    layout makes room for more lines but not for a line wider than the figure. A title is
    centred on its axes, so it fits when it is no wider than twice the axes' centre's distance
    to the nearer edge of the figure, measured after one pass of the layout (which lays out the
    text, not the whole figure)."""
    titled = [ax for ax in fig.axes if ax.title.get_text()]
    if not titled:
        return
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
    renderer = fig.canvas.get_renderer()
    width = fig.get_figwidth() * fig.dpi
    for ax in titled:
        box = ax.get_position()
        centre = 0.5 * (box.x0 + box.x1)
        room = 0.98 * 2.0 * min(centre, 1.0 - centre) * width
        wide = ax.title.get_window_extent(renderer).width
        if wide <= room:
            continue
        title = ax.title.get_text()
        chars = max(int(max(len(line) for line in title.splitlines()) * room / wide), 10)
        ax.title.set_text("\n".join(textwrap.fill(line, chars) for line in title.splitlines()))


@dataclass
class ResultWriter:
    """Writes the files of one run into ``root`` (created by :func:`prepare_directory`)."""

    root: Path
    scenario_sha256: str | None = None  # of the run's scenario.toml: fingerprints its checkpoints
    _frames: dict[str, list[tuple[float, str]]] = field(default_factory=dict)

    def path(self, relative: str) -> Path:
        """The absolute path of ``relative`` inside the result directory."""
        return self.root / relative

    def text(self, relative: str, text: str) -> Path:
        """Writes ``text`` to ``relative`` atomically; returns its path."""
        return write_text(self.path(relative), text)

    def json(self, relative: str, data: Mapping[str, Any]) -> Path:
        """Writes ``data`` as JSON to ``relative`` atomically (NumPy values converted, NaN as null);
        returns its path."""
        text = json.dumps(_clean_json(data), indent=2, sort_keys=False, default=_json_default, allow_nan=False)
        return self.text(relative, text + "\n")

    def csv(self, relative: str, columns: Mapping[str, Sequence[float] | np.ndarray]) -> Path:
        """Write columns of equal length; names must carry their unit (documented per kind)."""
        names = list(columns)
        arrays = [np.asarray(columns[n]) for n in names]
        lengths = {a.shape[0] for a in arrays}
        if len(lengths) != 1:
            raise ValueError(f"CSV columns of unequal length: { {n: a.shape[0] for n, a in zip(names, arrays)} }")
        for name in names:
            if "," in name:
                raise ValueError(f"CSV column name may not contain a comma: {name!r}")
        lines = [",".join(names)]
        for row in zip(*arrays):
            lines.append(",".join(_format_cell(v) for v in row))
        return self.text(relative, "\n".join(lines) + "\n")

    def figure(self, relative: str, fig: Any, dpi: int = 150) -> Path:
        """Save a matplotlib figure as PNG (its axes' titles wrapped to fit) and close it. The figures are laid out by matplotlib's
        constrained layout (``poromech.plots.style.new_figure``), so no tight bounding box is
        computed: that is a second drawing of the figure, a third of the time a figure takes."""
        import matplotlib.pyplot as plt

        try:
            _wrap_titles(fig)
            return write_with(self.path(relative), lambda tmp: fig.savefig(tmp, dpi=dpi))
        finally:
            plt.close(fig)

    def field_frame(
        self,
        time: float,
        points: np.ndarray,
        cells: list[tuple[str, np.ndarray]],
        point_data: Mapping[str, np.ndarray],
        cell_data: Mapping[str, list[np.ndarray]] | None = None,
        name: str | None = None,
        series: str = "",
    ) -> Path:
        """Write one VTU frame under ``fields/`` (``fields/SERIES/`` when ``series`` is given)
        and rewrite that folder's ``series.pvd`` to include it."""
        import meshio

        frames = self._frames.setdefault(series, [])
        folder = f"fields/{series}/" if series else "fields/"
        index = len(frames)
        filename = name or f"frame_{index:05d}.vtu"
        pts = np.asarray(points, dtype=float)
        if pts.shape[1] == 2:
            pts = np.column_stack([pts, np.zeros(len(pts))])
        mesh = meshio.Mesh(pts, cells, point_data={k: np.asarray(v) for k, v in point_data.items()}, cell_data=cell_data)
        written = write_with(self.path(folder + filename), lambda tmp: meshio.write(tmp, mesh, file_format="vtu"))
        frames.append((float(time), filename))
        self._write_pvd(series)
        return written

    def frames(self, series: str = "") -> list[tuple[float, str]]:
        """The (time, file name) of every frame written to the PVD series ``series``."""
        return list(self._frames.get(series, []))

    def restore_frames(self, series: str, frames: list[tuple[float, str]]) -> None:
        """Continue a series after a restart (its files are already on disk)."""
        self._frames[series] = [(float(t), str(f)) for t, f in frames]

    def _write_pvd(self, series: str) -> None:
        entries = "\n".join(
            f'    <DataSet timestep="{t:.17g}" group="" part="0" file={quoteattr(f)}/>' for t, f in self._frames[series]
        )
        pvd = (
            '<?xml version="1.0"?>\n'
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            "  <Collection>\n"
            f"{entries}\n"
            "  </Collection>\n"
            "</VTKFile>\n"
        )
        self.text(f"fields/{series}/series.pvd" if series else "fields/series.pvd", pvd)


def _format_cell(value: Any) -> str:
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    text = str(value)
    if "," in text or '"' in text:
        text = '"' + text.replace('"', '""') + '"'
    return text


def sha256_of_file(path: str | Path) -> str:
    """The SHA-256 of a file's bytes (hex)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


_COLUMN_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.=+\-]*")


def read_csv(path: str | Path, required: Sequence[str] = (), min_rows: int = 1) -> dict[str, np.ndarray]:
    """A numeric CSV with a header row of column names, as a dict of float arrays.

    The file is checked to be what it claims before anything of it is echoed: UTF-8 text, a
    first line of column names, the ``required`` columns, at least ``min_rows`` rows of finite
    numbers. Errors name the file, the row and the column, never the file's content (a path to
    a file that is not data must not leak it into a message)."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a CSV file (not UTF-8 text)") from None
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read: {exc.strerror}") from None
    lines = [line for line in text.splitlines() if line.strip()]
    names = [h.strip() for h in lines[0].split(",")] if lines else []
    if not names or not all(_COLUMN_NAME.fullmatch(n) for n in names) or len(set(names)) != len(names):
        raise ValueError(f"{path}: not a CSV file with a header row of distinct column names"
                         + (f" (expected {', '.join(required)})" if required else ""))
    missing = [n for n in required if n not in names]
    if missing:
        raise ValueError(f"{path}: missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)}; "
                         f"the header has {', '.join(names)}")
    rows = lines[1:]
    if len(rows) < min_rows:
        raise ValueError(f"{path}: {len(rows)} data row{'s' if len(rows) != 1 else ''}; at least {min_rows} needed")
    data = np.empty((len(rows), len(names)))
    for k, line in enumerate(rows):
        cells = line.split(",")
        if len(cells) != len(names):
            raise ValueError(f"{path}: row {k + 1} has {len(cells)} cells, the header {len(names)}")
        for c, cell in enumerate(cells):
            try:
                data[k, c] = float(cell)
            except ValueError:
                raise ValueError(f"{path}: row {k + 1}, column {names[c]}: not a number") from None
            if not math.isfinite(data[k, c]):
                raise ValueError(f"{path}: row {k + 1}, column {names[c]}: not a finite number")
    return {name: data[:, i] for i, name in enumerate(names)}


def integer_column(table: Mapping[str, np.ndarray], name: str, path: str | Path) -> np.ndarray:
    """Column ``name`` of a :func:`read_csv` table as integers; refuses fractional values."""
    values = table[name]
    whole = np.round(values)
    bad = np.nonzero(whole != values)[0]
    if bad.size:
        raise ValueError(f"{path}: row {bad[0] + 1}, column {name}: not a whole number")
    return whole.astype(np.int64)


def merge_case_curves(curves: list[tuple[str, Mapping[str, np.ndarray]]]) -> dict[str, np.ndarray]:
    """The curves of all cases one below the other, with a ``case`` column naming each (left out
    when there is a single, unlabelled case); a column that some cases lack is NaN in their
    rows (e.g. the air pressure of a sweep over passive and active air)."""
    names = list(dict.fromkeys(["case"] + [k for _, curve in curves for k in curve]))
    parts: dict[str, list[np.ndarray]] = {k: [] for k in names}
    for label, curve in curves:
        rows = len(next(iter(curve.values())))
        cols = {"case": np.array([label or "single"] * rows), **curve}
        for k in names:
            parts[k].append(np.asarray(cols[k]) if k in cols else np.full(rows, np.nan))
    merged = {k: np.concatenate(v) for k, v in parts.items()}
    if not any(label for label, _ in curves):
        merged.pop("case")
    return merged
