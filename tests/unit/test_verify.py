"""``poromech verify``: the report's table and verdicts, and a deliberately broken solver (a
pressure 10 % high) reported as a failure."""

import json

from poromech.cli import main


def test_verify_writes_the_report_and_passes(tmp_path):
    out = tmp_path / "verify"
    assert main(["verify", "--quick", "--quiet", "--case", "terzaghi", "--case", "consolidation-fit", "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert "2 of 2 cases pass" in report and "| `terzaghi` |" in report and "FAIL" not in report
    summary = json.loads((out / "summary.json").read_text())
    assert summary["passed"] == 2 and summary["failed"] == []
    assert (out / "verification.csv").exists()


def test_a_solver_ten_percent_off_is_reported_as_failing(tmp_path, monkeypatch):
    from poromech.peridynamics.poroelastic import CoupledStep, PoroelasticSolver

    original = PoroelasticSolver.step

    def ten_percent_high(self, u, p, dt, load):
        step = original(self, u, p, dt, load)
        return CoupledStep(step.u, 1.1 * step.p, step.iterations)

    monkeypatch.setattr(PoroelasticSolver, "step", ten_percent_high)
    out = tmp_path / "broken"
    assert main(["verify", "--quick", "--quiet", "--case", "pd-consolidation", "--out", str(out)]) == 1
    report = (out / "report.md").read_text()
    assert "0 of 1 cases pass" in report and "**FAIL**" in report
    assert json.loads((out / "summary.json").read_text())["failed"] == ["pd-consolidation"]


def test_an_unknown_case_is_refused(tmp_path, capsys):
    assert main(["verify", "--case", "no-such-case", "--out", str(tmp_path / "v")]) == 2
    assert "no-such-case" in capsys.readouterr().err
