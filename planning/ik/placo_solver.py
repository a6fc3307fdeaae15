"""IK with PlaCo's ``KinematicsSolver``: a frame task on the TCP, joint limits and self-collision avoidance.

Each ``solve(True)`` is one QP step of PlaCo (C++) on the whole robot with every joint but the arm's
masked, so the other arm and the fingers stay where the seed has them and the self-collision
constraint keeps the arm away from the body and from the other arm at its current pose. The
constraint uses the pairs :class:`~planning.collision_world.ArmChecker` would check (neighbours and
never-colliding pairs left out), written to a ``collisions.json`` PlaCo loads.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import placo

from executive.config import IKConfig
from planning.cache import content_hash, planning_cache_path
from planning.collision_pairs import never_colliding_pairs
from planning.ik.seeds import SeedLibrary
from planning.ik.solver import RestartingIK, Validity, ik_settings
from planning.ik.targets import Goal, Symmetry
from robot.model import RobotModel
from robot.yumi.description import Arm

#: Every this many iterations a start must have cut its error by :data:`PROGRESS_FACTOR`, or it is dropped.
PROGRESS_WINDOW = 12
PROGRESS_FACTOR = 0.5
#: PlaCo's self-collision constraint becomes active below this distance between two bodies [m].
COLLISION_TRIGGER = 0.03


def arm_collision_pairs(robot: RobotModel, arm: Arm, never: frozenset) -> list[list[str]]:
    """Link pairs (URDF names) the self-collision constraint watches while ``arm`` moves."""
    desc = robot.desc
    links = [link.name for link in desc.links if link.shapes]
    moving = [name for name in links if desc.link(name).arm == arm]
    pairs = set()
    for a in moving:
        for b in links:
            if a == b or desc.self_collision_excluded(a, b) or tuple(sorted((a, b))) in never:
                continue
            pairs.add(tuple(sorted((a, b))))
    return [list(p) for p in sorted(pairs)]


@contextlib.contextmanager
def _quiet_native_output():
    """Silence C++ output on file descriptors 1 and 2 for the duration."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        for fd, copy in zip((1, 2), saved):
            os.dup2(copy, fd)
            os.close(copy)


def placo_urdf(robot: RobotModel, arm: Arm, sample_pairs: int) -> Path:
    """The URDF in a folder of its own with the ``collisions.json`` PlaCo loads beside it (cached)."""
    pairs = arm_collision_pairs(robot, arm, never_colliding_pairs(robot, sample_pairs))
    folder = planning_cache_path(f"placo_{arm}_{content_hash(robot.digest, pairs)}")
    urdf = folder / "yumi.urdf"
    if not urdf.exists():
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "collisions.json").write_text(json.dumps(pairs))
        tmp = folder / "yumi.urdf.tmp"
        tmp.write_text(robot.urdf)
        os.replace(tmp, urdf)
    return urdf


