"""State-based correspondence peridynamics of porous media (seed 000): the body and its force
state and its consistent tangent, bond damage, boundary-value problems, quasi-static (adaptive
dynamic relaxation, Newton-Krylov) and explicit solvers, peridynamic flow, the coupled
hydro-mechanical solvers, the bond-associated model beside the point-wise one, and the seed's specimen, the consolidation column and the
plate-compressed block as builders.

Stress positive in tension; pore pressures positive in compression; suction s = p_a - p_w."""

from .bond_associated import BondAssociatedModel, correspondence_model
from .column import Column, PlateBlock, consolidation_column, plate_block
from .fracture_specimens import (
    CrackedPlate, CrackedStrip, ImpactedPlate, center_cracked_plate, kalthoff_winkler_plate, pure_shear_strip,
)
from .coupling import (
    AitkenFixedStress, FixedStressFlow, FixedStressIteration, FixedStressSplit, FlowSplit, PlainFixedStress,
    TwoPhaseFixedStressFlow, air_flow_like,
)
from .damage import BondDamage, FractureSolver, bonds_crossing, critical_stretch
from .flow import FlowSolver, FlowStepping, UnsaturatedFlowSolver, flow_body_beyond, mirror_ghosts, path_mean
from .loading import LoadingState, QuasiStaticLoading
from .model import CorrespondenceModel, pore_shift
from .newton import NewtonSolver, load_step_solver
from .observers import ColumnRecord, CompressionRecord
from .poroelastic import CoupledState, CoupledTimeStepping, PoroelasticSolver
from .solvers import ExplicitSolver, LoadStepSolver, Problem, QuasiStaticSolver
from .specimen import Specimen, compression_specimen
from .tangent import TangentOperator

__all__ = [
    "AitkenFixedStress", "BondAssociatedModel", "BondDamage", "Column", "ColumnRecord", "CompressionRecord", "CorrespondenceModel", "CoupledState", "CrackedPlate", "CrackedStrip", "ImpactedPlate",
    "CoupledTimeStepping", "ExplicitSolver", "FixedStressFlow", "FixedStressIteration", "FixedStressSplit", "FlowSolver", "FractureSolver",
    "FlowSplit", "FlowStepping", "LoadStepSolver", "LoadingState", "NewtonSolver", "PlainFixedStress", "PlateBlock",
    "PoroelasticSolver", "Problem", "QuasiStaticLoading", "QuasiStaticSolver", "Specimen", "TangentOperator",
    "TwoPhaseFixedStressFlow", "UnsaturatedFlowSolver", "air_flow_like", "bonds_crossing", "center_cracked_plate",
    "compression_specimen", "consolidation_column", "correspondence_model", "critical_stretch", "kalthoff_winkler_plate", "pure_shear_strip",
    "flow_body_beyond", "load_step_solver", "mirror_ghosts", "path_mean", "plate_block", "pore_shift",
]
