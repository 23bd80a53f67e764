"""Random streams for numba kernels: xoshiro256** on a plain ``uint64[4]`` state array.

The state is an ordinary numpy array, so a checkpoint is a copy of it and a resumed run
continues the exact stream. :func:`seed_state` derives the state from an integer seed through
``numpy.random.SeedSequence(seed, spawn_key=(stream,))``: the seed fully determines every random
number of a run, and different ``stream`` numbers give independent streams (e.g. one per
engine component). All draws are ``@njit`` functions that advance the state in place.

Normal and exponential deviates come from 256-layer ziggurats (Marsaglia & Tsang, J. Stat.
Softw. 5 (2000)): one 64-bit draw gives the layer (low 8 bits) and a uniform (high 53 bits);
98.5% (normal) and 97.8% (exponential) of the draws return after one multiplication and one
comparison, the rest go to the wedge or tail (exact rejection), so the distributions are exact
up to the 53-bit resolution, with no logarithm on the critical path of an event loop (a draw
costs less than half of Marsaglia's polar method's; the measured figures are in docs/dsmc.md).
Draw functions are compiled with ``_nrt=False`` (no reference counting of the state array on
every call) and inlined: callers must be ``_nrt=False`` too, or every draw pays two atomic
reference-count updates, several times the cost of the draw itself.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


#: stream numbers of a simulation, the same in every engine: the initial condition, and the
#: dynamics (EDMD: bath kicks; DSMC: candidates and the bath)
STREAM_INIT, STREAM_DYNAMICS = 0, 1


def seed_state(seed: int, stream: int = 0) -> np.ndarray:
    """Fresh xoshiro256** state (uint64[4]) for ``seed`` and stream number ``stream``."""
    state = np.random.SeedSequence(int(seed), spawn_key=(int(stream),)).generate_state(4, np.uint64)
    if not state.any():  # the all-zero state is the one forbidden state
        state[0] = np.uint64(0x9E3779B97F4A7C15)
    return state


#: ziggurat constants (256 layers): the outermost layer edge R and the common layer area V
ZIGGURAT_R, ZIGGURAT_V = 3.654152885361008796, 0.00492867323399            # f = exp(-x^2/2)
ZIGGURAT_EXP_R, ZIGGURAT_EXP_V = 7.69711747013104972, 3.949659822581572e-3  # f = exp(-x)


def _ziggurat_tables(f, f_inverse, R, V):
    """Layer edges x_0 = V / f(R) > x_1 = R > ... > x_256 = 0 and f(x_i) of a decreasing f."""
    x = np.zeros(257)
    x[0] = V / f(R)
    x[1] = R
    for i in range(1, 255):
        x[i + 1] = f_inverse(f(x[i]) + V / x[i])
    return x, np.array([f(xi) for xi in x])


ZIGGURAT_X, ZIGGURAT_F = _ziggurat_tables(lambda x: math.exp(-0.5 * x * x),
                                          lambda y: math.sqrt(-2.0 * math.log(y)),
                                          ZIGGURAT_R, ZIGGURAT_V)
ZIGGURAT_EXP_X, ZIGGURAT_EXP_F = _ziggurat_tables(lambda x: math.exp(-x), lambda y: -math.log(y),
                                                  ZIGGURAT_EXP_R, ZIGGURAT_EXP_V)


@njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@njit(cache=True, _nrt=False)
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


@njit(cache=True, _nrt=False)
def uniform(state):
    """Uniform double in [0, 1) with 53 random bits."""
    return float(np.int64(next_uint64(state) >> np.uint64(11))) * (1.0 / 9007199254740992.0)


@njit(cache=True, _nrt=False, inline="always")
def _ziggurat_layer(state):
    """A layer i, a signed uniform u in [-1, 1) and the candidate x = u x_i from one draw."""
    bits = next_uint64(state)
    i = np.int64(bits & np.uint64(0xFF))
    u = float(np.int64(bits >> np.uint64(11))) * (2.0 / 9007199254740992.0) - 1.0
    return i, u, u * ZIGGURAT_X[i]


@njit(cache=True, _nrt=False)
def _ziggurat_slow(state, i, u, x):
    """The rare ziggurat cases: the tail beyond R (Marsaglia's method) or a wedge test."""
    while True:
        if i == 0:
            while True:
                t = -math.log(1.0 - uniform(state)) / ZIGGURAT_R
                if -2.0 * math.log(1.0 - uniform(state)) >= t * t:
                    return -(ZIGGURAT_R + t) if u < 0.0 else ZIGGURAT_R + t
        y = ZIGGURAT_F[i + 1] + (ZIGGURAT_F[i] - ZIGGURAT_F[i + 1]) * uniform(state)
        if y < math.exp(-0.5 * x * x):
            return x
        i, u, x = _ziggurat_layer(state)
        if abs(x) < ZIGGURAT_X[i + 1]:
            return x


@njit(cache=True, _nrt=False, inline="always")
def normal(state):
    """One standard normal deviate (ziggurat)."""
    i, u, x = _ziggurat_layer(state)
    if abs(x) < ZIGGURAT_X[i + 1]:
        return x
    return _ziggurat_slow(state, i, u, x)


@njit(cache=True, _nrt=False, inline="always")
def normal_pair(state):
    """Two independent standard normal deviates."""
    return normal(state), normal(state)


@njit(cache=True, _nrt=False, inline="always")
def _exponential_layer(state):
    """A layer i and the candidate x = u x_i (u uniform in [0, 1)) from one draw."""
    bits = next_uint64(state)
    i = np.int64(bits & np.uint64(0xFF))
    return i, float(np.int64(bits >> np.uint64(11))) * (1.0 / 9007199254740992.0) * ZIGGURAT_EXP_X[i]


@njit(cache=True, _nrt=False)
def _exponential_slow(state, i, x):
    """The rare cases: the tail beyond R (R plus a fresh deviate: memoryless) or a wedge test."""
    while True:
        if i == 0:
            return ZIGGURAT_EXP_R - math.log(1.0 - uniform(state))
        y = ZIGGURAT_EXP_F[i + 1] + (ZIGGURAT_EXP_F[i] - ZIGGURAT_EXP_F[i + 1]) * uniform(state)
        if y < math.exp(-x):
            return x
        i, x = _exponential_layer(state)
        if x < ZIGGURAT_EXP_X[i + 1]:
            return x


@njit(cache=True, _nrt=False, inline="always")
def exponential(state):
    """Exponential deviate of unit mean (ziggurat)."""
    i, x = _exponential_layer(state)
    if x < ZIGGURAT_EXP_X[i + 1]:
        return x
    return _exponential_slow(state, i, x)
