"""Studies (``[sweep]`` / ``[study]``): one key's values, several keys' as a grid or zipped,
random draws; their cases, labels and refusals, and a grid study run end to end."""

import contextlib
import csv
import io
import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from poromech.cli import main
from poromech.scenarios.schema import SweepSpec
from poromech.scenarios.sweep import pretty_label


def test_the_cases_of_each_kind_of_study():
    assert SweepSpec(key="a.b", values=[1, 2]).cases() == [{"a.b": 1}, {"a.b": 2}]
    grid = SweepSpec(keys={"x.s": [1, 2], "y.t": ["u", "v", "w"]}).cases()
    assert len(grid) == 6 and grid[0] == {"x.s": 1, "y.t": "u"} and grid[-1] == {"x.s": 2, "y.t": "w"}
    assert SweepSpec(keys={"x.s": [1, 2], "y.t": [3, 4]}, mode="zip").cases() == [{"x.s": 1, "y.t": 3}, {"x.s": 2, "y.t": 4}]
    draws = SweepSpec(random={"key": "packing.seed", "count": 5, "seed": 7}).cases()
    assert draws == SweepSpec(random={"key": "packing.seed", "count": 5, "seed": 7}).cases()  # reproducible
    assert len({d["packing.seed"] for d in draws}) == 5
    assert draws != SweepSpec(random={"key": "packing.seed", "count": 5, "seed": 8}).cases()
    assert SweepSpec(keys={"x.s": [1, 2], "y.t": [3, 4]}).values_of("y.t") == [3, 4]
    assert SweepSpec(key="a.b", values=[1]).values_of("c.d") is None


@pytest.mark.parametrize("table, message", [
    ({"key": "a.b"}, "key and values go together"),
    ({"key": "a.b", "values": [1], "keys": {"c.d": [2]}}, "give one of"),
    ({"keys": {"a.b": [1, 2], "c.d": [3]}, "mode": "zip"}, "as many values"),
    ({}, "give one of"),
])
def test_a_bad_study_is_refused(table, message):
    with pytest.raises(ValueError, match=message):
        SweepSpec(**table)


def test_labels_of_several_keys():
    assert pretty_label("confining_pressure=200000,critical_state_slope=1.2") == \
        "confining pressure 200 kPa, critical state slope 1.2"


def test_a_grid_study_runs_every_case_against_critical_state_theory(tmp_path, capsys):
    """A [study] of the drained triaxial test on normally consolidated clay: two initial
    pressures times two critical-state slopes, four cases. Each ends on its critical state
    line, q = 3 M p'0 / (3 - M) (within 1 %, as the example itself at 30 % strain), and a
    case that does not validate is named."""
    scenario = tmp_path / "study.toml"
    from poromech.scenarios.loader import example_path

    text = example_path("mcc-drained-nc").read_text()
    scenario.write_text(text + '\n[study]\nkeys = { "initial.confining_pressure" = [100.0e3, 200.0e3], '
                               '"material.critical_state_slope" = [1.0, 1.2] }\n')
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    cases = {c["case"]: c for c in json.loads((out / "summary.json").read_text())["cases"]}
    assert len(cases) == 4
    with (out / "material_point.csv").open() as handle:  # the labels' commas are quoted
        assert {row["case"] for row in csv.DictReader(handle)} == set(cases)
    for p0 in (100.0e3, 200.0e3):
        for slope in (1.0, 1.2):
            case = cases[f"confining_pressure={p0:g},critical_state_slope={slope:g}"]
            assert case["final_q_Pa"] == pytest.approx(3 * slope * p0 / (3 - slope), rel=1e-2)
    scenario.write_text(text + '\n[study]\nkeys = { "initial.confining_pressure" = [100.0e3, -1.0] }\n')
    assert main(["run", str(scenario), "--out", str(tmp_path / "refused")]) == 2
    assert "study case confining_pressure=-1" in capsys.readouterr().err


def _study(tmp_path):
    from poromech.scenarios.loader import example_path

    scenario = tmp_path / "study.toml"
    scenario.write_text(example_path("mcc-drained-nc").read_text() + '\n[study]\nkeys = { "initial.confining_pressure" = '
                        '[100.0e3, 200.0e3], "material.critical_state_slope" = [1.0, 1.2] }\n')
    return scenario


