"""A library of random valid arm configurations indexed by their tool pose: IK seeds and the arm's reach.

IK converges in a few iterations from a configuration whose tool pose is near the target; random
restarts need many more. :class:`SeedLibrary` samples ``planning.reachability.library_size`` random
configurations per arm (collision-free with the body, the other arm at home, the table and bins),
stores ``(q, TCP position, TCP z axis)`` and answers "which stored configurations put the tool
nearest this pose" from a KD-tree. It also bounds the arm's reach, so far targets fail at once.
Built once per robot model and config, cached on disk (:mod:`planning.cache`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.spatial import cKDTree

from executive.config import PgsConfig
from planning.cache import content_hash, load_or_build_npz, planning_cache_path
from robot.model import RobotModel
from robot.yumi.description import Arm

_VERSION = 3
#: Weight of the approach axis against the position in the pose distance [m per unit axis difference].
AXIS_WEIGHT = 0.15
#: Slack added to the sampled reach before a target counts as out of reach [m].
REACH_SLACK = 0.03


def shoulder_point(robot: RobotModel, arm: Arm) -> np.ndarray:
    """World position [m] of the arm's first joint (it does not move with any joint)."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.neutral())
    return data.oMi[robot.model.getJointId(robot.desc.arm_joints[arm][0])].translation.copy()


def home_configuration(robot: RobotModel, cfg: PgsConfig) -> np.ndarray:
    """The full configuration at home with the fingers open, as the MuJoCo world starts."""
    q = robot.compose({"left": cfg.robot.home.left, "right": cfg.robot.home.right})
    model = robot.model
    for arm in ("left", "right"):
        for name in robot.desc.tools[arm].finger_joints:
            j = model.getJointId(name)
            q[model.idx_qs[j]] = model.upperPositionLimit[model.idx_qs[j]]
    return q


class SeedLibrary:
    """Random valid configurations of one arm and their TCP poses.

    Attributes: ``q`` (N x 7) [rad], ``position`` (N x 3) [m] and ``approach`` (N x 3) unit TCP z axes
    in world; ``shoulder`` [m] and ``reach`` [m]: every TCP the arm can place lies within ``reach`` of
    ``shoulder``.
    """

    def __init__(self, arm: Arm, q: np.ndarray, position: np.ndarray, approach: np.ndarray, shoulder: np.ndarray):
        self.arm = arm
        self.q = np.asarray(q, float)
        self.position = np.asarray(position, float)
        self.approach = np.asarray(approach, float)
        self.shoulder = np.asarray(shoulder, float)
        self.reach = float(np.max(np.linalg.norm(self.position - self.shoulder, axis=1))) + REACH_SLACK
        self.tree = cKDTree(np.hstack([self.position, AXIS_WEIGHT * self.approach]))

    def __len__(self) -> int:
        return len(self.q)

    def nearest(self, position: np.ndarray, approach: np.ndarray, k: int) -> np.ndarray:
        """Indices of the ``k`` configurations whose TCP is nearest the pose (position + weighted axis)."""
        if k <= 0:
            return np.zeros(0, dtype=int)
        _, idx = self.tree.query(np.hstack([position, AXIS_WEIGHT * np.asarray(approach)]), k=min(k, len(self)))
        return np.atleast_1d(idx)

    def nearest_batch(self, positions: np.ndarray, approaches: np.ndarray, k: int) -> np.ndarray:
        """(N, k) indices for N poses at once."""
        _, idx = self.tree.query(np.hstack([positions, AXIS_WEIGHT * np.asarray(approaches)]), k=k)
        return idx.reshape(len(positions), k)

    def out_of_reach(self, position: np.ndarray) -> float:
        """How far [m] ``position`` lies beyond the reach (<= 0: within it)."""
        return float(np.linalg.norm(np.asarray(position) - self.shoulder) - self.reach)

    # ------------------------------------------------------------------ building
    @classmethod
    def build(cls, robot: RobotModel, cfg: PgsConfig, arm: Arm, size: int, rng: np.random.Generator) -> "SeedLibrary":
        from planning.collision_world import CollisionWorld  # the empty table: body, other arm, table, bins

        checker = CollisionWorld(robot, cfg).checker(arm)
        base = home_configuration(robot, cfg)
        lim = robot.limits(arm)
        fid = robot.frame_id(robot.tcp_frame(arm))
        model, data = robot.model, robot.model.createData()
        idx = robot.q_indices(arm)
        qs, ps, zs = [], [], []
        q = base.copy()
        while len(qs) < size:
            for qa in rng.uniform(lim.lower, lim.upper, (max(256, size // 4), 7)):
                q[idx] = qa
                if not checker.is_valid(q):
                    continue
                pin.forwardKinematics(model, data, q)
                M = pin.updateFramePlacement(model, data, fid)
                qs.append(qa)
                ps.append(M.translation.copy())
                zs.append(M.rotation[:, 2].copy())
                if len(qs) == size:
                    break
        return cls(arm, np.array(qs), np.array(ps), np.array(zs), shoulder_point(robot, arm))

    @classmethod
    def load_or_build(cls, robot: RobotModel, cfg: PgsConfig, arm: Arm) -> "SeedLibrary":
        """The cached library for this robot model, config and arm (built and cached on a miss)."""
        size = cfg.planning.reachability.library_size
        key = content_hash(robot.digest, arm, size, cfg.robot.home, cfg.world.table, cfg.world.dropoff,
                           cfg.planning.collision.padding, cfg.planning.collision.sample_pairs, _VERSION)
        path = planning_cache_path(f"seeds_{arm}_{key}.npz")

        def build() -> dict[str, np.ndarray]:
            lib = cls.build(robot, cfg, arm, size, np.random.default_rng(1234 + (arm == "right")))
            f32 = np.float32  # seeds need no more precision; halves the file
            return {"q": lib.q.astype(f32), "position": lib.position.astype(f32), "approach": lib.approach.astype(f32),
                    "shoulder": lib.shoulder}

        a = load_or_build_npz(path, build, f"the {arm} arm's IK seed library")
        return cls(arm, a["q"], a["position"], a["approach"], a["shoulder"])
