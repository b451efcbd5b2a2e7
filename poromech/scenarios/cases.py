"""Pieces shared by the scenario kinds that run several cases (a sweep) and checkpoint them:
one load-curve table for all cases, the checkpoint files of the result directory
(``checkpoints/CASE.npz``, written atomically, removed once the run is complete) and contour
snapshots as flat arrays of such a file."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from ..io.atomic import write_with
from ..io.results import ResultWriter

Snapshot = tuple[float, np.ndarray, dict[str, np.ndarray]]  # (where on the load path, deformed xy, fields)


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


def snapshot_arrays(snapshots: list[Snapshot], at: str) -> dict[str, np.ndarray]:
    """Checkpoint entries of the snapshots; ``at`` names their load-path coordinate."""
    arrays: dict = {"n_snapshots": len(snapshots)}
    for k, (where, xy, fields) in enumerate(snapshots):
        arrays[f"snap{k}_{at}"] = where
        arrays[f"snap{k}_xy"] = xy
        arrays[f"snap{k}_names"] = np.array(list(fields))
        arrays.update({f"snap{k}_{n}": v for n, v in fields.items()})
    return arrays


def snapshots_from(data: Mapping[str, np.ndarray], at: str) -> list[Snapshot]:
    """The snapshots written by :func:`snapshot_arrays`."""
    out = []
    for k in range(int(data["n_snapshots"])):
        names = [str(n) for n in data[f"snap{k}_names"]]
        out.append((float(data[f"snap{k}_{at}"]), data[f"snap{k}_xy"], {n: data[f"snap{k}_{n}"] for n in names}))
    return out


def checkpoint_path(writer: ResultWriter, label: str) -> Path:
    return writer.path(f"checkpoints/{label or 'single'}.npz")


def save_arrays(path: Path, arrays: Mapping[str, object]) -> None:
    """Write a checkpoint atomically (the previous one stays readable until it is replaced)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_with(path, lambda tmp: np.savez(tmp, **arrays))


def remove_checkpoints(writer: ResultWriter) -> None:
    """Delete the checkpoints of a complete run (summary.json marks it complete from then on)."""
    folder = writer.path("checkpoints")
    if folder.exists():
        for ckpt in folder.glob("*.npz"):
            ckpt.unlink()
        folder.rmdir()