class PlacoIK(RestartingIK):
    """PlaCo ``KinematicsSolver`` IK for one arm (frame task, joint limits, self-collision constraint)."""

    name = "placo"

    def __init__(
        self,
        robot: RobotModel,
        arm: Arm,
        settings: IKConfig | None = None,
        symmetry: Symmetry = Symmetry.NONE,
        library: SeedLibrary | None = None,
        is_valid: Validity | None = None,
        sample_pairs: int = 0,
        **overrides,
    ):
        super().__init__(robot, arm, ik_settings(settings, **overrides), symmetry, library, is_valid)
        settings = self.settings
        with _quiet_native_output():  # PlaCo prints the pairs in collision at the neutral pose (the arms cross there)
            self.wrapper = placo.RobotWrapper(str(placo_urdf(robot, arm, sample_pairs)))
        names = list(self.wrapper.joint_names())
        pin_names = [robot.model.names[j] for j in range(1, robot.model.njoints)]
        if names != pin_names:
            raise RuntimeError(f"PlaCo joint order {names} differs from Pinocchio's {pin_names}")
        arm_joints = set(robot.desc.arm_joints[arm])
        self.tcp = robot.tcp_frame(arm)
        # Two QPs on the same robot: a fast one (frame task + joint limits) for the descents, and the
        # same with PlaCo's self-collision constraint to repair a converged pose that collides.
        self.solver, self.task = self._make_solver(names, arm_joints)
        self.safe_solver, self.safe_task = self._make_solver(names, arm_joints)
        collisions = self.safe_solver.add_avoid_self_collisions_constraint()
        collisions.configure("self_collisions", "hard")
        collisions.self_collisions_margin = settings.self_collision_margin
        collisions.self_collisions_trigger = COLLISION_TRIGGER
        self._q_offset = 7  # PlaCo's configuration starts with the floating base (xyz + quaternion)
        self._arm_slots = self._q_offset + robot.q_indices(arm)
        # The joint-limit constraint covers the masked joints too: one given a hair past its limit (a
        # finger pressed shut reads -1 mm) makes every QP infeasible, so the state is clipped to them.
        self._q_lower = np.array(robot.model.lowerPositionLimit, dtype=float)
        self._q_upper = np.array(robot.model.upperPositionLimit, dtype=float)

    def _make_solver(self, names: list[str], arm_joints: set[str]):
        solver = placo.KinematicsSolver(self.wrapper)
        solver.mask_fbase(True)
        solver.enable_joint_limits(True)
        solver.enable_velocity_limits(False)
        for n in names:
            if n not in arm_joints:
                solver.mask_dof(n)
        task = solver.add_frame_task(self.tcp, np.eye(4))
        task.configure(self.tcp, "soft", 1.0, 1.0)
        return solver, task

    def _set_state(self, q_arm: np.ndarray, q_full: np.ndarray) -> None:
        q = self.wrapper.state.q
        q[self._q_offset:] = np.minimum(np.maximum(q_full, self._q_lower), self._q_upper)
        q[self._arm_slots] = q_arm
        self.wrapper.state.q = q
        self.wrapper.update_kinematics()

    def _tcp_pose(self, q_arm: np.ndarray, q_full: np.ndarray) -> np.ndarray:
        self._set_state(q_arm, q_full)
        return np.array(self.wrapper.get_T_world_frame(self.tcp))

    def _descend(self, q: np.ndarray, q_full: np.ndarray, goal: Goal, deadline: float) -> tuple[np.ndarray, float, float, int]:
        return self._run(self.solver, self.task, q, q_full, goal, deadline)

    def _repair(self, q: np.ndarray, q_full: np.ndarray, goal: Goal, deadline: float) -> tuple[np.ndarray, float, float, int]:
        """From a converged pose in self-collision, descend again with the self-collision constraint."""
        return self._run(self.safe_solver, self.safe_task, q, q_full, goal, deadline)

    def _run(self, solver, task, q, q_full, goal: Goal, deadline: float) -> tuple[np.ndarray, float, float, int]:
        wrapper, tcp = self.wrapper, self.tcp
        tol_p, tol_r = self.tol_position, self.tol_rotation
        self._set_state(q, q_full)
        T_goal = np.array(goal.T_world_tcp, dtype=float)
        task.T_world_frame = T_goal
        pe = re = np.inf
        checkpoint = np.inf
        it = 0
        slots = self._arm_slots
        for it in range(1, self.max_iterations + 1):
            T = wrapper.get_T_world_frame(tcp)
            if goal.free_yaw:
                T_goal[:3, :3] = goal.rotation_for(T[:3, :3])
                task.T_world_frame = T_goal
            dp = T[:3, 3] - T_goal[:3, 3]
            pe = float(np.sqrt(dp @ dp))
            c = (np.trace(T_goal[:3, :3].T @ T[:3, :3]) - 1.0) / 2.0
            re = float(np.arccos(min(1.0, max(-1.0, c))))
            if pe < tol_p and re < tol_r:
                break
            e2 = pe * pe + re * re
            if it % PROGRESS_WINDOW == 0:
                if e2 > PROGRESS_FACTOR * checkpoint or time.perf_counter() > deadline:
                    break
                checkpoint = e2
            elif it == 1:
                checkpoint = e2
            try:
                solver.solve(True)
            except RuntimeError:  # an infeasible QP (e.g. a start already in collision): drop this start
                break
            wrapper.update_kinematics()
        q_out = np.array(wrapper.state.q[slots], dtype=float)
        return np.clip(q_out, self.lower, self.upper), pe, re, it
