"""Random streams for numba kernels: xoshiro256** on a plain ``uint64[4]`` state array.

The state is an ordinary numpy array, so a checkpoint is a copy of it and a resumed run
continues the exact stream. :func:`seed_state` derives the state from an integer seed through
``numpy.random.SeedSequence(seed, spawn_key=(stream,))``: the seed fully determines every random
number of a run, and different ``stream`` numbers give independent streams (e.g. one per
engine component). All draws are ``@njit`` functions that advance the state in place.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def seed_state(seed: int, stream: int = 0) -> np.ndarray:
    """Fresh xoshiro256** state (uint64[4]) for ``seed`` and stream number ``stream``."""
    state = np.random.SeedSequence(int(seed), spawn_key=(int(stream),)).generate_state(4, np.uint64)
    if not state.any():  # the all-zero state is the one forbidden state
        state[0] = np.uint64(0x9E3779B97F4A7C15)
    return state


@njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@njit(cache=True)
def next_uint64(state):
    """Next 64-bit output of xoshiro256** (Blackman & Vigna)."""
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    result = _rotl(s1 * np.uint64(5), 7) * np.uint64(9)
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    state[0] = s0
    state[1] = s1
    state[2] = s2
    state[3] = s3
    return result


@njit(cache=True)
def uniform(state):
    """Uniform double in [0, 1) with 53 random bits."""
    return float(next_uint64(state) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def normal_pair(state):
    """Two independent standard normal deviates (Marsaglia's polar method)."""
    while True:
        u = 2.0 * uniform(state) - 1.0
        v = 2.0 * uniform(state) - 1.0
        s = u * u + v * v
        if 0.0 < s < 1.0:
            f = math.sqrt(-2.0 * math.log(s) / s)
            return u * f, v * f


@njit(cache=True)
def normal(state):
    """One standard normal deviate."""
    return normal_pair(state)[0]


@njit(cache=True)
def exponential(state):
    """Exponential deviate of unit mean."""
    return -math.log(1.0 - uniform(state))
