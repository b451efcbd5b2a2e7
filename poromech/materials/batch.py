"""Vectorise a point-wise law over many points with a Numba ``prange`` loop.

``batch = batch_update(law.update)`` returns a compiled function
``batch(params, strain, state_old, stress, state_new, tangent, status)`` over arrays of shape
(N, 6), (N, n_state), (N, 6), (N, n_state), (N, 6, 6) and (N,). Each point is independent, so
the loop runs on all threads that Numba is allowed (``numba.set_num_threads``); the same kernel
body is what a CUDA variant would launch per thread.
"""

from __future__ import annotations

from functools import lru_cache

from numba import njit, prange


@lru_cache(maxsize=None)
def batch_update(update):
    @njit(parallel=True)
    def batch(params, strain, state_old, stress, state_new, tangent, status):
        for i in prange(strain.shape[0]):
            status[i] = update(params, strain[i], state_old[i], stress[i], state_new[i], tangent[i])

    return batch
