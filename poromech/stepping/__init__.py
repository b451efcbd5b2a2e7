"""One stepping loop for every run: integrators, step-size controls and callbacks.

See :mod:`poromech.stepping.loop` for the design."""

from .callbacks import (
    Checkpoint,
    DivergenceGuard,
    RecordCurve,
    ShowProgress,
    Snapshots,
    WriteFrames,
    at_stops,
    checkpoint_path,
    every_stop,
    remove_checkpoints,
)
from .chunks import ChunkState, ExplicitChunks
from .control import CutOnFailure, TimeStepControl, WholeSteps
from .loop import Callback, Integrator, Run, Trial, integrate

__all__ = [
    "Callback", "Checkpoint", "ChunkState", "ExplicitChunks", "CutOnFailure", "DivergenceGuard", "Integrator", "RecordCurve", "Run", "ShowProgress",
    "Snapshots", "TimeStepControl", "Trial", "WholeSteps", "WriteFrames", "at_stops", "checkpoint_path", "every_stop", "integrate",
    "remove_checkpoints",
]
