"""What a backend reports: the motion of an arm, its tool's sensors and the arm's joint state.

All are frozen snapshots; a backend hands out new ones after every step. Units: SI, radians.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np


class MotionPhase(enum.Enum):
    IDLE = "idle"  # no motion started yet: the arm holds its position
    RUNNING = "running"  # following the trajectory's samples
    SETTLING = "settling"  # past the last sample, waiting for the joints to reach the goal
    STOPPING = "stopping"  # stop() was called: braking to rest within the joint limits
    DONE = "done"  # reached the goal
    STOPPED = "stopped"  # came to rest after stop()
    FAILED = "failed"  # supervision stopped the arm (blocked, or never settled); see ``reason``


#: Phases in which the arm is still moving on behalf of a command.
BUSY_PHASES = frozenset({MotionPhase.RUNNING, MotionPhase.SETTLING, MotionPhase.STOPPING})


@dataclass(frozen=True)
class MotionStatus:
    """Progress of one arm's current (or last) motion.

    ``progress`` is the fraction [0, 1] of the trajectory's duration elapsed; ``elapsed_s`` is the time
    since the start [s]; ``max_joint_error_rad`` and ``max_tcp_error_m`` are the largest tracking errors
    seen so far (measured minus reference, at the control rate) and ``tcp_error_m`` the latest one;
    ``blocked``: supervision stopped the arm because something was in the way (a FAILED motion that
    was not blocked never settled).
    """

    arm: str
    phase: MotionPhase
    progress: float = 0.0
    elapsed_s: float = 0.0
    duration_s: float = 0.0
    max_joint_error_rad: float = 0.0
    max_tcp_error_m: float = 0.0
    tcp_error_m: float = 0.0
    reason: str = ""
    blocked: bool = False

    @property
    def busy(self) -> bool:
        return self.phase in BUSY_PHASES

    @property
    def succeeded(self) -> bool:
        return self.phase is MotionPhase.DONE


@dataclass(frozen=True)
class ToolState:
    """The tool's sensors, as a real controller reads them.

    Gripper: ``finger_width_m`` is the measured gap between the pads [m], ``commanded_width_m`` the last
    commanded one; ``gripping`` is true when the fingers stopped more than the width tolerance wider
    than commanded while closing (something is between them). Suction: ``suction_on`` is the valve
    command, ``vacuum`` the sealed fraction of the cup rim [0, 1] (a pressure-sensor proxy) and
    ``sealed`` whether the whole rim sealed (the vacuum holds). ``busy`` while a command is in progress.
    """

    kind: str  # "gripper" | "suction"
    busy: bool = False
    finger_width_m: float = 0.0
    commanded_width_m: float = 0.0
    force_limit_n: float = 0.0
    gripping: bool = False
    suction_on: bool = False
    vacuum: float = 0.0
    sealed: bool = False
    detail: str = ""


@dataclass(frozen=True)
class ArmState:
    """Joint positions ``q`` [rad] and velocities ``qd`` [rad/s] (7, kinematic order), the measured
    ``T_world_tcp`` (4x4), the tool's sensors and the motion's status, at ``time_s`` [s]."""

    arm: str
    time_s: float
    q: np.ndarray = field(repr=False)
    qd: np.ndarray = field(repr=False)
    T_world_tcp: np.ndarray = field(repr=False)
    tool: ToolState
    motion: MotionStatus