def _timeless(summary: dict) -> dict:
    drop = ("wall_time_s", "started_utc")
    out = {k: v for k, v in summary.items() if k not in drop}
    out["cases"] = [{k: v for k, v in case.items() if k not in drop} for case in summary.get("cases", [])]
    return out


def test_a_study_on_two_local_workers_writes_what_the_serial_run_writes(tmp_path, capsys):
    """The four-case study on a local Dask cluster of two worker processes: the merged CSV is
    byte-identical to the serial run's and the summary the same but for the wall times; each
    case's own progress comes back to the calling process (plain lines here, off a terminal)
    beside the study's total."""
    pytest.importorskip("distributed")
    scenario = _study(tmp_path)
    assert main(["run", str(scenario), "--out", str(tmp_path / "serial"), "--quiet"]) == 0
    capsys.readouterr()
    assert main(["run", str(scenario), "--out", str(tmp_path / "workers"), "--workers", "2"]) == 0
    err = capsys.readouterr().err
    assert (tmp_path / "serial" / "material_point.csv").read_bytes() == (tmp_path / "workers" / "material_point.csv").read_bytes()
    summaries = [json.loads((tmp_path / name / "summary.json").read_text()) for name in ("serial", "workers")]
    assert _timeless(summaries[0]) == _timeless(summaries[1])
    for label in (case["case"] for case in summaries[1]["cases"]):
        assert f"poromech: material point {label}: started" in err
        assert any(line.startswith(f"poromech: material point {label}: ") and line.endswith("(done)")
                   for line in err.splitlines())
    assert "poromech: study on 2 workers: 4/4 (100%)" in err


def test_a_failing_case_on_the_cluster_is_named_and_the_others_complete():
    """Of four cases on two workers one raises: the others' results come back (each case was
    run), and the error names the failing case with its error."""
    pytest.importorskip("distributed")
    from poromech.errors import SolverError
    from poromech.progress import Progress
    from poromech.studies import execution, run_cases

    def case(label, variant, progress):
        if label == "c":
            raise ValueError("did not converge at step 7")
        return variant * 2

    with execution(workers=2), pytest.raises(SolverError) as failure:
        run_cases([("a", 1), ("b", 2), ("c", 3), ("d", 4)], case, Progress(quiet=True))
    assert "1 of 4 cases failed: case c: ValueError: did not converge at step 7" in str(failure.value)
    with execution(workers=2):
        assert run_cases([("a", 1), ("b", 2), ("d", 4)], case, Progress(quiet=True)) == [2, 4, 8]


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def _cluster(tmp_path, *worker_options, path=None):
    """A real `dask scheduler` and two `dask worker` processes on localhost (a free port, one
    thread each, ``path`` on their PYTHONPATH); yields the scheduler's address and the workers'
    processes, and ends them all."""
    import os

    from distributed import Client

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [path, os.environ.get("PYTHONPATH")]))}

    dask = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    processes = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    try:
        for _ in range(2):
            processes.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-dashboard",
                                               "--local-directory", str(tmp_path / "dask"), *worker_options],
                                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, processes[1:]
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:  # a worker still closing gracefully, its scheduler gone
                process.kill()
                process.wait(timeout=10)


SLEEPING_CASE = """
import os, time
from pathlib import Path

def case(label, variant, progress):
    # marks which process runs the case, then takes a while
    Path(variant["marks"], f"{label}.{os.getpid()}").touch()
    time.sleep(1.5)
    return variant["value"] * 2
"""


