"""Numba kernels compiled twice: on one thread for small batches, on all threads for large ones.

numba (0.68) names a kernel's on-disk cache after the function and keys its entries by signature and machine, not
by compile options, so a serial and a parallel dispatcher of one Python function share one cache and load each
other's code: whichever was compiled first ran for both (the parallel propel, pose, watch and body-gap kernels
ran on one thread; numba issue #8085 reports the symptom). `serial_and_parallel` gives each its own name.
"""

from __future__ import annotations

import hashlib
import types

import numba

# below this many fish one thread is faster than waking the pool (2 cores: the path kernel breaks even at ~500
# fish, the pose at ~2,000; propel's coasting loops never do, and run on one thread)
PARALLEL_MIN_FISH = 2_000


def _renamed(fn, suffix: str):
    """A copy of the function fn whose qualified name ends in suffix (its code, globals and defaults shared)."""
    twin = types.FunctionType(fn.__code__, fn.__globals__, f"{fn.__name__}_{suffix}", fn.__defaults__,
                              fn.__closure__)
    twin.__qualname__ = f"{fn.__qualname__}_{suffix}"
    twin.__module__, twin.__doc__ = fn.__module__, fn.__doc__
    return twin


def _options_tag(options) -> str:
    """A short name for compile options, the same in every process (sets sorted: their order is not)."""
    items = sorted((k, sorted(v) if isinstance(v, (set, frozenset)) else v) for k, v in options.items())
    return hashlib.sha1(repr(items).encode()).hexdigest()[:8]


def serial_and_parallel(fn, **options):
    """(serial, parallel) cached numba dispatchers of fn (whose loops over items use numba.prange), compiled
    with options (fastmath, error_model…); each has its own on-disk cache, named by the options too (one function
    made into twins twice, with other options, does not share one either)."""
    tag = _options_tag(options)
    return (numba.njit(cache=True, **options)(_renamed(fn, f"serial_{tag}")),
            numba.njit(cache=True, parallel=True, **options)(_renamed(fn, f"parallel_{tag}")))
