"""The stepping loop, its controls and its callbacks on a toy problem: backward Euler for
y' = -y, whose exact solution and step-by-step values are known."""

import numpy as np
import pytest

from poromech.errors import SolverError
from poromech.io.results import ResultWriter
from poromech.stepping import (
    Checkpoint, CutOnFailure, DivergenceGuard, RecordCurve, TimeStepControl, Trial, WholeSteps, WriteFrames, integrate,
)
from poromech.stepping.loop import Callback


class Decay:
    """y' = -y by backward Euler to the stop times; a step larger than ``fails_above`` does not
    converge (to exercise the cutting)."""

    def __init__(self, stop_times, fails_above=np.inf):
        self.stop_times, self.stops, self.fails_above = list(stop_times), len(stop_times), fails_above
        self.attempts = 0

    def init(self):
        return State(0, 0.0, 1.0)

    def remaining(self, s):
        return self.stop_times[s.stop] - s.t

    def attempt(self, s, size):
        self.attempts += 1
        if s.t >= self.stop_times[s.stop] * (1 - 1e-12):
            return Trial(State(s.stop + 1, s.t, s.y), empty=True)
        if size > self.fails_above:
            return Trial(s, False, f"step of {size:g} s did not converge after {{cuts}} cuts")
        t = s.t + size
        return Trial(State(s.stop + (t >= self.stop_times[s.stop] * (1 - 1e-12)), t, s.y / (1.0 + size)))

    def arrays(self, s):
        return dict(stop=s.stop, t=s.t, y=s.y)

    def restore(self, a):
        return State(int(a["stop"]), float(a["t"]), float(a["y"]))


class State:
    def __init__(self, stop, t, y):
        self.stop, self.t, self.y = stop, t, y


def test_whole_steps_land_on_every_stop():
    run = integrate(Decay([0.5, 1.0, 2.0]), WholeSteps(), [curve := RecordCurve("c", lambda r: {"t": r.state.t, "y": r.state.y})])
    table = curve.table()
    assert np.allclose(table["t"], [0.5, 1.0, 2.0])
    assert np.allclose(table["y"], np.cumprod([1 / 1.5, 1 / 1.5, 1 / 2.0]))
    assert run.steps == 3 and run.finished


def test_cut_on_failure_halves_until_it_converges_then_takes_the_rest():
    problem = Decay([1.0], fails_above=0.3)
    run = integrate(problem, CutOnFailure(max_cuts=3), [curve := RecordCurve("c", lambda r: {"t": r.state.t})])
    # 1.0 fails, 0.5 fails, 0.25 passes; then 0.75 fails, 0.375 fails, 0.1875 passes; ...
    assert curve.table()["t"][:2] == pytest.approx([0.25, 0.4375])
    assert run.state.t == pytest.approx(1.0) and run.stop == 1


def test_sticky_cuts_keep_their_size_until_the_stop():
    """The material-point driver's sub-stepping: a cut size holds until the stop is reached."""
    run = integrate(Decay([1.0, 2.0], fails_above=0.3), CutOnFailure(max_cuts=3, sticky=True),
                    [curve := RecordCurve("c", lambda r: {"t": r.state.t})])
    assert np.allclose(curve.table()["t"], [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0])
    assert run.steps == 8


def test_cut_on_failure_stops_with_the_solvers_message_after_the_last_cut():
    with pytest.raises(SolverError, match="did not converge after 2 cuts"):
        integrate(Decay([1.0], fails_above=0.1), CutOnFailure(max_cuts=2))


def test_two_stops_at_the_same_time_are_both_reached_without_a_step():
    control = TimeStepControl("geometric", 0.1, 0.1, 1.0)
    run = integrate(Decay([0.5, 0.5, 1.0]), control, [curve := RecordCurve("c", lambda r: {"t": r.state.t}, at_stops_only=True)])
    assert np.allclose(curve.table()["t"], [0.5, 0.5, 1.0])
    assert run.steps == 10  # the empty stop is no step


