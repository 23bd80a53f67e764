"""Column layout of the engine's state arrays (module constants, compile-time in numba).

``P`` (N, P_COLS) float64, one row per disk: position at its own clock ``t``, velocity, and the
times of its candidate events (absolute internal times, ``inf`` = none).
``Q`` (N, Q_COLS) int64, one row per disk: cell, collision counter, candidate partner and the
partner's counter at prediction, cell-crossing direction, cell-list links.
``O`` float64: the object and the run's clocks. ``par`` float64 / ``ipar`` int64: constants.
``cnt`` int64: counters and fill levels.
"""

# P columns
X, Y, VX, VY, T, TCELL, TDISK, TOBJ, TKICK, TLAST = range(10)
P_COLS = 10
# Q columns
CX, CY, CNT, PART, PCNT, CDIR, NEXT, PREV = range(8)
Q_COLS = 8
# O entries: object position/velocity at its clock OT, ROI reference, next sample, clock offset
OX, OY, OV, OT, OXREF, TSAMP, TOFF = range(7)
O_LEN = 7
# par entries
(LX, LY, WX, WY, SIGMA2, ALPHA_DD, EPS2, TC, BATH_DT, BATH_A, BATH_B, MARGIN, R_E,
 ALPHA_L, ALPHA_R, EXT_XMIN, EXT_XMAX, EXT_YMIN, EXT_YMAX, SAMPLE_DT) = range(20)
PAR_LEN = 20
# ipar entries
NCX, NCY, HAS_OBJ, HAS_BATH = range(4)
IPAR_LEN = 4
# cnt entries
(EVENTS, DD, OBJC, CROSS, KICK, INVALID, TCACT, ROIEV, SHIFTS, NLOG, NSAMP, NROI) = range(12)
CNT_LEN = 12
COUNTER_NAMES = ("events", "collisions", "object_collisions", "cell_crossings", "bath_kicks",
                 "invalidated", "tc_activations", "region_updates", "clock_shifts")
# crossing directions
PLUS_X, MINUS_X, PLUS_Y, MINUS_Y = range(4)
#: the clock is shifted back by SHIFT when the next event lies beyond 2 SHIFT (exact: Sterbenz)
SHIFT = 1024.0
