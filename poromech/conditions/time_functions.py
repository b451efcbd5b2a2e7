"""Time functions for boundary conditions: how a prescribed value (a displacement, a traction, a
pressure, a flux, a plate's force) follows time [s].

Two forms, both safe to take from a scenario file:

* a **table** of ``(t, value)`` pairs, interpolated linearly and held constant beyond its ends;
* an **expression** in ``t`` from a fixed vocabulary, parsed with Python's ``ast`` and evaluated
  by walking the tree (never ``eval``): numbers, ``t``, ``pi``, ``e``, the operators ``+ - * /
  **`` and parentheses, and the functions ``sin cos tan exp log sqrt abs min max`` and
  ``ramp(t0, t1)`` (0 before t0, 1 after t1, linear between), ``step(t0)`` (0 before t0, 1
  from it), ``clip(x, lo, hi)``. Anything else (names, attributes, subscripts, keywords,
  comparisons, lambdas) is refused with a message naming it.

A function is called with a scalar or an array of times and returns values of the same shape.
"""

from __future__ import annotations

import ast
import math
from dataclasses import dataclass

import numpy as np

_FUNCTIONS = {
    "sin": (np.sin, 1), "cos": (np.cos, 1), "tan": (np.tan, 1), "exp": (np.exp, 1), "log": (np.log, 1),
    "sqrt": (np.sqrt, 1), "abs": (np.abs, 1), "min": (np.minimum, 2), "max": (np.maximum, 2),
    "clip": (np.clip, 3),
}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_BINARY = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply, ast.Div: np.divide, ast.Pow: np.power}
_UNARY = {ast.USub: np.negative, ast.UAdd: np.positive}
VOCABULARY = "numbers, t, pi, e, + - * / ** and parentheses, " + ", ".join(sorted([*_FUNCTIONS, "ramp", "step"]))


class TimeFunction:
    """A prescribed value against time: call it with times [s]."""

    def __call__(self, t):
        raise NotImplementedError


@dataclass(frozen=True)
class Table(TimeFunction):
    """Piecewise linear through ``times`` (increasing) [s] and ``values``, constant beyond."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        t, v = np.asarray(self.times, dtype=float), np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.shape != v.shape or t.size < 1:
            raise ValueError(f"a time table needs as many times as values (at least one), got {t.size} and {v.size}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ValueError("a time table's times and values must be finite")
        if np.any(np.diff(t) <= 0):
            raise ValueError(f"a time table's times must increase, got {list(self.times)}")

    def __call__(self, t):
        """The interpolated values at ``t``."""
        return np.interp(t, self.times, self.values)


@dataclass(frozen=True)
class Expression(TimeFunction):
    """An expression in ``t`` from the module's vocabulary, e.g. ``"2e4 * ramp(0, 10)"`` or
    ``"0.001 * sin(2 * pi * t / 5)"``; parsed (and refused if outside the vocabulary) when made."""

    text: str

    def __post_init__(self) -> None:
        try:
            tree = ast.parse(self.text.strip(), mode="eval")
        except SyntaxError as exc:
            raise ValueError(f"time function {self.text!r}: not an expression ({exc.msg})") from None
        _check(tree.body, self.text)
        object.__setattr__(self, "_tree", tree.body)
        value = self(np.array([0.0, 1.0]))  # fails now, not in the middle of a run
        if np.shape(value) not in ((2,), ()):
            raise ValueError(f"time function {self.text!r}: does not give one value per time")

    def __call__(self, t):
        """The expression's values at ``t``."""
        t = np.asarray(t, dtype=float)
        with np.errstate(all="ignore"):
            return np.broadcast_to(_evaluate(self._tree, t), t.shape) + 0.0


def time_function(spec) -> TimeFunction:
    """A :class:`TimeFunction` from a scenario value: a number (constant), an expression string,
    or a table ``{"t": [...], "value": [...]}`` / a list of ``[t, value]`` pairs."""
    if isinstance(spec, TimeFunction):
        return spec
    if isinstance(spec, bool):
        raise ValueError(f"a time function cannot be {spec!r}")
    if isinstance(spec, (int, float)):
        return Table((0.0,), (float(spec),))
    if isinstance(spec, str):
        return Expression(spec)
    if isinstance(spec, dict) and set(spec) == {"t", "value"}:
        return Table(tuple(spec["t"]), tuple(spec["value"]))
    if isinstance(spec, (list, tuple)) and spec and all(isinstance(r, (list, tuple)) and len(r) == 2 for r in spec):
        return Table(tuple(float(r[0]) for r in spec), tuple(float(r[1]) for r in spec))
    raise ValueError(f"a time function is a number, an expression in t, {{t = [...], value = [...]}} or a list of "
                     f"[t, value] pairs; got {spec!r}")


def _check(node: ast.AST, text: str) -> None:
    def refuse(what: str):
        raise ValueError(f"time function {text!r}: {what} is not allowed (allowed: {VOCABULARY})")

    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            refuse(f"the constant {node.value!r}")
    elif isinstance(node, ast.Name):
        if node.id != "t" and node.id not in _CONSTANTS:
            refuse(f"the name {node.id!r}")
    elif isinstance(node, ast.BinOp):
        if type(node.op) not in _BINARY:
            refuse(f"the operator {type(node.op).__name__}")
        _check(node.left, text)
        _check(node.right, text)
    elif isinstance(node, ast.UnaryOp):
        if type(node.op) not in _UNARY:
            refuse(f"the operator {type(node.op).__name__}")
        _check(node.operand, text)
    elif isinstance(node, ast.Call):
        if not isinstance(node.func, ast.Name) or node.keywords:
            refuse("a call other than a plain function of the vocabulary")
        name = node.func.id
        arity = {"ramp": 2, "step": 1}.get(name) or (_FUNCTIONS[name][1] if name in _FUNCTIONS else None)
        if arity is None:
            refuse(f"the function {name!r}")
        if len(node.args) != arity:
            raise ValueError(f"time function {text!r}: {name}() takes {arity} argument(s), got {len(node.args)}")
        for arg in node.args:
            _check(arg, text)
    else:
        refuse(f"a {type(node).__name__}")


def _evaluate(node: ast.AST, t: np.ndarray):
    if isinstance(node, ast.Constant):
        return float(node.value)
    if isinstance(node, ast.Name):
        return t if node.id == "t" else _CONSTANTS[node.id]
    if isinstance(node, ast.BinOp):
        return _BINARY[type(node.op)](_evaluate(node.left, t), _evaluate(node.right, t))
    if isinstance(node, ast.UnaryOp):
        return _UNARY[type(node.op)](_evaluate(node.operand, t))
    args = [_evaluate(a, t) for a in node.args]
    name = node.func.id
    if name == "ramp":
        t0, t1 = args
        return np.clip((t - t0) / np.maximum(t1 - t0, 1e-300), 0.0, 1.0)
    if name == "step":
        return np.where(t >= args[0], 1.0, 0.0)
    return _FUNCTIONS[name][0](*args)
