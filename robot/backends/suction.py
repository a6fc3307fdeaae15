"""Whether a suction cup seals: probing the cup rim against the surface under it (both backends).

A vacuum holds only when the cup's lip lies on one surface all round, with no gap the lip cannot
close. :class:`SealProbe` casts rays (``mj_ray``) along the cup axis from points on a circle just
inside the lip; the cup seals when every ray hits the same object, that object is not ``porous``, every
hit is within the lip's reach (``seal_gap_m``) of the cup face, and the hit points are planar (within
``flatness_m``) on a plane tilted at most ``max_tilt_rad`` from the cup face. A pen narrower than the
cup, a cup across a box edge, a curved or porous surface: some ray misses, hits the table, or the
points are not planar, so no seal forms. The fraction of the rim that did seal is the vacuum sensor's
proxy reading.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from robot.objects import ObjectRecord


@dataclass(frozen=True)
class SealReading:
    """One probe of the rim: ``sealed`` (the vacuum holds), ``vacuum`` (sealed fraction of the rim,
    [0, 1]), ``object`` (the object under the cup, or None), ``gap_m`` (largest lip-to-surface
    distance [m]), ``flatness_m`` (largest deviation from the best-fit plane [m]), ``tilt_rad`` and
    ``reason`` (why not sealed, empty when sealed)."""

    sealed: bool
    vacuum: float
    object: str | None
    gap_m: float
    flatness_m: float
    tilt_rad: float
    reason: str


class SealProbe:
    """Probe the rim of the cup body ``cup_body`` (whose +z is the approach direction and whose origin
    is the cup face centre) against the world's objects.

    Args:
        model: the compiled world.
        cup_body: name of the cup body (it is excluded from the rays).
        cup_radius: [m].
        lip_depth: how far behind the face the rays start [m] (inside the cup lip).
        objects: the world's object records (name -> record), for body names and porosity.
        suction: ``cfg.control.suction``.
    """

    def __init__(self, model: mujoco.MjModel, cup_body: str, cup_radius: float, lip_depth: float,
                 objects: Mapping[str, ObjectRecord], suction):
        self.model = model
        self.cup_body_id = model.body(cup_body).id
        self.cfg = suction
        self.back = float(lip_depth)
        rho = suction.probe_radius_fraction * cup_radius
        ang = np.linspace(0.0, 2.0 * np.pi, suction.rim_probes, endpoint=False)
        #: probe origins in the cup body frame
        self.p_cup = np.column_stack([rho * np.cos(ang), rho * np.sin(ang), np.full_like(ang, -self.back)])
        self._object_of_body = {model.body(r.body).id: r for r in objects.values()}
        self._geomid = np.zeros(1, dtype=np.int32)

    def probe(self, data: mujoco.MjData) -> SealReading:
        m, cfg = self.model, self.cfg
        R = data.xmat[self.cup_body_id].reshape(3, 3)
        origin = data.xpos[self.cup_body_id]
        axis = R[:, 2].copy()
        n = len(self.p_cup)
        dist_face = np.full(n, np.inf)
        bodies = np.full(n, -1)
        points = np.zeros((n, 3))
        for k, p in enumerate(self.p_cup):
            start = origin + R @ p
            d = mujoco.mj_ray(m, data, start, axis, None, 1, self.cup_body_id, self._geomid)
            if d >= 0.0:
                dist_face[k] = d - self.back
                bodies[k] = m.geom_bodyid[self._geomid[0]]
                points[k] = start + d * axis
        hit_bodies, counts = np.unique(bodies[bodies >= 0], return_counts=True)
        if len(hit_bodies) == 0:
            return SealReading(False, 0.0, None, np.inf, np.inf, np.inf, "no surface under the cup")
        on_objects = [(c, int(b)) for b, c in zip(hit_bodies, counts) if int(b) in self._object_of_body]
        gap = float(np.max(dist_face))
        if not on_objects:
            where = ", ".join(sorted({m.body(int(b)).name for b in hit_bodies}))
            return SealReading(False, 0.0, None, gap, np.inf, np.inf, f"no object under the cup (it is over {where})")
        main = max(on_objects)[1]
        record = self._object_of_body[main]
        name = record.name
        on_main = (bodies == main) & (dist_face <= cfg.seal_gap_m)
        if record.porous:
            return SealReading(False, 0.0, name, gap, np.inf, np.inf, f"{name} is porous: no vacuum can build")
        vacuum = float(np.count_nonzero(on_main)) / n
        if np.any(bodies != main):
            others = sorted({m.body(int(b)).name if b >= 0 else "nothing" for b in bodies[bodies != main]})
            return SealReading(False, vacuum, name, gap, np.inf, np.inf,
                               f"the rim is not all on {name} (part is over {', '.join(others)}): it leaks")
        if gap > cfg.seal_gap_m:
            return SealReading(False, vacuum, name, gap, np.inf, np.inf,
                               f"the lip is {gap * 1000:.1f} mm from {name} (at most {cfg.seal_gap_m * 1000:.1f} mm seals)")
        centre = points.mean(axis=0)
        _, _, vt = np.linalg.svd(points - centre)
        normal = vt[2]
        flat = float(np.max(np.abs((points - centre) @ normal)))
        tilt = float(np.arccos(min(1.0, abs(float(normal @ axis)))))
        if flat > cfg.flatness_m:
            return SealReading(False, vacuum, name, gap, flat, tilt,
                               f"the surface of {name} is not flat under the rim ({flat * 1000:.2f} mm > {cfg.flatness_m * 1000:.2f} mm)")
        if tilt > cfg.max_tilt_rad:
            return SealReading(False, vacuum, name, gap, flat, tilt,
                               f"the cup is tilted {np.degrees(tilt):.0f} deg on {name} (at most {np.degrees(cfg.max_tilt_rad):.0f} deg seals)")
        return SealReading(True, 1.0, name, gap, flat, tilt, "")
