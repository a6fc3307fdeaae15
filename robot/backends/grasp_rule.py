"""Geometric rules for when a tool would hold an object (the kinematic backend's physics substitute).

- Gripper (:func:`objects_between_fingers`): an object is gripped when its extent along the closing
  axis lies between the pads (a closing finger pushes it to the middle) and is no wider than their
  opening, it overlaps the pads across and along the approach axis, and friction can carry it with
  a margin for the lift's acceleration (``2 mu F >= m g (1 + LIFT_MARGIN)``).
- Suction: the same rim probe as the MuJoCo backend (:class:`robot.backends.suction.SealProbe`), plus
  the weight check ``m g (1 + LIFT_MARGIN) <= hold force``.

Extents come from MuJoCo's geometry (support functions of the primitives, mesh vertices), so the
rules see the same objects the physics does.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import mujoco
import numpy as np

GRAVITY = 9.81  # [m/s^2]
#: extra load a held object must bear while the arm accelerates it upward [-] (0.25 g = 2.5 m/s^2)
LIFT_MARGIN = 0.25
#: how much an object must overlap the pads across and along the approach axis to be squeezed [m]
MIN_PAD_OVERLAP_M = 0.003


def geom_support(model: mujoco.MjModel, data: mujoco.MjData, geom: int, u: np.ndarray) -> tuple[float, float]:
    """The interval [lo, hi] [m] that geom ``geom`` covers along the world unit vector ``u``."""
    c = data.geom_xpos[geom]
    R = data.geom_xmat[geom].reshape(3, 3)
    s = model.geom_size[geom]
    g = geom
    t = model.geom_type[g]
    mid = float(c @ u)
    ul = R.T @ u  # u in the geom frame
    G = mujoco.mjtGeom
    if t == G.mjGEOM_BOX:
        r = float(np.abs(ul) @ s)
    elif t == G.mjGEOM_SPHERE:
        r = float(s[0])
    elif t == G.mjGEOM_CAPSULE:
        r = abs(float(ul[2])) * s[1] + s[0]
    elif t == G.mjGEOM_CYLINDER:
        r = abs(float(ul[2])) * s[1] + s[0] * np.sqrt(max(0.0, 1.0 - float(ul[2]) ** 2))
    elif t == G.mjGEOM_ELLIPSOID:
        r = float(np.linalg.norm(s * ul))
    elif t == G.mjGEOM_MESH:
        mid_id = model.geom_dataid[g]
        adr, n = model.mesh_vertadr[mid_id], model.mesh_vertnum[mid_id]
        proj = model.mesh_vert[adr:adr + n] @ ul
        return mid + float(proj.min()), mid + float(proj.max())
    else:
        r = float(model.geom_rbound[geom])
    return mid - r, mid + r


def body_support(model, data, geoms: Iterable[int], u: np.ndarray) -> tuple[float, float]:
    """The interval a set of geoms covers along ``u``."""
    lo, hi = np.inf, -np.inf
    for g in geoms:
        a, b = geom_support(model, data, g, u)
        lo, hi = min(lo, a), max(hi, b)
    return lo, hi


def body_geoms(model: mujoco.MjModel, body: int) -> list[int]:
    return [g for g in range(model.ngeom) if model.geom_bodyid[g] == body and model.geom_contype[g] | model.geom_conaffinity[g]]


@dataclass(frozen=True)
class GripCandidate:
    """An object the fingers would close on: ``width_m`` is its extent along the closing axis,
    ``offset_m`` how far its middle lies from the middle of the gap along that axis."""

    name: str
    body: int
    width_m: float
    offset_m: float
    holds: bool  # friction can carry its weight
    reason: str


def objects_between_fingers(model: mujoco.MjModel, data: mujoco.MjData, T_world_tcp: np.ndarray,
                            pad_geoms: tuple[int, int], object_bodies: dict[str, int],
                            grip_force_n: float, pad_friction: float) -> list[GripCandidate]:
    """Objects between the pads at the current finger opening, widest first (the first one touched).

    ``T_world_tcp``'s y axis is the closing direction and z the approach direction.
    """
    x, y, z = (T_world_tcp[:3, k] for k in range(3))
    pads = [(geom_support(model, data, g, x), geom_support(model, data, g, y), geom_support(model, data, g, z))
            for g in pad_geoms]
    (ax, ay, az), (bx, by, bz) = pads
    # the gap between the pads' inner faces along y
    left, right = (ay, by) if ay[0] < by[0] else (by, ay)
    gap_lo, gap_hi = left[1], right[0]
    span_x = (max(ax[0], bx[0]), min(ax[1], bx[1]))
    span_z = (max(az[0], bz[0]), min(az[1], bz[1]))
    out = []
    for name, body in object_bodies.items():
        geoms = body_geoms(model, body)
        oy = body_support(model, data, geoms, y)
        if oy[0] < gap_lo - 1e-4 or oy[1] > gap_hi + 1e-4:
            continue  # not between the pads (under a pad, or wider than the opening)
        ox, oz = body_support(model, data, geoms, x), body_support(model, data, geoms, z)
        if min(ox[1], span_x[1]) - max(ox[0], span_x[0]) < MIN_PAD_OVERLAP_M:
            continue
        if min(oz[1], span_z[1]) - max(oz[0], span_z[0]) < MIN_PAD_OVERLAP_M:
            continue
        mass = float(model.body_mass[body])
        mu = max([pad_friction] + [float(model.geom_friction[g, 0]) for g in geoms])
        holds = 2.0 * mu * grip_force_n >= mass * GRAVITY * (1.0 + LIFT_MARGIN)
        reason = "" if holds else f"{name} ({mass:.2f} kg) is too heavy for {grip_force_n:.0f} N with friction {mu:.2f}"
        offset = 0.5 * (oy[0] + oy[1]) - 0.5 * (gap_lo + gap_hi)
        out.append(GripCandidate(name, body, oy[1] - oy[0], offset, holds, reason))
    return sorted(out, key=lambda c: -c.width_m)
