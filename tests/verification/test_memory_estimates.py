"""The memory estimates that `check` prints and the loader refuses against, compared with the
peak resident memory of real runs: the estimate of a run's arrays (a large case less a small one)
must lie within a factor 2 of what the process's peak shows (the large case's peak less the small
one's). Sizes are chosen so the arrays are hundreds of MB, well above the noise of the
interpreter's own memory; ``benchmarks/memory.py`` prints the same comparison for every kind."""

from __future__ import annotations

import sys

import pytest

from poromech.resources import peak_resident_bytes
from poromech.scenarios import loader

pytestmark = pytest.mark.slow

PD_SHORT = ["loading.steps=1", "numerics.max_iterations=100", "numerics.max_cuts=0", "specimen.horizon=0.008",
            "output.snapshot_strains=[0.075]"]  # the peak comes with the bonds; one unconverged step is enough
CASES = {
    # kind: (example, overrides of the small case, overrides of the large case)
    "pd-consolidation": ("pd-consolidation", ["time_factors=[0.0005]", "column.spacing=0.01"],
                         ["time_factors=[0.0005]", "column.spacing=0.00125"]),
    "pd-compression": ("pd-compression-coarse", [*PD_SHORT, "specimen.spacing=0.004"], [*PD_SHORT, "specimen.spacing=0.00125"]),
}


def _peak(example: str, overrides: list[str], out) -> float:
    command = [sys.executable, "-m", "poromech.cli", "run", example, "--quiet", "--out", str(out)]
    for item in overrides:
        command += ["--set", item]
    return peak_resident_bytes(command, seconds=120)


@pytest.mark.parametrize("kind", sorted(CASES))
def test_memory_estimate_is_within_a_factor_two_of_the_measured_peak(kind, tmp_path):
    example, small, large = CASES[kind]
    estimated = loader.load(example, large).memory.total - loader.load(example, small).memory.total
    measured = _peak(example, large, tmp_path / "large") - _peak(example, small, tmp_path / "small")
    assert measured > 50e6  # the case is large enough to measure
    assert 0.5 <= estimated / measured <= 2.0, f"estimated {estimated / 1e6:.0f} MB, measured {measured / 1e6:.0f} MB"