def test_on_a_separate_scheduler_a_study_is_the_serial_run_and_survives_a_killed_worker(tmp_path, monkeypatch):
    """A real `dask scheduler` and two `dask worker` processes (one cluster for both checks, to
    start it once): the study submitted with --scheduler writes the serial run's merged CSV; then
    one worker is killed (SIGKILL) while it runs a case of another study, every case's result
    comes back, and the study names the case whose worker was lost."""
    pytest.importorskip("distributed")
    import importlib

    from poromech.progress import Progress
    from poromech.studies import execution, run_cases

    (tmp_path / "sleeping_cases.py").write_text(SLEEPING_CASE)  # a module the workers import
    monkeypatch.syspath_prepend(str(tmp_path))
    sleeping = importlib.import_module("sleeping_cases")
    marks = tmp_path / "marks"
    marks.mkdir()
    cases = [(name, {"marks": str(marks), "value": k}) for k, name in enumerate("abcd")]
    stream = io.StringIO()
    # no nanny: each worker runs its tasks in the process that the test kills
    with _cluster(tmp_path, "--no-nanny", path=str(tmp_path)) as (address, workers):
        scenario = _study(tmp_path)
        assert main(["run", str(scenario), "--out", str(tmp_path / "serial"), "--quiet"]) == 0
        assert main(["run", str(scenario), "--out", str(tmp_path / "cluster"), "--quiet", "--scheduler", address]) == 0
        assert (tmp_path / "serial" / "material_point.csv").read_bytes() == \
            (tmp_path / "cluster" / "material_point.csv").read_bytes()

        outcome = {}

        def study():
            with execution(scheduler=address):
                outcome["results"] = run_cases(cases, sleeping.case, Progress(plain=True, stream=stream))

        runner = threading.Thread(target=study)
        runner.start()
        pids = {w.pid: w for w in workers}
        deadline = time.monotonic() + 60
        victim = None
        while victim is None and time.monotonic() < deadline:
            running = [m.name.split(".") for m in marks.iterdir()]
            victim = next(((label, int(pid)) for label, pid in running if int(pid) in pids), None)
            time.sleep(0.05)
        assert victim is not None, "no case started"
        pids[victim[1]].kill()
        runner.join(timeout=120)
    assert outcome["results"] == [0, 2, 4, 6]
    assert f"case {victim[0]}: its worker was lost while running it; it ran again on another worker" in stream.getvalue()
    assert len(list(marks.glob(f"{victim[0]}.*"))) == 2  # it did run twice


@pytest.mark.slow
def test_resume_after_an_interrupted_study_reruns_only_what_is_missing(tmp_path, monkeypatch):
    """A three-suction study of the coarse PD compression crashes in its second case: --resume
    solves nothing of the first case, continues the second from its checkpoint and runs the
    third; the merged curve is the uninterrupted study's, byte for byte."""
    from poromech.peridynamics import solvers
    from poromech.scenarios import pd_compression
    from poromech.scenarios.loader import example_path

    scenario = tmp_path / "study.toml"
    scenario.write_text(example_path("pd-compression-coarse").read_text() +
                        '\n[sweep]\nkey = "initial.suction"\nvalues = [20.0e3, 30.0e3, 40.0e3]\n')
    fast = ["specimen.spacing=0.01", "specimen.horizon=0.03", "loading.steps=8", "loading.final_axial_strain=0.02",
            "output.frame_every=4", "output.checkpoint_every=4"]

    def run(name, *extra):
        args = ["run", str(scenario), "--out", str(tmp_path / name), "--quiet"]
        for item in fast:
            args += ["--set", item]
        return main(args + list(extra))

    solved: list[str] = []
    current = {"label": ""}
    original_solve, original_case = solvers.QuasiStaticSolver.solve, pd_compression.run_case

    def case(scn, writer, progress, label="", resume=False):
        current["label"] = label
        return original_case(scn, writer, progress, label, resume)

    def solve(self, *args, **kwargs):
        if crash_after is not None and crash_after.exists():
            raise SolverError("simulated crash")
        solved.append(current["label"])
        return original_solve(self, *args, **kwargs)

    from poromech.errors import SolverError

    monkeypatch.setattr(pd_compression, "run_case", case)
    monkeypatch.setattr(solvers.QuasiStaticSolver, "solve", solve)
    crash_after = None
    assert run("whole") == 0
    whole = {label: solved.count(label) for label in dict.fromkeys(solved)}
    assert list(whole) == ["suction=20000", "suction=30000", "suction=40000"]
    crash_after = tmp_path / "interrupted" / "checkpoints" / "suction=30000.npz"  # the second case's first checkpoint
    assert run("interrupted") == 3
    assert not (tmp_path / "interrupted" / "summary.json").exists()
    crash_after, solved[:] = None, []
    assert main(["run", "--resume", str(tmp_path / "interrupted"), "--quiet"]) == 0
    resumed = {label: solved.count(label) for label in dict.fromkeys(solved)}
    assert "suction=20000" not in resumed  # complete: its final checkpoint is restored, nothing solved
    assert 0 < resumed["suction=30000"] < whole["suction=30000"]
    assert resumed["suction=40000"] == whole["suction=40000"]
    assert (tmp_path / "interrupted" / "load_curve.csv").read_bytes() == (tmp_path / "whole" / "load_curve.csv").read_bytes()
