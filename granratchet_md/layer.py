"""The contact layer: the state of the disks within a thin layer over the object's flat faces.

EDMD samples, with the gas, the disks whose centre lies within ``h`` (``[edmd] contact_layer``
sigma) of the contact surface over a flat face, separately for the left faces (outward normal
n_x < 0) and the right faces (n_x >= 0), and one layer further out (``h <= s < 2 h``):
:mod:`granratchet_md.edmd.layer`. The layer over the faces of one side has the area
``h L_side`` (``L_side``: the sum of their lengths); the bulk density is
``n = N / (A_box - A_excluded)``. Per side the summary reports (dimensionless, with errors
from the correlated samples, :mod:`granratchet_md.statistics`):

* ``layer_density_<side>``: the mean density of the layer, ``<N_in> / (n h L_side)``;
* ``contact_density_<side>``: the density at contact, extrapolated linearly from the two
  layers, ``<3 N_in - N_out> / (2 n h L_side)`` (exact to O(h^2)): in an elastic equilibrium
  the flat wall's contact value ``beta p / n = 1 + 2 phi chi`` (eq. "enskog"'s chi; the contact
  theorem, docs/derivations.md);
* ``layer_temperature_<side>``: ``(m/2) <sum |v - u|^2> / <N_in>`` over T_g (u: the gas's mean
  velocity at the sample): 1 in an elastic equilibrium, where velocities do not depend on
  positions;
* ``layer_normal_velocity_<side>``: ``<sum (v - V e_x).n> / <N_in>`` in units of
  sqrt(T_g/m), outward positive: 0 in an elastic equilibrium, and near 0 in any stationary
  state (no disk accumulates over a face; what flows in and does not leave along the normal
  leaves along the face: -0.004 ... -0.007 at alpha_2 = 0.1 in the paper run);
* ``layer_leaving_fraction_<side>``: the share of the inner layer's disks that move away from
  the face, ``<N_leaving> / <N_in>`` with ``(v - V e_x).n > 0``: 1/2 in an elastic equilibrium
  (the velocities at contact are Maxwellian, even in v.n). A face of restitution alpha sends
  each disk away at alpha times its normal speed of approach, so the disks leaving stay 1/alpha
  times as long in the layer as they took to arrive: without recollisions and with a face that
  does not move, the share is 1 / (1 + alpha) and the layer's density over its elastic value
  (1 + 1/alpha) / 2 (docs/derivations.md, "What the layer is made of", which measures how far
  from that an inelastic face is).

A side without flat faces (a disk-shaped object) reports None.
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import FLAT_TOLERANCE
from .records import LAYER_SIDES
from .statistics import block_average, jackknife

#: the layer's series per side in the window statistics: N_in, (3 N_in - N_out) / 2,
#: sum |v - u|^2 and sum (v - V e_x).n over the inner layer and its disks leaving the face, at
#: the end of each interval
INNER, CONTACT, SPREAD, NORMAL, LEAVING = range(5)
SERIES_PER_SIDE = 5
N_SERIES = SERIES_PER_SIDE * len(LAYER_SIDES)
#: the summary keys of the contact layer (None where there is none: DSMC, the theory, no object)
LAYER_KEYS = ("layer_thickness",) + tuple(f"{key}_{side}{err}" for side in LAYER_SIDES
                                          for key in ("layer_density", "contact_density", "layer_temperature",
                                                      "layer_normal_velocity", "layer_leaving_fraction")
                                          for err in ("", "_err"))


def layer_thickness(spec) -> float | None:
    """h, the contact layer's thickness (length): ``[edmd] contact_layer`` sigma; None without an object."""
    return spec.edmd.contact_layer * spec.gas.diameter if spec.object is not None else None


def henderson_contact(phi: float) -> float:
    """Henderson's hard-disk contact value g(sigma) = (1 - 7 phi/16) / (1 - phi)^2 (eq. "enskog"'s chi)."""
    return (1.0 - 7.0 * phi / 16.0) / (1.0 - phi) ** 2