def test_adaptive_control_in_the_loop_holds_the_global_error_to_the_tolerance():
    """Through the loop's monitor, as the column uses it: the global error at t = 5 follows the
    tolerance (measured 4.6 % and 0.45 % at 1e-2 and 1e-3: about tolerance x e-folds)."""
    errors = {}
    for tol in (1e-2, 1e-3):
        control = TimeStepControl("adaptive", 1e-3, 1.0, 1.0, tol, monitor=lambda old, new: np.array([new.y - old.y]))
        run = integrate(Decay([5.0]), control)
        errors[tol] = abs(run.state.y / np.exp(-5.0) - 1.0)
    assert errors[1e-2] < 5 * 1e-2 * 5.0 and errors[1e-3] < errors[1e-2] / 5.0


def test_geometric_growth_from_the_step_taken():
    """``grow_from='taken'``: after a step shortened to land on a stop, the next one grows from
    the shortened step, not from the proposal."""
    control = TimeStepControl("geometric", 0.4, 10.0, 2.0, grow_from="taken")
    integrate(Decay([0.5, 2.0]), control, [curve := RecordCurve("c", lambda r: {"t": r.state.t})])
    # 0.4, then 0.1 to land on 0.5, then 0.2, 0.4, 0.8, then 0.1 to land on 2.0
    assert np.allclose(np.diff(np.concatenate([[0.0], curve.table()["t"]])), [0.4, 0.1, 0.2, 0.4, 0.8, 0.1])


def test_divergence_guard_stops_before_the_trial_is_accepted():
    guard = DivergenceGuard(lambda run, trial: "diverged at t = 0.5" if trial.state.t > 0.4 else None)
    with pytest.raises(SolverError, match="diverged at t = 0.5"):
        integrate(Decay([1.0]), TimeStepControl("geometric", 0.25, 0.25, 1.0), [guard, curve := RecordCurve("c", lambda r: {"t": r.state.t})])
    assert np.allclose(curve.table()["t"], [0.25])


class Crash(Callback):
    def __init__(self, at_stop):
        self.at_stop = at_stop

    def step(self, run):
        if run.at_stop and run.stop == self.at_stop:
            raise SolverError("simulated crash")


def run_with_output(root, crash_at=None, resume=False):
    writer = ResultWriter(root)
    control = TimeStepControl("geometric", 0.01, 0.2, 1.3)
    curve = RecordCurve("curve", lambda r: {"t": r.state.t, "y": r.state.y}, initial=lambda r: {"t": 0.0, "y": 1.0})
    frames = WriteFrames(writer, lambda r: writer.field_frame(r.state.t, np.zeros((1, 3)), [("vertex", np.array([[0]]))],
                                                              {"y": np.array([r.state.y])}), lambda r: r.at_stop)
    callbacks = [curve, frames]
    checkpoint = Checkpoint(root / "checkpoints" / "single.npz", 1, control, callbacks)
    callbacks.append(checkpoint)
    if crash_at is not None:
        callbacks.append(Crash(crash_at))
    integrate(Decay([0.5, 1.0, 1.5, 2.0]), control, callbacks, resume_from=checkpoint if resume else None)
    return curve.table(), writer.frames("")


def test_resume_equals_the_uninterrupted_run_frames_included(tmp_path):
    whole, whole_frames = run_with_output(tmp_path / "whole")
    with pytest.raises(SolverError):
        run_with_output(tmp_path / "resumed", crash_at=3)
    resumed, resumed_frames = run_with_output(tmp_path / "resumed", resume=True)
    assert all(np.array_equal(whole[k], resumed[k]) for k in whole)
    assert resumed_frames == whole_frames and len(whole_frames) == 5  # the initial frame and one per stop
    assert (tmp_path / "whole" / "fields" / "series.pvd").read_text() == (tmp_path / "resumed" / "fields" / "series.pvd").read_text()


def test_observed_order_of_a_known_power_law():
    from poromech.verification import observed_order, relative_l2_error

    h = [0.1, 0.05, 0.025]
    assert observed_order(h, [3.0 * x**2 for x in h]) == pytest.approx(2.0)
    assert observed_order(h, [3.0 * x**2 * (1 + 0.01 * k) for k, x in enumerate(h)]) == pytest.approx(2.0, abs=0.02)
    with pytest.raises(ValueError):
        observed_order([0.1], [1.0])
    assert relative_l2_error([2.0, 3.0], [1.0, 2.0], offset=0.0) == pytest.approx(np.sqrt(2.0) / np.sqrt(5.0))
