"""Memory estimates against measured peaks: what `poromech check` says a run's arrays need, and
what the run's peak resident memory shows beyond that of the smallest run of its kind.

Each run is a fresh process (its peak resident set read by its parent after it ends, or after
``--seconds`` when it is stopped: the arrays are allocated when the body is built, so the peak
comes early). Prints one row per size and the ratio estimate / measured; the estimate is meant
to be within a factor 2 of the measurement (or above it: refusing a run that would have fitted is
the lesser error). Usage: ``python benchmarks/memory.py [--seconds 40] [--kinds pd-compression,...]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from poromech.resources import format_bytes, peak_resident_bytes
from poromech.scenarios import loader

# kind: (example, size key, sizes (the first is the baseline run), overrides that keep runs short)
CASES = {
    "pd-compression": ("pd-compression-coarse", "specimen.spacing", [0.004, 0.0025, 0.00125],
                       ["loading.steps=2", "numerics.max_iterations=300", "numerics.max_cuts=0", "output.snapshot_strains=[0.075]",
                        "specimen.horizon=0.008"]),
    "pd-consolidation": ("pd-consolidation", "column.spacing", [0.01, 0.0025, 0.00125], ["time_factors=[0.01]"]),
    "pd-unsaturated-flow": ("pd-unsaturated-drainage", "column.spacing", [0.02, 0.005, 0.0025], ["times=[100.0]"]),
    "mpm-wave": ("mpm-wave", "grid.spacing", [0.1, 0.0125, 0.00625], []),
    "dem-oedometer": ("dem-oedometer", "packing.small_count", [35, 1000, 2000], ["loading.steps=60", "loading.record_every=10"]),
    "gem": ("gem-closed-loop", "closed_loop.packing.small_count", [35, 150, 250], ["samples=0", "regularization=0.001"]),
}

def peak_bytes(example: str, overrides: list[str], seconds: float) -> float:
    with tempfile.TemporaryDirectory() as out:
        command = [sys.executable, "-m", "poromech.cli", "run", example, "--quiet", "--out", str(Path(out) / "run")]
        for item in overrides:
            command += ["--set", item]
        return peak_resident_bytes(command, seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=120.0, help="stop each run after this long [s]")
    parser.add_argument("--kinds", default=",".join(CASES), help="comma-separated kinds")
    args = parser.parse_args()
    print(f"{'kind':<20} {'size':>24} {'estimate':>10} {'measured':>10} {'ratio':>6}")
    for kind in args.kinds.split(","):
        example, key, sizes, short = CASES[kind]
        base_peak = base_estimate = None
        for size in sizes:
            overrides = short + [f"{key}={size}"]
            estimate = loader.load(example, overrides).memory.total
            peak = peak_bytes(example, overrides, args.seconds)
            if base_peak is None:
                base_peak, base_estimate = peak, estimate
                print(f"{kind:<20} {key.split('.')[-1] + '=' + str(size):>24} {format_bytes(estimate):>10} "
                      f"{format_bytes(peak):>10}  (baseline: the program's own peak)")
                continue
            measured = peak - base_peak
            ratio = (estimate - base_estimate) / measured if measured > 0 else float("inf")
            print(f"{kind:<20} {key.split('.')[-1] + '=' + str(size):>24} {format_bytes(estimate):>10} "
                  f"{format_bytes(measured):>10} {ratio:6.2f}", flush=True)


if __name__ == "__main__":
    main()
