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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence
from xml.sax.saxutils import quoteattr

import numpy as np

from .atomic import write_text, write_with


class ResultDirectoryError(RuntimeError):
    """The result directory cannot be used (exists and is not empty, without overwrite)."""


def prepare_directory(path: str | Path, overwrite: bool) -> Path:
    """Create ``path``; refuse an existing non-empty directory unless ``overwrite``.

    With ``overwrite`` the old files stay until each is replaced by its new version, so an
    interrupted run leaves a readable (partly old) directory rather than an empty one."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ResultDirectoryError(f"result path {path} exists and is not a directory")
    if path.is_dir() and any(path.iterdir()) and not overwrite:
        raise ResultDirectoryError(
            f"result directory {path} exists and is not empty; pass --overwrite to replace its files"
        )
    path.mkdir(parents=True, exist_ok=True)
    return path


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot serialise {type(value).__name__} to JSON")


def _clean_json(value: Any) -> Any:
    """Replace non-finite floats (invalid JSON) by None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Mapping):
        return {k: _clean_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean_json(v) for v in value]
    return value


@dataclass
class ResultWriter:
    """Writes the files of one run into ``root`` (created by :func:`prepare_directory`)."""

    root: Path
    scenario_sha256: str | None = None  # of the run's scenario.toml: fingerprints its checkpoints
    _frames: dict[str, list[tuple[float, str]]] = field(default_factory=dict)

    def path(self, relative: str) -> Path:
        return self.root / relative

    def text(self, relative: str, text: str) -> Path:
        return write_text(self.path(relative), text)

    def json(self, relative: str, data: Mapping[str, Any]) -> Path:
        text = json.dumps(_clean_json(data), indent=2, sort_keys=False, default=_json_default)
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
        """Save a matplotlib figure as PNG and close it."""
        import matplotlib.pyplot as plt

        try:
            return write_with(self.path(relative), lambda tmp: fig.savefig(tmp, dpi=dpi, bbox_inches="tight"))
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
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a numeric CSV with a header row into a dict of float arrays."""
    path = Path(path)
    with path.open(encoding="utf-8") as handle:
        header = handle.readline().strip()
    if not header:
        raise ValueError(f"{path}: empty file or missing header row")
    names = [h.strip() for h in header.split(",")]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(names):
        raise ValueError(f"{path}: header has {len(names)} columns, rows have {data.shape[1]}")
    return {name: data[:, i] for i, name in enumerate(names)}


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
