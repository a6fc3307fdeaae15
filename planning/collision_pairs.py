"""Which robot link pairs need self-collision checks: neighbours are left out, and so are pairs that never
come close in random configurations (found by sampling, as MoveIt's setup assistant does).

The sampled result is cached on disk per robot model (its URDF digest) and sampling settings.
"""

from __future__ import annotations

import json
import os
import tempfile

import numpy as np
import pinocchio as pin

from planning.robot_geometry import RobotGeometry, add_robot_geometries, robot_shapes
from robot.model import RobotModel, cache_dir

#: Bumped when the sampling changes, so old cache files are not reused.
_VERSION = 2
#: Two links count as "may collide" when their shapes come this close [m] in some sample.
SAMPLING_MARGIN = 0.03


def candidate_shape_pairs(robot: RobotModel, shapes: list[RobotGeometry]) -> list[tuple[int, int]]:
    """Shape index pairs worth checking at all: not on the same rigid part, not joint neighbours."""
    pairs = []
    for i in range(len(shapes)):
        for k in range(i + 1, len(shapes)):
            a, b = shapes[i], shapes[k]
            if a.arm is None and b.arm is None:
                continue  # the body does not move relative to itself
            if robot.desc.self_collision_excluded(a.link, b.link):
                continue
            pairs.append((i, k))
    return pairs


def _random_full_q(robot: RobotModel, rng: np.random.Generator) -> np.ndarray:
    q = robot.neutral()
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    q[:] = rng.uniform(lo, hi)
    return q


def sample_never_colliding(robot: RobotModel, samples: int, rng: np.random.Generator) -> frozenset[tuple[str, str]]:
    """Link pairs (sorted names, within one arm or with the body) whose shapes never came within
    :data:`SAMPLING_MARGIN` [m] in ``samples`` random configurations."""
    shapes = robot_shapes(robot)
    gm = pin.GeometryModel()
    add_robot_geometries(robot, gm, shapes)
    # Only pairs within one arm (or with the body) may be dropped: two arms meet in too many ways for
    # a sample to show that two of their links never do.
    pairs = [(i, k) for i, k in candidate_shape_pairs(robot, shapes)
             if shapes[i].arm is None or shapes[k].arm is None or shapes[i].arm == shapes[k].arm]
    for i, k in pairs:
        gm.addCollisionPair(pin.CollisionPair(i, k))
    gd = pin.GeometryData(gm)
    for req in gd.collisionRequests:
        req.security_margin = SAMPLING_MARGIN
    data = robot.model.createData()
    hit = np.zeros(len(pairs), bool)
    for _ in range(samples):
        pin.computeCollisions(robot.model, data, gm, gd, _random_full_q(robot, rng), False)
        for k, res in enumerate(gd.collisionResults):
            if res.isCollision():
                hit[k] = True
    links_hit: set[tuple[str, str]] = set()
    links_all: set[tuple[str, str]] = set()
    for (i, k), h in zip(pairs, hit):
        key = tuple(sorted((shapes[i].link, shapes[k].link)))
        links_all.add(key)
        if h:
            links_hit.add(key)
    return frozenset(links_all - links_hit)


def never_colliding_pairs(robot: RobotModel, samples: int, seed: int = 0) -> frozenset[tuple[str, str]]:
    """:func:`sample_never_colliding`, cached under ``cache_dir()/planning`` (0 samples: none disabled)."""
    if samples <= 0:
        return frozenset()
    path = cache_dir() / "planning" / f"never_colliding_{robot.digest}_{samples}_{seed}_v{_VERSION}.json"
    if path.exists():
        try:
            return frozenset(tuple(p) for p in json.loads(path.read_text()))
        except (ValueError, OSError):
            pass  # a broken cache file is rebuilt
    result = sample_never_colliding(robot, samples, np.random.default_rng(seed))
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile("w", dir=path.parent, delete=False, suffix=".tmp") as f:
        json.dump(sorted(result), f)
    os.replace(f.name, path)
    return result

