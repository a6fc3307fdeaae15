"""The physics backend: MuJoCo steps the world; grasps hold by friction, suction by a sealed vacuum.

Arms: joint position servos (``servo_*`` actuators) follow the reference of each
:class:`~robot.backends.motion.MotionFollower`, with a model-based torque feed-forward (the inverse
dynamics of the reference, computed on a constraint-free copy of the model, plus the servo's velocity
term at the integration step's midpoint) applied as generalized forces, so the TCP tracks jerk-limited trajectories well within a
millimetre. Gripper: :class:`~robot.backends.gripper.FingerServo`. Suction: every control period a
:class:`~robot.backends.suction.SealProbe` reads the rim; the cup's adhesion actuator pulls (with the
hold force, and no more) only while the seal holds, so porous, narrow, edge-straddling or too heavy
objects are not held.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from executive.config import PgsConfig
from robot.backends.base import ArmBackend
from robot.backends.gripper import FingerServo
from robot.backends.state import ToolState
from robot.backends.suction import SealProbe, SealReading
from robot.world import World
from robot.yumi.description import ARMS


class _Suction:
    """Valve state and last seal reading of one cup."""

    def __init__(self, probe: SealProbe, actuator: int):
        self.probe = probe
        self.actuator = actuator
        self.on = False
        self.pending = False  # a command not yet seen by a probe
        self.reading = SealReading(False, 0.0, None, np.inf, np.inf, np.inf, "suction off")


class MujocoBackend(ArmBackend):
    """Physics execution in MuJoCo (see the module docstring)."""

    name = "mujoco"

    def __init__(self, world: World, cfg: PgsConfig | None = None):
        super().__init__(world, cfg)
        m = self.model
        self._servo = {arm: np.array([m.actuator(f"servo_{n}").id for n in self.desc.arm_joints[arm]]) for arm in ARMS}
        self._kv = {arm: -m.actuator_biasprm[self._servo[arm], 2].copy() for arm in ARMS}
        self._feedforward = self.cfg.control.servo.feedforward
        # Inverse dynamics of the reference on a copy without contacts and constraints.
        self._ff_model = copy.copy(m)
        self._ff_model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        self._ff_data = mujoco.MjData(self._ff_model)
        self._fingers: dict[str, FingerServo] = {}
        self._suction: dict[str, _Suction] = {}
        for arm in ARMS:
            tool = self.desc.tools[arm]
            if tool.kind == "gripper":
                self._fingers[arm] = FingerServo(m, self.data, tool, self.cfg.control.gripper)
            else:
                lip = self.desc.link(tool.cup_body).shapes[0]
                depth = 2.0 * lip.size[1]  # the cup geometry reaches this far behind the face
                probe = SealProbe(m, tool.cup_body, tool.cup_radius, 0.5 * depth, world.objects, self.cfg.control.suction)
                self._suction[arm] = _Suction(probe, m.actuator(f"adhesion_{tool.cup_body}").id)
                self.data.ctrl[self._suction[arm].actuator] = 0.0
        for arm in ARMS:
            self._hold_servos(arm)

    # ------------------------------------------------------------------ tools
    def _open_gripper(self, arm: str, width_m: float | None = None) -> None:
        spec = self.tool_spec(arm, "gripper")
        width = spec.max_opening if width_m is None else self._check_width(spec, width_m)
        self._fingers[arm].command(width, spec.max_force)

    def _close_gripper(self, arm: str, width_m: float = 0.0, force_n: float | None = None) -> None:
        spec = self.tool_spec(arm, "gripper")
        self._fingers[arm].command(self._check_width(spec, width_m), self._check_force(spec, force_n))

    def _suction_on(self, arm: str) -> None:
        self.tool_spec(arm, "suction")
        s = self._suction[arm]
        s.on, s.pending = True, True

    def _suction_off(self, arm: str) -> None:
        self.tool_spec(arm, "suction")
        s = self._suction[arm]
        s.on, s.pending = False, True
        self.data.ctrl[s.actuator] = 0.0

    def tool(self, arm: str) -> ToolState:
        spec = self.tool_spec(arm)
        if spec.kind == "gripper":
            return self._fingers[arm].state()
        s = self._suction[arm]
        r = s.reading
        sealed = s.on and r.sealed
        return ToolState("suction", busy=s.pending, suction_on=s.on, vacuum=r.vacuum if s.on else 0.0, sealed=sealed,
                         detail=("sealed on the surface" if sealed else r.reason) if s.on else "suction off")

    def _holding(self, arm: str) -> bool:
        """:meth:`ArmBackend._holding` from the sensors' state, without building a ``ToolState`` (it is
        read every control period)."""
        if self.tool_spec(arm).kind == "gripper":
            return self._fingers[arm].gripping
        s = self._suction[arm]
        return bool(s.on and s.reading.sealed)

    # ------------------------------------------------------------------ ground truth
    def held_object(self, arm: str) -> str | None:
        spec = self.tool_spec(arm)
        m, d = self.model, self.data
        if spec.kind == "gripper":
            tool_bodies = [m.joint(j).bodyid[0] for j in spec.finger_joints]
        else:
            if not (self._suction[arm].on and self._suction[arm].reading.sealed):
                return None
            tool_bodies = [m.body(spec.cup_body).id]
        touching: dict[int, set[int]] = {}
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            for tb, ob in ((b1, b2), (b2, b1)):
                if tb in tool_bodies and c.dist <= self.cfg.control.suction.seal_gap_m:
                    touching.setdefault(int(ob), set()).add(int(tb))
        for name, bid in self._object_bodies.items():
            if len(touching.get(bid, ())) == len(tool_bodies):
                return name
        return None

    # ------------------------------------------------------------------ stepping
    def _hold_servos(self, arm: str) -> None:
        self.data.ctrl[self._servo[arm]] = self._followers[arm].reference(self.time_s)[0]

    def _after_teleport(self) -> None:
        super()._after_teleport()
        for arm in ARMS:
            self._hold_servos(arm)

    def _set_references(self) -> None:
        t = self.time_s
        refs = {arm: self._followers[arm].reference(t) for arm in ARMS}
        for arm, (q, _, _) in refs.items():
            self.data.ctrl[self._servo[arm]] = q
        if not self._feedforward:
            return
        fd = self._ff_data
        fd.qpos[:] = self.data.qpos
        fd.qvel[:] = 0.0
        fd.qacc[:] = 0.0
        for arm, (q, qd, qdd) in refs.items():
            fd.qpos[self._qadr[arm]] = q
            fd.qvel[self._dadr[arm]] = qd
            fd.qacc[self._dadr[arm]] = qdd
        mujoco.mj_inverse(self._ff_model, fd)
        # The servo's damping acts on the velocity at the end of the step (implicit integration): feed
        # its velocity term forward at the step's midpoint, which removes the half-step lag of the
        # discrete servo (0.4 mm -> 0.02 mm of TCP error on fast motions).
        t_mid = t + 0.5 * float(self.model.opt.timestep)
        for arm in ARMS:
            dofs = self._dadr[arm]
            qd_mid = self._followers[arm].reference(t_mid)[1]
            self.data.qfrc_applied[dofs] = fd.qfrc_inverse[dofs] + self._kv[arm] * qd_mid

    def _step_period(self) -> None:
        dt = float(self.model.opt.timestep)
        for _ in range(self.substeps):
            self._set_references()
            for fingers in self._fingers.values():
                fingers.update(dt)
            mujoco.mj_step(self.model, self.data)
        # mj_step leaves the poses of the state before its last integration: bring them up to date so
        # sensors, the seal probe and the tracking error all see the state at the new time.
        mujoco.mj_kinematics(self.model, self.data)
        for s in self._suction.values():
            s.pending = False
            if s.on:
                s.reading = s.probe.probe(self.data)
                self.data.ctrl[s.actuator] = 1.0 if s.reading.sealed else 0.0
            else:
                s.reading = SealReading(False, 0.0, None, np.inf, np.inf, np.inf, "suction off")
                self.data.ctrl[s.actuator] = 0.0
