"""The on-disk rows of ``keep_logs``: appended in order, mapped back exactly, maps that outlive
a reset or the spill itself."""

import numpy as np

from granratchet_md.records import COLLISION_LOG_DTYPE
from granratchet_md.spill import Spill


def rows(n, start=0):
    out = np.zeros(n, COLLISION_LOG_DTYPE)
    out["time"] = np.arange(start, start + n) * 0.5
    out["object"] = np.arange(start, start + n) % 3
    out["V_after"] = np.sin(np.arange(start, start + n))
    return out


def test_rows_come_back_in_order_and_exact():
    spill = Spill(COLLISION_LOG_DTYPE, "test")
    assert len(spill.rows()) == 0 and spill.rows().dtype == COLLISION_LOG_DTYPE
    spill.append(rows(5))
    spill.append(rows(0))
    spill.append(rows(7, start=5))
    got = spill.rows()
    assert spill.count == 12 and not got.flags.writeable
    np.testing.assert_array_equal(np.asarray(got), rows(12))


def test_maps_outlive_a_reset_and_the_spill():
    spill = Spill(np.float64, "test")
    spill.append(np.arange(4.0))
    before = spill.rows()
    spill.reset(np.array([9.0]))
    np.testing.assert_array_equal(before, np.arange(4.0))
    np.testing.assert_array_equal(spill.rows(), [9.0])
    spill.append([1, 2])                       # converted to the spill's dtype
    after = spill.rows()
    spill.close()
    del spill
    np.testing.assert_array_equal(after, [9.0, 1.0, 2.0])
    np.testing.assert_array_equal(before, np.arange(4.0))
