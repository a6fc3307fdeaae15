"""The parallel gripper's controller in MuJoCo: speed-limited finger motion, then force-limited holding.

Like the SmartGripper's firmware, :class:`FingerServo` moves the (coupled) fingers toward the
commanded width at the finger speed, with the servo force capped at the commanded grip force. When
both fingers stay behind the set point while closing (``control.gripper.block_lag_m``) or stall wider
than commanded, something is between them: the servo switches to holding (its set point goes past
closed, so the force limit sets the squeeze) and the width sensor shows the object's width. If the
object slips out, the fingers close on nothing and the width drops.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robot.backends.state import ToolState
from robot.yumi.description import ToolSpec

#: how long the fingers must be still to count as stopped [s]
STALL_TIME_S = 0.02
#: [s] a finger command is over at most this long after its nominal travel time
COMMAND_MARGIN_S = 0.5


class FingerServo:
    """Drive the two finger actuators of one gripper (see the module docstring).

    Args:
        model, data: the MuJoCo world.
        tool: the gripper's :class:`~robot.yumi.description.ToolSpec`.
        gripper: ``cfg.control.gripper``.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, tool: ToolSpec, gripper):
        self.model, self.data, self.tool, self.cfg = model, data, tool, gripper
        self.act = np.array([model.actuator(f"servo_{j}").id for j in tool.finger_joints])
        jids = [model.joint(j).id for j in tool.finger_joints]
        self.qadr = np.array([model.jnt_qposadr[j] for j in jids])
        self.dadr = np.array([model.jnt_dofadr[j] for j in jids])
        self.ctrl_lower = float(model.actuator_ctrlrange[self.act[0], 0])
        self.width_rate = 2.0 * tool.finger_velocity  # [m/s] both fingers move
        self.setpoint = self.width  # [m] of the whole gap
        self.target = self.setpoint
        self.force = tool.max_force
        self.closing = False
        self.mode = "idle"  # idle | moving | holding
        self._still_s = 0.0
        self._lag_s = 0.0
        self._time_left_s = 0.0
        self._apply_force_limit(tool.max_force)
        self._write(self.setpoint)

    # ------------------------------------------------------------------ sensors
    @property
    def width(self) -> float:
        """[m] measured gap between the pads."""
        return float(np.sum(self.data.qpos[self.qadr]))

    @property
    def width_speed(self) -> float:
        """[m/s]"""
        return float(np.sum(self.data.qvel[self.dadr]))

    @property
    def busy(self) -> bool:
        return self.mode == "moving"

    @property
    def gripping(self) -> bool:
        """The width sensor's verdict: closed on something (stopped wider than commanded)."""
        return self.closing and self.mode != "moving" and self.width > self.target + self.cfg.width_tolerance_m

    def state(self) -> ToolState:
        w = self.width
        gripping = self.gripping
        detail = (f"holding {w * 1000:.1f} mm wide" if gripping else
                  f"moving to {self.target * 1000:.1f} mm" if self.busy else f"at {w * 1000:.1f} mm")
        return ToolState("gripper", busy=self.busy, finger_width_m=w, commanded_width_m=self.target,
                         force_limit_n=self.force, gripping=gripping, detail=detail)

    # ------------------------------------------------------------------ commands
    def command(self, width: float, force: float) -> None:
        self.target = float(width)
        self.closing = width < self.width
        self.force = float(force)
        self._apply_force_limit(force)
        self.setpoint = self.width
        self.mode = "moving"
        self._still_s = 0.0
        self._lag_s = 0.0
        # The fingers settle within their travel time plus a margin; past it the command is over
        # whatever they do (an object wedged between them may keep them jiggling).
        self._time_left_s = abs(self.target - self.width) / self.width_rate + COMMAND_MARGIN_S

    def _apply_force_limit(self, force: float) -> None:
        self.model.actuator_forcerange[self.act] = np.array([-force, force])

    def _write(self, setpoint_width: float) -> None:
        self.data.ctrl[self.act] = max(setpoint_width / 2.0, self.ctrl_lower)

    # ------------------------------------------------------------------ control (every physics step)
    def update(self, dt: float) -> None:
        if self.mode == "holding":
            self.data.ctrl[self.act] = self.ctrl_lower  # past closed: the force limit sets the squeeze
            return
        if self.mode == "idle":
            self._write(self.setpoint)
            return
        step = self.width_rate * dt
        err = self.target - self.setpoint
        self.setpoint = self.target if abs(err) <= step else self.setpoint + np.sign(err) * step
        self._write(self.setpoint)
        w = self.width
        # Held apart: each finger stays well behind its set point (free fingers lag it by ~kv / kp x
        # their speed), so both are on something. Pads on an object may bounce on it and never be
        # still while the set point closes; one finger pushing an object along is not held apart.
        lag = self.data.qpos[self.qadr] - self.setpoint / 2.0
        held_apart = (self.closing and bool(np.all(lag >= self.cfg.block_lag_m / 2.0))
                      and w > self.target + self.cfg.width_tolerance_m)
        self._lag_s = self._lag_s + dt if held_apart else 0.0
        if self._lag_s >= STALL_TIME_S:
            self.mode = "holding"
            return
        still = abs(self.width_speed) < self.cfg.stall_speed_m_s
        self._still_s = self._still_s + dt if still else 0.0
        self._time_left_s -= dt
        if self._still_s < STALL_TIME_S and self._time_left_s > 0.0:
            return
        if self._time_left_s <= 0.0 and self.setpoint != self.target:
            self.setpoint = self.target
        if self.setpoint == self.target:
            # Closing and still short of the target: something is in the way (an object, or friction):
            # push with the force limit. The sensor tells which (an object keeps the fingers apart).
            self.mode = "holding" if self.closing and w > self.target + 0.25 * self.cfg.width_tolerance_m else "idle"
