"""Time functions of boundary conditions (poromech.conditions.time_functions): tables and safe
expressions give the intended values, and anything outside the vocabulary is refused by name."""

import math

import numpy as np
import pytest

from poromech.conditions import Expression, Table, time_function


def test_tables_interpolate_and_hold_their_ends():
    f = time_function([[0.0, 0.0], [10.0, 2e4], [20.0, 2e4]])
    assert f(np.array([-1.0, 0.0, 5.0, 10.0, 15.0, 30.0])).tolist() == [0.0, 0.0, 1e4, 2e4, 2e4, 2e4]
    assert time_function({"t": [0, 1], "value": [1, 3]})(0.25) == pytest.approx(1.5)
    assert time_function(7.5)(123.0) == 7.5
    with pytest.raises(ValueError, match="must increase"):
        Table((0.0, 2.0, 1.0), (0.0, 1.0, 2.0))
    with pytest.raises(ValueError, match="as many times as values"):
        Table((0.0, 1.0), (0.0,))


@pytest.mark.parametrize("text, expected", [
    ("2e4 * ramp(0, 10)", lambda t: 2e4 * np.clip(t / 10, 0, 1)),
    ("0.001 * sin(2 * pi * t / 5)", lambda t: 0.001 * np.sin(2 * math.pi * t / 5)),
    ("-t**2 + max(t, 3) - step(4) * exp(-t)", lambda t: -t**2 + np.maximum(t, 3) - (t >= 4) * np.exp(-t)),
    ("clip(t, 1, 2) / sqrt(abs(-4))", lambda t: np.clip(t, 1, 2) / 2.0),
    ("5", lambda t: np.full_like(t, 5.0)),
])
def test_expressions_give_their_values(text, expected):
    t = np.linspace(-1.0, 12.0, 27)
    assert Expression(text)(t) == pytest.approx(expected(t), rel=1e-12, abs=1e-15)
    assert np.shape(Expression(text)(3.0)) == ()


@pytest.mark.parametrize("text, named", [
    ("__import__('os').system('true')", "a call other than"),
    ("t.real", "a Attribute"),
    ("open('x')", "the function 'open'"),
    ("x + 1", "the name 'x'"),
    ("t if t > 1 else 0", "a IfExp"),
    ("lambda t: t", "a Lambda"),
    ("[t]", "a List"),
    ("t // 2", "the operator FloorDiv"),
    ("'text'", "the constant 'text'"),
    ("sin(t, 2)", "takes 1 argument"),
    ("ramp(0, t=1)", "a call other than"),
    ("2 *", "not an expression"),
])
def test_anything_outside_the_vocabulary_is_refused_by_name(text, named):
    with pytest.raises(ValueError, match=named.replace("(", r"\(")) as info:
        Expression(text)
    assert repr(text) in str(info.value)


def test_other_values_are_refused():
    for bad in (True, None, {"t": [0]}, [1, 2]):
        with pytest.raises(ValueError, match="a time function"):
            time_function(bad)
