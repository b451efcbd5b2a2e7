"""Scenario files: pydantic schemas of the TOML tables, and the wiring that builds a run from
the layers below (no solver code lives here)."""

from .loader import KINDS, Scenario, ScenarioError, load
from .run import run_scenario

__all__ = ["KINDS", "Scenario", "ScenarioError", "load", "run_scenario"]
