"""Built-in examples pinned to their key figures (as scikit-fem's ``tests/test_examples.py``):
each runs as a user would (``poromech run NAME``) and its ``summary.json`` must give the values
below within the stated relative tolerance. The values are those the examples gave before the
stepping loop replaced the runners' own loops (unchanged to the last digit by that change);
tolerances allow round-off of another machine's BLAS and Numba (1e-9 for closed forms, 1e-6
for direct linear solves and explicit steps, 1e-4 for iterative ADR). A change that moves one
of them must say why in its commit and update the value here.

Their CSV files too are pinned, column by column, to ``reference_csv/NAME/FILE.csv.gz``: the
files these examples wrote before the general problem kind and the conditions on regions
(issue 18) entered the kernels they share, at the same tolerance relative to each column's
largest magnitude. One exception: ``pd-compression-coarse``'s curve was written again on
2026-12-22, when a rebuilt environment (NumPy 2.4.6, SciPy 1.17.1, Numba 0.68.1) moved its first
load steps by up to 2.7e-4 of the column's largest stress: the code that wrote the old file
gives the new one in that environment, and ADR stopped one or two iterations apart (81 against
82 in the first step). Both curves lie within 1.7e-4 of the curve converged to 1e-7, so the
difference is the solver's stopping point, not the code."""

import csv
import gzip
import json
from pathlib import Path

import numpy as np
import pytest

from poromech.cli import main

PINNED = {
    "terzaghi": (1e-9, {"final_settlement_m": 0.0003438395415472779, "time_factor_at_50_percent": 0.19673073952370507,
                        "time_at_90_percent_s": 10.04311667422925}),
    "consolidation-fit": (1e-6, {"consolidation_coefficient_m2_per_s": 0.0003022259646870015,
                                 "constrained_modulus_Pa": 3501394.852384279}),
    "mcc-drained-nc": (1e-6, {"peak_q_Pa": 149154.20333798812, "final_void_ratio": 0.9101763482738745}),
    "mcc-undrained-oc": (1e-6, {"peak_q_Pa": 76083.97965897057, "final_p_eff_Pa": 76083.9796589697}),
    "drucker-prager-softening": (1e-6, {"peak_q_Pa": 108891.29903063826, "final_q_Pa": 63405.52051201071}),
    "pd-consolidation": (1e-6, {"relative_l2_error_Tv=0.05": 0.0053027946698107915, "relative_l2_error_Tv=1": 0.010162821773688716,
                                "settlement_relative_error_end": 0.0007572885365582094, "steps": 543}),
    "mpm-wave": (1e-6, {"measured_speed_undrained_threshold_m_per_s": 359.0246271259351,
                        "measured_speed_fast_threshold_m_per_s": 363.9568106100252, "steps": 483}),
    "pd-compression-coarse": (1e-4, {"peak_axial_stress_Pa": 487862.1956241328, "final_axial_stress_Pa": 469824.06169724313,
                                     "axial_strain_at_peak": 0.011250000000000001}),
}
SLOW = {"mpm-wave", "pd-compression-coarse"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in PINNED])
def test_example_reproduces_its_pinned_figures(tmp_path, name):
    out = tmp_path / name
    assert main(["run", name, "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    tolerance, expected = PINNED[name]
    for key, value in expected.items():
        assert summary[key] == pytest.approx(value, rel=tolerance), key
    references = sorted((REFERENCE_CSV / name).glob("*.csv.gz"))
    assert references, f"no reference CSV for {name}"
    for reference in references:
        with gzip.open(reference, "rt") as handle:
            pinned = list(csv.reader(handle))
        with (out / reference.name.removesuffix(".gz")).open() as handle:
            written = list(csv.reader(handle))
        assert written[0] == pinned[0], f"{reference.name}: columns changed"
        assert len(written) == len(pinned), f"{reference.name}: {len(written) - 1} rows, pinned {len(pinned) - 1}"
        columns = {}
        for k, column in enumerate(pinned[0]):
            try:
                columns[column] = (np.array([float(row[k]) for row in pinned[1:]]), np.array([float(row[k]) for row in written[1:]]))
            except ValueError:  # a text column (a case label)
                assert [row[k] for row in written[1:]] == [row[k] for row in pinned[1:]], f"{reference.name}: {column}"
        for column, (old, new) in columns.items():
            scale = float(np.max(np.abs(old))) if old.size else 0.0
            # a column that is zero but for rounding (a plastic volume change without dilatancy, 1e-17)
            # is held at the rounding of its kind's largest value, not at its own noise
            kin = max((float(np.max(np.abs(o))) for c, (o, _) in columns.items() if _unit(c) == _unit(column) and o.size),
                      default=0.0)
            assert new == pytest.approx(old, rel=tolerance, abs=max(tolerance * scale, 1e-12 * kin)), f"{reference.name}: {column}"


def _unit(column: str) -> str:
    """The unit suffix of a CSV column (``q_Pa`` -> ``Pa``); "" for a dimensionless one."""
    suffix = column.rsplit("_", 1)[-1]
    return suffix if suffix in {"Pa", "m", "N", "s"} else ""


REFERENCE_CSV = Path(__file__).resolve().parent / "reference_csv"
