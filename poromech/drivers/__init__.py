"""The single-point material driver: one material point along a laboratory path."""

from .material_point import MaterialPointDriver, PathResult, PointState, Stage

__all__ = ["MaterialPointDriver", "PathResult", "PointState", "Stage"]