def wall_contact(phi: float) -> float:
    """Contact density at a flat hard wall over n: the pressure factor Z = 1 + 2 phi g(sigma)
    (contact theorem), = (1 + phi^2/8) / (1 - phi)^2 with Henderson's g(sigma)."""
    return 1.0 + 2.0 * phi * henderson_contact(phi)


def side_lengths(body) -> dict:
    """``{side: L_side}``: the summed length of the flat faces of each side (units of sigma)."""
    left = body.normals[:, 0] < -FLAT_TOLERANCE
    return {"left": float(np.sum(body.edge_lengths[left])), "right": float(np.sum(body.edge_lengths[~left]))}


def bulk_density(spec, body) -> float:
    """n = N / (A_box - A_excluded): disks per unit of the area their centres can reach."""
    box = spec.gas.box
    return spec.gas.n_disks / (box[0] * box[1] - body.excluded_area)


def interval_series(samples, n_disks: int) -> np.ndarray:
    """The layer's series (rows: the samples, ``records.LAYER_SAMPLE_DTYPE``; N_SERIES columns)."""
    out = np.empty((len(samples), N_SERIES))
    ux, uy = samples["sum_vx"] / n_disks, samples["sum_vy"] / n_disks
    for k, side in enumerate(LAYER_SIDES):
        inner, outer = samples[f"layer_{side}_inner"], samples[f"layer_{side}_outer"]
        col = k * SERIES_PER_SIDE
        out[:, col + INNER] = inner
        out[:, col + CONTACT] = 1.5 * inner - 0.5 * outer
        out[:, col + SPREAD] = (samples[f"layer_{side}_v2"] - 2.0 * (ux * samples[f"layer_{side}_vx"]
                                                                    + uy * samples[f"layer_{side}_vy"])
                                + inner * (ux * ux + uy * uy))
        out[:, col + NORMAL] = samples[f"layer_{side}_vn"]
        out[:, col + LEAVING] = samples[f"layer_{side}_leaving"]
    return out


def layer_summary(spec, body, h: float, blocks, means, gas_blocks, gas_means) -> dict:
    """The summary keys of the module docstring (``_err`` beside each) and ``layer_thickness``.

    ``blocks``, ``means``: the block means and exact means of :func:`interval_series`'s
    columns; ``gas_blocks``, ``gas_means``: those of u_x, u_y and sum |v|^2 / N (for T_g)."""
    m = spec.gas.mass
    n = bulk_density(spec, body)
    summary = {"layer_thickness": h}

    def t_g(a, b, c):
        return 0.5 * m * (c - a * a - b * b)

    lengths = side_lengths(body)
    for k, side in enumerate(LAYER_SIDES):
        col = k * SERIES_PER_SIDE
        length = lengths[side]
        stats = dict.fromkeys(("layer_density", "contact_density", "layer_temperature",
                               "layer_normal_velocity", "layer_leaving_fraction"), (None, None))
        if length > 0.0:
            area = n * h * length
            stats["layer_density"] = (float(means[col + INNER]) / area,
                                      block_average(blocks[col + INNER])[1] / area)
            stats["contact_density"] = (float(means[col + CONTACT]) / area,
                                        block_average(blocks[col + CONTACT])[1] / area)
        if length > 0.0 and means[col + INNER] > 0.0:
            pick = [col + INNER, col + SPREAD, col + NORMAL]
            series = [*blocks[pick], *gas_blocks]
            values = [*means[pick], *gas_means]
            stats["layer_temperature"] = jackknife(
                lambda c, s2, sn, a, b, v2: 0.5 * m * s2 / c / t_g(a, b, v2), *series, means=values)
            stats["layer_normal_velocity"] = jackknife(
                lambda c, s2, sn, a, b, v2: sn / c / math.sqrt(t_g(a, b, v2) / m), *series, means=values)
            stats["layer_leaving_fraction"] = jackknife(lambda c, leaving: leaving / c, blocks[col + INNER],
                                                        blocks[col + LEAVING],
                                                        means=[means[col + INNER], means[col + LEAVING]])
        for key, (value, err) in stats.items():
            summary[f"{key}_{side}"], summary[f"{key}_{side}_err"] = value, err
    return summary
