"""Point loops compiled once per constitutive law, and cached on disk like every other kernel.

A discretisation's loop over points calls the law's update (its signature is documented in
``poromech.materials.elastic``). Written as a closure over the law, such a loop compiles again in
every process: Numba keys a closure's disk cache on a pickle of the captured function, and that
pickle differs from one process to the next, so the cache never hits. Here the loop is written
once, at module level, as a *template* that calls the placeholder :func:`law_update` (or another
placeholder made by :func:`placeholder`); :func:`law_kernel` compiles a copy of the template whose
placeholders are bound to the given kernels, under a name that carries a fingerprint of their
source. Each law gets its own cache entry, and an edited law a new one.

The fingerprint covers the source file of each bound kernel and of the modules and kernels it
names (one level deep: ``drucker_prager.update`` names the decohesion module). A change deeper
than that is not seen; clear the ``__pycache__`` folders after editing such a helper, as for any
Numba-cached kernel. A law without a source file (typed at a prompt) or made by a factory (a
closure: its laws would share one source) is compiled for the process and not cached.
"""

from __future__ import annotations

import hashlib
import inspect
import types
from functools import lru_cache
from pathlib import Path

from numba import njit
from numba.core.registry import CPUDispatcher

_PLACEHOLDER = "_bound_per_law"


def placeholder(name: str):
    """A module-level stand-in, named ``name``, for a kernel that :func:`law_kernel` binds; it
    raises if a template is ever run without being bound."""

    def unbound(*args):
        raise NotImplementedError(f"{name} is bound per law by poromech.materials.compiled.law_kernel")

    unbound.__name__ = unbound.__qualname__ = name
    setattr(unbound, _PLACEHOLDER, True)
    return unbound


law_update = placeholder("law_update")
law_update.__doc__ = """The law's point update in a template: ``status = law_update(params, strain, state_old,
stress, state_new, tangent)``."""


def _file_of(value) -> Path | None:
    if isinstance(value, CPUDispatcher):
        value = value.py_func
    if not isinstance(value, (types.ModuleType, types.FunctionType)):
        return None
    try:
        source = inspect.getsourcefile(value)
    except TypeError:  # a built-in module
        return None
    return Path(source) if source is not None else None


def _source_files(function) -> set[Path]:
    """The file that defines ``function`` and those of the modules and kernels it names."""
    own = _file_of(function)
    if own is None:
        raise ValueError(f"{function!r} has no source file")
    py_func = function.py_func if isinstance(function, CPUDispatcher) else function
    named = (_file_of(py_func.__globals__.get(name)) for name in py_func.__code__.co_names)
    return {own, *(path for path in named if path is not None)}


def _fingerprint(bound: dict) -> str:
    digest = hashlib.sha256()
    for name, function in sorted(bound.items()):
        py_func = function.py_func if isinstance(function, CPUDispatcher) else function
        if py_func.__closure__ is not None:  # two laws of one factory share their source
            raise ValueError(f"{py_func.__qualname__} is a closure")
        digest.update(f"{name}={py_func.__module__}.{py_func.__qualname__};".encode())
        code = py_func.__code__  # two functions of one name in one file differ here
        constants = tuple(c for c in code.co_consts if not isinstance(c, types.CodeType))  # no addresses
        digest.update(code.co_code + repr(constants).encode())
        for path in sorted(_source_files(function)):
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


@lru_cache(maxsize=None)
def _compile(template, options: tuple, bound: tuple):
    bindings = dict(bound)
    for name in bindings:
        if not getattr(template.__globals__.get(name), _PLACEHOLDER, False):
            raise ValueError(f"{template.__qualname__} has no placeholder {name!r} to bind")
    namespace = dict(template.__globals__, **bindings)
    function = types.FunctionType(template.__code__, namespace, template.__name__, template.__defaults__)
    function.__module__ = template.__module__
    try:
        function.__qualname__ = f"{template.__qualname__}.{_fingerprint(bindings)}"
        cache = True
    except (OSError, TypeError, ValueError):  # a law typed at a prompt or made by a factory: compiled, not cached
        function.__qualname__ = template.__qualname__
        cache = False
    return njit(cache=cache, **dict(options))(function)


def law_kernel(template, *, parallel: bool = False, error_model: str = "python", **bound):
    """The template compiled with its placeholders bound, e.g.
    ``law_kernel(point_loop, parallel=True, law_update=law.update)``; the same arguments give
    the same dispatcher."""
    return _compile(template, (("parallel", parallel), ("error_model", error_model)), tuple(sorted(bound.items())))
