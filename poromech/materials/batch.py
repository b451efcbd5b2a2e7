"""Vectorise a point-wise law over many points with a Numba ``prange`` loop.

``batch = batch_update(law.update)`` returns a compiled function
``batch(params, strain, state_old, stress, state_new, tangent, status)`` over arrays of shape
(N, 6), (N, n_state), (N, 6), (N, n_state), (N, 6, 6) and (N,). Each point is independent, so
the loop runs on all threads that Numba is allowed (``numba.set_num_threads``); the same kernel
body is what a CUDA variant would launch per thread. Compiled once per law and cached on disk
(:mod:`poromech.materials.compiled`).
"""

from __future__ import annotations

from numba import prange

from .compiled import law_kernel, law_update


def _batch(params, strain, state_old, stress, state_new, tangent, status):
    for i in prange(strain.shape[0]):
        status[i] = law_update(params, strain[i], state_old[i], stress[i], state_new[i], tangent[i])


def batch_update(update):
    """The point loop of ``_batch`` over the law ``update``."""
    return law_kernel(_batch, parallel=True, law_update=update)
