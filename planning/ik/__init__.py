"""Inverse kinematics for one arm: a target tool pose in, an :class:`IKResult` out.

Two solvers share the :class:`IKSolver` interface and the restart driver of :mod:`planning.ik.solver`:
:class:`PinocchioIK` (Levenberg-Marquardt damped least squares with joint limits) and
:class:`PlacoIK` (PlaCo's ``KinematicsSolver``: frame task, joint limits, self-collision constraint).
:func:`make_ik_solver` builds the one ``planning.ik.solver`` names, with the arm's seed library and a
validity check against the robot, table and bins (or the collision world you pass). Targets are
tool-aware (:mod:`planning.ik.targets`): a grasp may flip 180 deg about its approach axis, a suction
pose is free about the cup normal.
"""

from __future__ import annotations

from executive.config import PgsConfig
from planning.ik.pinocchio_solver import PinocchioIK
from planning.ik.placo_solver import PlacoIK
from planning.ik.result import IKResult, IKStatus
from planning.ik.seeds import SeedLibrary
from planning.ik.solver import IKSolver, RestartingIK, Validity
from planning.ik.targets import Goal, Symmetry, ToolTarget, as_target, tool_symmetry
from robot.model import RobotModel
from robot.yumi.description import Arm

SOLVERS = {"pinocchio": PinocchioIK, "placo": PlacoIK}


def make_ik_solver(
    cfg: PgsConfig,
    robot: RobotModel,
    arm: Arm,
    is_valid: Validity | None = None,
    symmetry: Symmetry | None = None,
    library: SeedLibrary | None = None,
    solver: str | None = None,
) -> RestartingIK:
    """The IK solver ``cfg.planning.ik.solver`` (or ``solver``) for ``arm``.

    Args:
        is_valid: check of a converged full configuration; default: collision-free with the body, the
            other arm (at the seed's pose), the table and bins (an empty-table :class:`CollisionWorld`).
        symmetry: what a plain 4x4 target may do about its z axis; default from the arm's tool.
        library: the arm's seed library; default: the cached one for this model and config.
    """
    name = solver or cfg.planning.ik.solver
    if name not in SOLVERS:
        raise ValueError(f"unknown IK solver {name!r} (valid: {', '.join(SOLVERS)})")
    if arm not in ("left", "right"):
        raise ValueError(f"unknown arm {arm!r} (valid: left, right)")
    if is_valid is None:
        from planning.collision_world import CollisionWorld

        is_valid = CollisionWorld(robot, cfg).checker(arm).is_valid
    if symmetry is None:
        symmetry = tool_symmetry(robot.desc.tools[arm].kind)
    if library is None:
        library = SeedLibrary.load_or_build(robot, cfg, arm)
    if name == "placo":
        return PlacoIK(robot, arm, cfg.planning.ik, symmetry, library, is_valid, cfg.planning.collision.sample_pairs)
    return PinocchioIK(robot, arm, cfg.planning.ik, symmetry, library, is_valid)


__all__ = [
    "Goal", "IKResult", "IKSolver", "IKStatus", "PinocchioIK", "PlacoIK", "RestartingIK", "SeedLibrary", "Symmetry",
    "ToolTarget", "Validity", "as_target", "make_ik_solver", "tool_symmetry",
]
