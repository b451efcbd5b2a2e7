"""Conditions on a body's regions: time functions, and a boundary-value problem of bodies,
regions and conditions that the peridynamic and material point solvers assemble."""

from .problem import (Displacement, Geostatic, Gravity, ProblemBody, ProblemDefinition, RigidPlate, Symmetry, Traction,
                      pressure)
from .time_functions import Expression, Table, TimeFunction, time_function

__all__ = ["Displacement", "Expression", "Geostatic", "Gravity", "ProblemBody", "ProblemDefinition", "RigidPlate", "Symmetry", "Table",
           "TimeFunction", "Traction", "pressure", "time_function"]
