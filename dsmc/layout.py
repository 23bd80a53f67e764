"""The DSMC state: its arrays (:class:`State`) and the slot layout of ``par``, ``sc`` and ``cnt``.

``gas`` (N, 3) float64: one row per disk, ``v_x, v_y, w`` with ``w = exp(Gamma (t_i - t_ref))``
of the time t_i the disk was last touched (:mod:`dsmc.kernel`). ``par`` float64: constants.
``sc`` float64: the scalar state (time, next candidate, V, majorants, the lazy gas sums).
``cnt`` int64: counters, the sample and kick indices, the rows of the collision log in use, the
ring of pre-drawn pairs. ``rng``: the
xoshiro256** state of the dynamics. ``table``: the body's impact table
(:attr:`granratchet_md.geometry.Body.impact_table`). ``V`` (K,): the velocities of the K
objects (``[dsmc] test_objects``), ``V_start`` (K,) theirs at the start of the measured window.
``seen`` (N, ceil(K / 64)) uint64: the recollision memory, one bit per disk and object (bit
``k % 64`` of word ``k // 64``), set when disk j meets object k and cleared (the disk's whole
row) at the disk's every disk-disk collision. An object collision is a recollision when its bit
is set: the disk's previous collision among its disk-disk collisions and those with this object
was with this object (other test objects, which are not part of this object's system, do not
interrupt it). Empty without object; 256 KB for N = 2000 and K = 1024, so it stays in the L2
cache.
``speed_tree`` (K + 1,) int64: the Fenwick tree of the objects' speed quanta
(:mod:`dsmc.speed_tree`), a function of V rebuilt by every kernel call (not checkpointed).
"""

from collections import namedtuple

import numpy as np

#: every array of a DSMC state, handed to the kernels as one container
State = namedtuple("State", ["gas", "sc", "cnt", "par", "rng", "table", "V", "V_start", "seen", "speed_tree"])

# ------------------------------------------------------------------ the kernel's registers
#: the lazy gas sums S1 = sum w v (x, y), S2 = sum w^2 |v|^2, S0 = sum w^2 (:mod:`dsmc.bath`)
Sums = namedtuple("Sums", ["s1x", "s1y", "s2", "s0"])
#: the majorant of the disk-disk |g|, the part c0 = k sqrt(T_est/m) + |u| common to every
#: object's majorant of a disk's speed relative to it (object k's is c0 + q m_k,
#: :mod:`dsmc.speed_tree`) and 1 / c0, the object candidates' rate R_obj and 1 / R
Bounds = namedtuple("Bounds", ["g_max", "w_max", "inv_w_max", "rate_obj", "inv_rate"])
#: the OU weight W = exp(Gamma (t_w - t_ref)) of the last candidate and 1 / W
Weight = namedtuple("Weight", ["w", "inv_w"])
#: candidates, collisions and bound violations, disk-disk and object
Counts = namedtuple("Counts", ["cand_dd", "coll_dd", "cand_obj", "coll_obj", "viol_dd", "viol_obj"])
#: an object candidate: V after it, accepted, above its bound, the contact normal, the disk, u
#: (the disks' mean x-velocity just before it) and the disk's approach speed -(v - V x).n
Hit = namedtuple("Hit", ["V_after", "accepted", "violated", "nx", "ny", "disk", "u", "approach"])
#: the constants of a kernel call, from ``par``: R_dd / g_max, one object's candidate rate per
#: unit of its majorant and its inverse (0 without objects), T_b / m, (1 + alpha_dd) / 2, eps^2, Gamma, bath on, prefetch on, K,
#: reaction, N (float), majorant factor, the speed quantum q and 1 / q, the speed tree's first step
Consts = namedtuple("Consts", ["rate_dd", "rate_obj", "inv_rate_obj", "tb_m", "half_1pa", "eps2", "gamma", "bath", "prefetch",
                               "objects", "reaction", "n", "k", "quantum", "inv_quantum", "top"])

# ------------------------------------------------------------------ parameter slots (par)
P_N = 0            # number of disks
P_MASS = 1         # m
P_ALPHA_DD = 2     # alpha_dd (eq. "rulesdd")
P_TB_M = 3         # T_b / m
P_GAMMA = 4        # Gamma = 1 / tau_b (0: bath off)
P_EPS2 = 5         # eps^2 = m / M
P_RATE_DD = 6      # sigma N (N-1) chi_dd / A: R_dd = P_RATE_DD * g_max
P_RATE_OBJ = 7     # W N chi_wall / A (W the body's largest width): object k's candidate rate is
                   # P_RATE_OBJ (c0 + q m_k), R_obj their sum over the K objects (0 without object)
