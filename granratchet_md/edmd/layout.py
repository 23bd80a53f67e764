"""The engine's state: its arrays (:class:`State`) and their column layout (module constants,
compile-time in numba).

``P`` (N, P_COLS) float64, one row per disk (64 bytes, one cache line): position at its own
clock ``t``, velocity, and the times of its candidate collision/crossing events (internal
times, ``inf`` = none). ``R`` (N, R_COLS) float64: the rarely read time of the last collision
(TC guard) and whether that collision was with the object (1) or a disk (0).
``Q`` (N, Q_COLS) int32, one row per disk (32 bytes): cell, collision counter, candidate
partner and the partner's counter at prediction, cell-crossing direction, cell-list links.
``O`` float64: the object and the run's clocks. ``par`` float64 / ``ipar`` int64: constants.
``cnt`` int64: counters and fill levels. The heap (``hkey``, ``hid``, ``hpos``), the cells
(``head``, ``roi_flag``, ``roi_list``, ``scratch``; the near-object region of the bath,
``near_flag``, ``near_list``), the body (``verts``, ``normals``, ``lengths``) and the bath's
random stream ``rng_state`` complete the state.
"""

from collections import namedtuple

#: every array of an EDMD state, handed to the kernels as one container (numba reads a
#: namedtuple of arrays field by field, and caches kernels taking it: it pickles by reference)
State = namedtuple("State", ["P", "R", "Q", "head", "O", "par", "ipar", "cnt", "hkey", "hid", "hpos",
                             "roi_flag", "roi_list", "scratch", "near_flag", "near_list", "verts", "normals",
                             "lengths", "rng_state"])

# P columns
X, Y, VX, VY, T, TCELL, TDISK, TOBJ = range(8)
P_COLS = 8
# R columns
TLAST, LASTOBJ = range(2)
R_COLS = 2
# Q columns
CX, CY, CNT, PART, PCNT, CDIR, NEXT, PREV = range(8)
Q_COLS = 8
# O entries: object position/velocity at its clock OT, ROI reference, next sample, clock offset,
# the energy ledger in units of m/2 (change of kinetic energy by disk-disk collisions, by
# object collisions (disk + object) and by bath kicks), the start of the current bath-kick
# round, the time of the next kick (inf without a bath), the sum of the disks' x-velocities
# (kept by kicks and object collisions, which change it, and set exactly at every sample), and
# the object's velocity at the start of the measured window (recorded with the first sample),
# and the time of the next sweep of near-object kicks (inf: none)
OX, OY, OV, OT, OXREF, TSAMP, TOFF, E_DD, E_OBJ, E_BATH, KROUND, TKICK, SUMVX, V_START, TNEAR = range(15)
O_LEN = 15
# par entries (T_START: the start of the measured window, from which collisions are logged;
# NEAR_DT, NEAR_A, NEAR_B: interval and OU constants of the near-object kick sweeps; NEAR_MARGIN:
# how far beyond the object's contact extent the near-object region reaches; SWAP_R2: the square
# of the distance beyond which a disk is a partner of the swap control; LAYER_H: the thickness of
# the contact layer sampled with the gas, 0 for none, :mod:`.layer`)
(LX, LY, WX, WY, SIGMA2, ALPHA_DD, EPS2, TC, BATH_DT, BATH_A, BATH_B, MARGIN, R_E,
 ALPHA_L, ALPHA_R, EXT_XMIN, EXT_XMAX, EXT_YMIN, EXT_YMAX, SAMPLE_DT, V_MIN, KICK_STEP, T_START,
 NEAR_DT, NEAR_A, NEAR_B, NEAR_MARGIN, SWAP_R2, LAYER_H) = range(29)
PAR_LEN = 29
# ipar entries (PREFETCH: software prefetch on, set from the state size, see kernel.py;
# SWAP: the molecular-chaos control [edmd] molecular_chaos = "swap")
NCX, NCY, HAS_OBJ, HAS_BATH, PREFETCH, SWAP = range(6)
IPAR_LEN = 6
# cnt entries
# (KNEXT: the disk kicked next; disk i is kicked at KROUND + (i + 1/2) KICK_STEP)
# (NEARKICK: the kicks of near-object sweeps, also counted in KICK; NNEAR: cells of the
# near-object region; SBASE: the index of the sample in row 0 of the sample buffer, which the
# window statistics drain between chunks; SWAPS, SWAPFAIL: exchanges of the swap control, and
# object collisions after which no far disk was leaving)
(EVENTS, DD, OBJC, CROSS, KICK, INVALID, TCACT, ROIEV, SHIFTS, NLOG, NSAMP, NROI, KNEXT, NEARKICK,
 NNEAR, SBASE, SWAPS, SWAPFAIL) = range(18)
CNT_LEN = 18
#: the counters a stepper reports, by name (granratchet_md.results.COUNTERS says what each counts)
COUNTER_SLOTS = {"events": EVENTS, "collisions": DD, "object_collisions": OBJC, "cell_crossings": CROSS,
                 "bath_kicks": KICK, "near_kicks": NEARKICK, "invalidated": INVALID, "tc_activations": TCACT,
                 "region_updates": ROIEV, "clock_shifts": SHIFTS, "swaps": SWAPS, "swap_failures": SWAPFAIL}
# crossing directions
PLUS_X, MINUS_X, PLUS_Y, MINUS_Y = range(4)
#: the clock is shifted back by SHIFT when the next event lies beyond 2 SHIFT (exact: Sterbenz)
SHIFT = 1024.0
#: version of this layout, stored with every checkpoint (a checkpoint of another layout is
#: refused): 2 = bath kicks on the round-robin schedule (O[KROUND], O[TKICK], cnt[KNEXT]);
#: 3 = R[LASTOBJ], O[SUMVX] and the nine-column collision log; 4 = the log holds the measured
#: window only, O[V_START], frames kept by the driver's writer; 5 = near-object kicks
#: (near_flag, near_list, O[TNEAR], cnt[NEARKICK], cnt[NNEAR]) and the ten-column collision log;
#: 6 = the sample buffer drained between chunks (cnt[SBASE]); 7 = the swap control (par[SWAP_R2],
#: ipar[SWAP], cnt[SWAPS], cnt[SWAPFAIL]) instead of the move-away control; 8 = the contact
#: layer's columns in the sample rows (records.LAYER_SAMPLE_DTYPE, par[LAYER_H])
STATE_LAYOUT = 8
