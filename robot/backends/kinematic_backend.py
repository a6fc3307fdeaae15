"""The kinematic backend: ideal tracking and geometric attach rules, for fast executive debugging.

The arms are exactly at their reference at every control period (no dynamics; MuJoCo is used only
for geometry: ``mj_kinematics`` and ray casts). Fingers move at the gripper's speed and stop on the
first object :func:`~robot.backends.grasp_rule.objects_between_fingers` finds; a suction cup holds an
object when the same :class:`~robot.backends.suction.SealProbe` as in MuJoCo reports a seal and the
object weighs no more than the hold force. A held object is carried rigidly with the TCP; released,
it drops straight down onto whatever is below it. On clear cases it agrees with the MuJoCo backend.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from executive.config import PgsConfig
from robot.backends.base import ArmBackend
from robot.backends.grasp_rule import GRAVITY, LIFT_MARGIN, body_geoms, body_support, objects_between_fingers
from robot.backends.state import ToolState
from robot.backends.suction import SealProbe, SealReading
from robot.transforms import T_inv, matrix_to_quat_wxyz
from robot.world import World
from robot.yumi.description import ARMS

#: geom group mask of objects, the table and the bins (robot links are groups 1 and 2)
_SUPPORT_GROUPS = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)


@dataclass
class _Held:
    name: str
    body: int
    T_tcp_object: np.ndarray


class _Fingers:
    def __init__(self, width: float, force: float):
        self.width = width
        self.target = width
        self.force = force
        self.closing = False
        self.gripping = False
        self.reason = ""


class _Cup:
    def __init__(self, probe: SealProbe, cup_body: int):
        self.probe = probe
        self.body = cup_body
        self.on = False
        self.pending = False
        self.last_pos: np.ndarray | None = None
        self.reading = SealReading(False, 0.0, None, np.inf, np.inf, np.inf, "suction off")


class KinematicBackend(ArmBackend):
    """Ideal tracking with geometric grasp and seal rules (see the module docstring)."""

    name = "kinematic"

    def __init__(self, world: World, cfg: PgsConfig | None = None):
        super().__init__(world, cfg)
        m = self.model
        self._held: dict[str, _Held | None] = {arm: None for arm in ARMS}
        self._fingers: dict[str, _Fingers] = {}
        self._pads: dict[str, tuple[int, int]] = {}
        self._finger_qadr: dict[str, np.ndarray] = {}
        self._cups: dict[str, _Cup] = {}
        self._free_qadr = {name: m.jnt_qposadr[m.body_jntadr[bid]] for name, bid in self._object_bodies.items()}
        self._free_dadr = {name: m.jnt_dofadr[m.body_jntadr[bid]] for name, bid in self._object_bodies.items()}
        for arm in ARMS:
            tool = self.desc.tools[arm]
            if tool.kind == "gripper":
                qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in tool.finger_joints])
                self._finger_qadr[arm] = qadr
                self._fingers[arm] = _Fingers(float(np.sum(self.data.qpos[qadr])), tool.max_force)
                bodies = [m.joint(j).bodyid[0] for j in tool.finger_joints]
                self._pads[arm] = tuple(body_geoms(m, b)[0] for b in bodies)  # type: ignore[assignment]
            else:
                lip = self.desc.link(tool.cup_body).shapes[0]
                self._cups[arm] = _Cup(SealProbe(m, tool.cup_body, tool.cup_radius, lip.size[1], world.objects,
                                                 self.cfg.control.suction), m.body(tool.cup_body).id)
        self.data.qvel[:] = 0.0
        mujoco.mj_kinematics(m, self.data)

    # ------------------------------------------------------------------ tools
    def _open_gripper(self, arm: str, width_m: float | None = None) -> None:
        spec = self.tool_spec(arm, "gripper")
        f = self._fingers[arm]
        f.target = spec.max_opening if width_m is None else self._check_width(spec, width_m)
        f.force = spec.max_force
        f.closing, f.gripping, f.reason = False, False, ""
        self._release(arm)

    def _close_gripper(self, arm: str, width_m: float = 0.0, force_n: float | None = None) -> None:
        spec = self.tool_spec(arm, "gripper")
        f = self._fingers[arm]
        f.target = self._check_width(spec, width_m)
        f.force = self._check_force(spec, force_n)
        f.closing = f.target < f.width
        f.gripping, f.reason = False, ""

    def _suction_on(self, arm: str) -> None:
        self.tool_spec(arm, "suction")
        c = self._cups[arm]
        c.on, c.pending = True, True

    def _suction_off(self, arm: str) -> None:
        self.tool_spec(arm, "suction")
        c = self._cups[arm]
        c.on, c.pending = False, True
        self._release(arm)

    def tool(self, arm: str) -> ToolState:
        spec = self.tool_spec(arm)
        if spec.kind == "gripper":
            f = self._fingers[arm]
            busy = bool(abs(f.width - f.target) > 1e-9 and not f.gripping and self._held[arm] is None)
            detail = f.reason or (f"holding {f.width * 1000:.1f} mm wide" if f.gripping else f"at {f.width * 1000:.1f} mm")
            return ToolState("gripper", busy=busy, finger_width_m=float(f.width), commanded_width_m=float(f.target),
                             force_limit_n=f.force, gripping=f.gripping, detail=detail)
        c = self._cups[arm]
        held = self._held[arm] is not None
        sealed = c.on and c.reading.sealed
        return ToolState("suction", busy=c.pending, suction_on=c.on, vacuum=c.reading.vacuum if c.on else 0.0,
                         sealed=sealed, detail=("holding" if held else c.reading.reason) if c.on else "suction off")

    def held_object(self, arm: str) -> str | None:
        self._check_arm(arm)
        h = self._held[arm]
        return None if h is None else h.name

    # ------------------------------------------------------------------ attach / release
    def _attach(self, arm: str, name: str, body: int) -> None:
        T_world_obj = np.eye(4)
        T_world_obj[:3, :3] = self.data.xmat[body].reshape(3, 3)
        T_world_obj[:3, 3] = self.data.xpos[body]
        self._held[arm] = _Held(name, body, T_inv(self.T_world_tcp(arm)) @ T_world_obj)

    def _release(self, arm: str) -> None:
        h = self._held[arm]
        if h is None:
            return
        self._held[arm] = None
        self._drop(h)

    def _drop(self, h: _Held) -> None:
        """Move a released object straight down onto the first surface below it."""
        m, d = self.model, self.data
        geoms = body_geoms(m, h.body)
        ex, ey, ez = np.eye(3)
        (x0, x1), (y0, y1), (z0, _) = (body_support(m, d, geoms, e) for e in (ex, ey, ez))
        inset = 0.25
        xs = [x0 + inset * (x1 - x0), 0.5 * (x0 + x1), x1 - inset * (x1 - x0)]
        ys = [y0 + inset * (y1 - y0), 0.5 * (y0 + y1), y1 - inset * (y1 - y0)]
        down = np.array([0.0, 0.0, -1.0])
        gid = np.zeros(1, dtype=np.int32)
        fall = np.inf
        for x in xs:
            for y in ys:
                dist = mujoco.mj_ray(m, d, np.array([x, y, z0 + 1e-4]), down, _SUPPORT_GROUPS, 1, h.body, gid)
                if dist >= 0.0:
                    fall = min(fall, dist - 1e-4)
        if np.isfinite(fall) and fall > 0.0:
            adr = self._free_qadr[h.name]
            d.qpos[adr + 2] -= fall
            mujoco.mj_kinematics(m, d)

    # ------------------------------------------------------------------ stepping
    def _step_period(self) -> None:
        m, d = self.model, self.data
        period = self.control_period_s
        d.time += period
        t = float(d.time)
        for arm in ARMS:
            q, qd, _ = self._followers[arm].reference(t)
            d.qpos[self._qadr[arm]] = q
            d.qvel[self._dadr[arm]] = qd
        mujoco.mj_kinematics(m, d)
        for arm, f in self._fingers.items():
            self._move_fingers(arm, f, period)
        self._carry()
        for arm, c in self._cups.items():
            c.pending = False
            pos, axis = d.xpos[c.body].copy(), d.xmat[c.body].reshape(3, 3)[:, 2]
            advancing = c.last_pos is not None and float((pos - c.last_pos) @ axis) > 1e-6
            c.last_pos = pos
            if not c.on:
                c.reading = SealReading(False, 0.0, None, np.inf, np.inf, np.inf, "suction off")
                continue
            held = self._held[arm]
            if held is None:
                c.reading = c.probe.probe(d)
                # The vacuum takes the object once the cup stops on it (the cup would push it otherwise).
                if c.reading.sealed and not advancing:
                    name = c.reading.object
                    body = self._object_bodies[name]
                    if float(m.body_mass[body]) * GRAVITY * (1.0 + LIFT_MARGIN) <= self.desc.tools[arm].max_hold_force:
                        self._attach(arm, name, body)
            else:
                c.reading = SealReading(True, 1.0, held.name, 0.0, 0.0, 0.0, "")

    def _move_fingers(self, arm: str, f: _Fingers, period: float) -> None:
        """Fingers move at the gripper's speed; closing, they stop on the first object between them."""
        spec = self.desc.tools[arm]
        if self._held[arm] is not None:
            return  # holding: the fingers stay on the object
        step = 2.0 * spec.finger_velocity * period
        new = f.target if abs(f.target - f.width) <= step else f.width + np.sign(f.target - f.width) * step
        f.gripping, f.reason = False, ""
        if f.closing:
            held_elsewhere = {h.name for h in self._held.values() if h is not None}
            free = {n: b for n, b in self._object_bodies.items() if n not in held_elsewhere}
            cands = objects_between_fingers(self.model, self.data, self.T_world_tcp(arm), self._pads[arm], free,
                                            f.force, self.cfg.control.gripper.friction)
            tol = self.cfg.control.gripper.width_tolerance_m
            y = self.T_world_tcp(arm)[:3, 1]
            for c in cands:
                # A finger reaching an off-centre object pushes it toward the middle of the gap.
                push = max(0.0, abs(c.offset_m) + 0.5 * c.width_m - 0.5 * new)
                if push > 0.0 and c.width_m < new:
                    self._shift(c.name, -np.sign(c.offset_m) * push * y)
            touched = [c for c in cands if c.width_m >= new and c.width_m > f.target + tol]
            if touched:
                c = touched[0]
                new = min(c.width_m, f.width)
                self._shift(c.name, -c.offset_m * y)  # centred between the pads
                f.gripping, f.reason = True, c.reason
                if c.holds:
                    self._attach(arm, c.name, c.body)
        f.width = float(new)
        self.data.qpos[self._finger_qadr[arm]] = new / 2.0

    def _shift(self, name: str, dp: np.ndarray) -> None:
        """Translate a free object by ``dp`` [m] (world)."""
        adr = self._free_qadr[name]
        self.data.qpos[adr:adr + 3] += dp
        mujoco.mj_kinematics(self.model, self.data)

    def _carry(self) -> None:
        d = self.data
        for arm, h in self._held.items():
            if h is None:
                continue
            T = self.T_world_tcp(arm) @ h.T_tcp_object
            adr, dadr = self._free_qadr[h.name], self._free_dadr[h.name]
            d.qpos[adr:adr + 3] = T[:3, 3]
            d.qpos[adr + 3:adr + 7] = matrix_to_quat_wxyz(T[:3, :3])
            d.qvel[dadr:dadr + 6] = 0.0
        # fingers and carried objects moved: refresh the geometry
        mujoco.mj_kinematics(self.model, d)