P_K = 8            # majorant factor k
P_T_START = 9      # start of the measured window
P_T_END = 10       # end of the measured window
P_DT_SAMPLE = 11   # sample interval
P_REBASE = 12      # rebase the OU weights when Gamma (t - t_ref) exceeds this
P_N_INTERVALS = 13 # K: samples at t_start + k dt for k < K and at t_end for k = K
P_KICK_H = 14      # split bath: OU(h) kick of every disk at (k + 1/2) h (0: exact lazy bath)
P_KICK_A = 15      # split bath: exp(-Gamma h)
P_KICK_S = 16      # split bath: sqrt(T_b/m (1 - exp(-2 Gamma h)))
P_PREFETCH = 17    # 1: prefetch the rows of the pre-drawn pairs (set from PREFETCH_MIN_DISKS)
P_OBJECTS = 18     # K, the number of objects (0 without object)
P_REACTION = 19    # 1: the object acts back on the gas (K = 1); 0: test objects (K >= 2)
P_AT_REST = 20     # 1: the split bath's noise projected onto zero total momentum ([dsmc] gas_at_rest)
P_QUANTUM = 21     # q: the speed quantum of the objects' majorants, a power of two (:mod:`dsmc.speed_tree`)
P_TREE_TOP = 22    # the largest power of two <= K (the speed tree's first step)
N_PAR = 23

# ------------------------------------------------------------------ scalar state slots (sc)
#: version of the state layout below, stored with every checkpoint (another layout is refused):
#: 2 = 1 / W carried in the state (S_INV_W); 3 = K objects (V, V_start), recollision flags
#: (last) and the nine-column collision log; 4 = the log's rows in use in cnt (C_NLOG);
#: 5 = ``last`` int32 (int8 wrapped: it missed the recollisions of objects 127 and up and took
#: objects 256 apart for one another); 6 = the sample buffer drained between chunks (C_SAMPLE_BASE);
#: 7 = the recollision memory per object (``epoch``, ``seen`` instead of ``last``);
#: 8 = a majorant per object (S_W_MAX holds their common part c0);
#: 9 = the recollision memory as one bit per disk and object (``seen`` uint64, no ``epoch``)
STATE_LAYOUT = 9
S_TIME = 0         # current time (all events before it are done)
S_T_NEXT = 1       # time of the next candidate (drawn, not yet processed)
S_G_MAX = 2        # disk-disk majorant of |g|
S_W_MAX = 3        # c0 = k sqrt(T_est/m) + |u|: every object's majorant of a disk's speed
                   # relative to it is c0 + q m_k
S_T_REF = 4        # reference time of the OU weights w_i
S_S1X = 5          # sum_i w_i v_x,i   (gas sums of the lazy state, see the module docstring)
S_S1Y = 6          # sum_i w_i v_y,i
S_S2 = 7           # sum_i w_i^2 |v_i|^2
S_S0 = 8           # sum_i w_i^2
S_W_NOW = 9        # the weight W = exp(Gamma (t_w - t_ref)) of the last candidate ...
S_T_W = 10         # ... at time t_w (exact bath: W is carried from candidate to candidate)
S_INV_W = 11       # 1 / W, carried alongside (part of the state: recomputing it at a chunk
                   # boundary would change the trajectory by round-off)
N_SC = 12

# ------------------------------------------------------------------ counters (cnt)
C_CAND_DD = 0      # disk-disk candidates
C_COLL_DD = 1      # accepted disk-disk collisions
C_CAND_OBJ = 2     # object candidates
C_COLL_OBJ = 3     # object-disk collisions
C_VIOL_DD = 4      # disk-disk candidates above g_max
C_VIOL_OBJ = 5     # object candidates above w_max
C_SAMPLE = 6       # index k of the next sample (time t_start + k dt)
C_REBASES = 7      # rebases: exact recomputations of the gas sums (the OU reference moved)
C_KICK = 8         # index k of the next split-bath kick (time (k + 1/2) h)
C_NLOG = 9         # rows of the collision log in use
C_RING_HEAD = 10   # the pairs of the next PREFETCH_DEPTH disk-disk candidates are drawn early,
C_RING = 11        # so their rows can be prefetched: a ring of (i, j) from C_RING (-1: not drawn)
PREFETCH_DEPTH = 4
#: prefetch only from this many disks on (24 B each: below, the gas sits in the L1/L2 cache and
#: the prefetches only cost instructions; the measured effect is in docs/dsmc.md)
PREFETCH_MIN_DISKS = 8192
C_SAMPLE_BASE = C_RING + 2 * PREFETCH_DEPTH   # the index of the sample in row 0 of the sample
                                              # buffer (the window statistics drain it)
N_CNT = C_SAMPLE_BASE + 1


def new_arrays():
    """Zeroed ``sc``, ``cnt`` and ``par`` arrays (numpy) of the slot layouts above."""
    return np.zeros(N_SC), np.zeros(N_CNT, dtype=np.int64), np.zeros(N_PAR)
