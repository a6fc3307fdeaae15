"""The arm-backend interface the executive talks to, and the machinery both backends share.

An :class:`ArmBackend` owns a :class:`~robot.world.World` and moves both arms and their tools:

- motion: :meth:`~ArmBackend.start` a :class:`~planning.trajectory.Trajectory` and return at once;
  poll :meth:`~ArmBackend.motion` (progress, done, failed, tracking errors); :meth:`~ArmBackend.stop`
  brakes to rest. Both arms may move at once.
- tools: :meth:`~ArmBackend.open_gripper`, :meth:`~ArmBackend.close_gripper` (to a width, with a force
  limit), :meth:`~ArmBackend.suction_on`, :meth:`~ArmBackend.suction_off`; their sensors in
  :meth:`~ArmBackend.tool` (finger width, vacuum). Commands return at once, like motions.
- time: the backend advances only when asked, in lockstep with the caller: :meth:`~ArmBackend.step`
  advances one control period (stepwise debugging, one tree tick), :meth:`~ArmBackend.run_for` and
  :meth:`~ArmBackend.run_until_idle` run free (faster than real time).
- ground truth (:meth:`~ArmBackend.object_poses`, :meth:`~ArmBackend.held_object`) is the simulator's
  and is for scoring and logs only; pick success is read from the tool sensors
  (:func:`robot.backends.outcome.read_pick`).

Misuse (an arm that is busy, a trajectory that starts elsewhere, a tool the arm does not carry) raises
:class:`BackendError`; expected failures (blocked motion, no seal, nothing gripped) are values.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import ClassVar

import mujoco
import numpy as np

from executive.config import PgsConfig
from planning.trajectory import Trajectory
from robot.backends.motion import ArmLimits, BackendError, MotionFollower
from robot.backends.state import ArmState, MotionStatus, ToolState
from robot.objects import body_name
from robot.world import World
from robot.yumi.description import ARMS, ToolSpec

__all__ = ["ArmBackend", "BackendError"]

StepCallback = Callable[["ArmBackend"], None]


class ArmBackend(ABC):
    """Both arms of the world's YuMi and their tools (see the module docstring).

    Args:
        world: the world to drive (its data is advanced in place).
        cfg: settings (``sim`` for the clock, ``control`` for supervision and tools); default the world's.
    """

    name: ClassVar[str] = ""

    def __init__(self, world: World, cfg: PgsConfig | None = None):
        self.world = world
        self.cfg = cfg if cfg is not None else world.cfg
        self.model, self.data = world.model, world.data
        self.desc = world.desc
        m = self.model
        dt = float(m.opt.timestep)
        #: physics steps per control period (the MuJoCo backend steps physics this often per period)
        self.substeps = max(1, int(round(1.0 / (self.cfg.sim.control_rate_hz * dt))))
        #: [s] one :meth:`step`: the control period, a whole number of physics steps
        self.control_period_s = self.substeps * dt
        self._qadr: dict[str, np.ndarray] = {}
        self._dadr: dict[str, np.ndarray] = {}
        self._tcp_site: dict[str, int] = {}
        self._followers: dict[str, MotionFollower] = {}
        for arm in ARMS:
            names = self.desc.arm_joints[arm]
            jids = [m.joint(n).id for n in names]
            self._qadr[arm] = np.array([m.jnt_qposadr[j] for j in jids])
            self._dadr[arm] = np.array([m.jnt_dofadr[j] for j in jids])
            self._tcp_site[arm] = m.site(self.desc.tools[arm].tcp_frame).id
            joints = [self.desc.joint(n) for n in names]
            limits = ArmLimits(*(np.array([getattr(j, f) for j in joints]) for f in
                                 ("lower", "upper", "velocity", "acceleration", "jerk")))
            self._followers[arm] = MotionFollower(arm, names, self.q(arm), limits, self.cfg.control.tracking)
        self._ref_data = mujoco.MjData(m)  # scratch: forward kinematics of the reference
        self._callbacks: list[StepCallback] = []
        self._object_bodies = {name: m.body(body_name(name)).id for name in world.objects}
        #: commands given so far (motions started, stopped or held, tool commands): the runner tells
        #: from it whether a tick gave the robot something new to do
        self.commands = 0

    # ------------------------------------------------------------------ arms and tools
    @property
    def arms(self) -> tuple[str, ...]:
        return ARMS

    def _check_arm(self, arm: str) -> None:
        if arm not in ARMS:
            raise BackendError(f"unknown arm {arm!r} (valid: {', '.join(ARMS)})")

    def tool_spec(self, arm: str, kind: str | None = None) -> ToolSpec:
        """The tool ``arm`` carries; with ``kind``, raise unless it is that kind."""
        self._check_arm(arm)
        spec = self.desc.tools[arm]
        if kind is not None and spec.kind != kind:
            raise BackendError(f"arm {arm} carries a {spec.kind}, not a {kind}")
        return spec

    def _commanded(self) -> None:
        self.commands += 1

    # ------------------------------------------------------------------ time
    @property
    def time_s(self) -> float:
        """[s] simulated time."""
        return float(self.data.time)

    # ------------------------------------------------------------------ motion
    def start(self, trajectory: Trajectory) -> MotionStatus:
        """Start following ``trajectory`` on its arm and return at once (the arm moves as time advances)."""
        arm = trajectory.arm
        self._check_arm(arm)
        self._commanded()
        self._followers[arm].start(trajectory, self.time_s, self.q(arm))
        return self.motion(arm)

    def motion(self, arm: str) -> MotionStatus:
        self._check_arm(arm)
        return self._followers[arm].status(self.time_s)

    def stop(self, arm: str) -> None:
        """Brake ``arm`` to rest (jerk-limited); :meth:`motion` reports STOPPING, then STOPPED."""
        self._check_arm(arm)
        self._commanded()
        self._followers[arm].stop(self.time_s)

    def hold_here(self, arm: str) -> None:
        """Hold ``arm`` at its measured joints from now on. After supervision stopped it on a contact
        that stays (the arm at rest against it), so that the contact's going (the tool letting go of
        what was pressed) does not spring the arm back to where supervision had backed it off to."""
        self._check_arm(arm)
        if self._followers[arm].busy:
            raise BackendError(f"arm {arm} is moving; it can be held where it is only at rest")
        self._commanded()
        self._followers[arm].hold(self.q(arm))

    # ------------------------------------------------------------------ tools
    def open_gripper(self, arm: str, width_m: float | None = None) -> None:
        """Open the fingers to ``width_m`` [m] (default fully); releases what they hold."""
        self._commanded()
        self._open_gripper(arm, width_m)

    def close_gripper(self, arm: str, width_m: float = 0.0, force_n: float | None = None) -> None:
        """Close toward ``width_m`` [m]; if an object blocks the fingers first, hold it with ``force_n`` [N]
        (default and maximum: the gripper's force limit)."""
        self._commanded()
        self._close_gripper(arm, width_m, force_n)

    def suction_on(self, arm: str) -> None:
        """Open the vacuum valve; the cup holds once (and while) a seal forms."""
        self._commanded()
        self._suction_on(arm)

    def suction_off(self, arm: str) -> None:
        """Vent the cup; releases what it holds."""
        self._commanded()
        self._suction_off(arm)

    # A backend implements the tool commands here (the public methods above count them first).
    @abstractmethod
    def _open_gripper(self, arm: str, width_m: float | None) -> None: ...

    @abstractmethod
    def _close_gripper(self, arm: str, width_m: float, force_n: float | None) -> None: ...

    @abstractmethod
    def _suction_on(self, arm: str) -> None: ...

    @abstractmethod
    def _suction_off(self, arm: str) -> None: ...

    @abstractmethod
    def tool(self, arm: str) -> ToolState:
        """The tool's sensors now."""

    def _check_force(self, spec: ToolSpec, force_n: float | None) -> float:
        force = spec.max_force if force_n is None else float(force_n)
        if not 0.0 < force <= spec.max_force + 1e-9:
            raise BackendError(f"grip force must be in (0, {spec.max_force:g}] N, got {force_n}")
        return force

    def _check_width(self, spec: ToolSpec, width_m: float) -> float:
        if not 0.0 <= width_m <= spec.max_opening + 1e-9:
            raise BackendError(f"gripper width must be in [0, {spec.max_opening:g}] m, got {width_m}")
        return float(width_m)

    # ------------------------------------------------------------------ state
    def q(self, arm: str) -> np.ndarray:
        """[rad] the arm's 7 joint positions (kinematic order)."""
        return self.data.qpos[self._qadr[arm]].copy()

    def qd(self, arm: str) -> np.ndarray:
        """[rad/s]"""
        return self.data.qvel[self._dadr[arm]].copy()

    def T_world_tcp(self, arm: str) -> np.ndarray:
        """The measured TCP pose (4x4)."""
        sid = self._tcp_site[arm]
        T = np.eye(4)
        T[:3, :3] = self.data.site_xmat[sid].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[sid]
        return T

    def state(self, arm: str) -> ArmState:
        self._check_arm(arm)
        return ArmState(arm, self.time_s, self.q(arm), self.qd(arm), self.T_world_tcp(arm), self.tool(arm),
                        self.motion(arm))

    @property
    def idle(self) -> bool:
        """No arm moving and no tool command in progress."""
        return not any(f.busy for f in self._followers.values()) and not any(self.tool(a).busy for a in ARMS)

    # ------------------------------------------------------------------ stepping
    def step(self, n: int = 1) -> float:
        """Advance ``n`` control periods; returns the simulated time [s]."""
        for _ in range(int(n)):
            self._step_period()
            t = self.time_s
            for arm, f in self._followers.items():
                if f.busy:
                    q_ref = f.reference(t)[0]
                    tune = self.cfg.control.tracking.holding_tune if self._holding(arm) else 1.0
                    f.update(t, self.q(arm), self.qd(arm), self._tcp_error(arm, q_ref), tune)
            for cb in list(self._callbacks):
                cb(self)
        return self.time_s

    def run_for(self, duration_s: float) -> float:
        """Advance by ``duration_s`` [s] (rounded up to whole control periods)."""
        return self.step(int(np.ceil(duration_s / self.control_period_s - 1e-9)))

    def run_until_idle(self, timeout_s: float = 60.0) -> bool:
        """Step until :attr:`idle` or ``timeout_s`` [s] of simulated time; True when idle."""
        t_end = self.time_s + timeout_s
        while not self.idle:
            if self.time_s >= t_end - 1e-12:
                return False
            self.step()
        return True

    def add_step_callback(self, callback: StepCallback) -> Callable[[], None]:
        """Call ``callback(backend)`` after every control period; returns a function that removes it."""
        self._callbacks.append(callback)
        return lambda: self._callbacks.remove(callback)

    # ------------------------------------------------------------------ setup
    def set_arm(self, arm: str, q: np.ndarray) -> None:
        """Place ``arm`` at ``q`` [rad] at rest (scene setup; not a motion). The arm must not be moving."""
        self._check_arm(arm)
        if self._followers[arm].busy:
            raise BackendError(f"arm {arm} is moving; stop it before placing it")
        q = np.asarray(q, dtype=float)
        if q.shape != (7,):
            raise BackendError(f"set_arm needs 7 joint values, got shape {q.shape}")
        self.data.qpos[self._qadr[arm]] = q
        self.data.qvel[self._dadr[arm]] = 0.0
        self._followers[arm].hold(q)
        self._after_teleport()

    def _after_teleport(self) -> None:
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------------ ground truth (scoring only)
    def object_poses(self) -> dict[str, np.ndarray]:
        """``T_world_object`` (4x4) of every object — simulator ground truth, for scoring and logs only."""
        out = {}
        for name, bid in self._object_bodies.items():
            T = np.eye(4)
            T[:3, :3] = self.data.xmat[bid].reshape(3, 3)
            T[:3, 3] = self.data.xpos[bid]
            out[name] = T
        return out

    @abstractmethod
    def held_object(self, arm: str) -> str | None:
        """The object the tool holds — simulator ground truth, for scoring and logs only."""

    # ------------------------------------------------------------------ internals
    def _holding(self, arm: str) -> bool:
        """Whether ``arm``'s tool sensors say it holds something (fingers held apart, or a seal)."""
        t = self.tool(arm)
        return bool(t.gripping or t.sealed)

    @abstractmethod
    def _step_period(self) -> None:
        """Advance the world by one control period."""

    def _tcp_error(self, arm: str, q_ref: np.ndarray) -> float:
        """[m] distance between the measured TCP and the TCP at the reference ``q_ref``."""
        rd = self._ref_data
        rd.qpos[:] = self.data.qpos
        rd.qpos[self._qadr[arm]] = q_ref
        mujoco.mj_kinematics(self.model, rd)
        sid = self._tcp_site[arm]
        return float(np.linalg.norm(rd.site_xpos[sid] - self.data.site_xpos[sid]))
