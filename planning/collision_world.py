"""The collision world the planner sees: the robot, the table, the drop-off bins and the perceived scene.

The scene comes from a world-frame point cloud (N x 3, e.g. the depth sensor's ``Capture.cloud``), never
from the simulator's ground truth: points on the table plane belong to the table box, points on the
robot itself are dropped, and the rest becomes a coal octree. :meth:`CollisionWorld.checker` builds an
:class:`ArmChecker` for one moving arm: the other arm is an obstacle at whatever pose the full
configuration gives it, link pairs that are neighbours or never collide (sampled) are left out, a held
object moves with the tool, and during the last centimetres of an approach the tool may touch the
target's neighbourhood (:class:`AllowedRegion`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from executive.config import PgsConfig
from planning.collision_pairs import never_colliding_pairs
from planning.robot_geometry import ShapeSet, add_robot_geometries, robot_shapes
from robot.model import RobotModel
from robot.yumi.description import Arm

#: Behind the clearing area the physical table carries the robot (``robot.world.TABLE_BACK_X``).
TABLE_BACK_X = -0.45  # [m]
#: Drop-off bin wall thickness, as ``robot.world`` builds the bins [m].
BIN_WALL = 0.005
#: A held object's box is checked this much smaller than given (beyond the padding) [m].
HELD_SHRINK = 0.002


@dataclass(frozen=True)
class AllowedRegion:
    """Scene points the tool (and a held object) may touch: within ``radius`` [m] horizontally of the
    segment ``center`` -> ``end`` (world; ``end`` None: a vertical cylinder about ``center``).

    An approach allows the target's neighbourhood (a cylinder about the grasp point); a push stroke
    allows the band its tool sweeps (``center`` = stroke start, ``end`` = stroke end).
    """

    center: np.ndarray = field(repr=False)
    radius: float
    end: np.ndarray | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        c = np.round(np.asarray(self.center, float), 3).tolist()
        e = "" if self.end is None else f", end={np.round(np.asarray(self.end, float), 3).tolist()}"
        return f"AllowedRegion(center={c}{e}, radius={self.radius})"

    def _offsets(self, points: np.ndarray) -> np.ndarray:
        """Horizontal offsets of ``points`` from the region's axis (point or segment)."""
        a = np.asarray(self.center, float)[:2]
        d = np.asarray(points)[:, :2] - a
        if self.end is not None:
            ab = np.asarray(self.end, float)[:2] - a
            n2 = float(ab @ ab)
            if n2 > 1e-12:
                t = np.clip(d @ ab / n2, 0.0, 1.0)
                d = d - t[:, None] * ab
        return d

    def contains(self, points: np.ndarray) -> np.ndarray:
        d = self._offsets(points)
        return np.einsum("ij,ij->i", d, d) <= self.radius**2

    def nearby(self, points: np.ndarray, distance: float) -> np.ndarray:
        """Points within ``radius + distance`` [m] horizontally of the axis."""
        d = self._offsets(points)
        return np.einsum("ij,ij->i", d, d) <= (self.radius + distance) ** 2


@dataclass(frozen=True)
class AttachedObject:
    """An object held by ``arm``'s tool: a box of ``half_extents`` [m] placed at ``T_tcp_object``."""

    arm: Arm
    half_extents: tuple[float, float, float]
    T_tcp_object: np.ndarray = field(repr=False)

    def contains(self, points: np.ndarray, T_world_tcp: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """(N,) bool: the world ``points`` [m] inside the box grown by ``margin`` [m], the tool at
        ``T_world_tcp``."""
        T = np.asarray(T_world_tcp, float) @ np.asarray(self.T_tcp_object, float)
        local = (np.asarray(points, float) - T[:3, 3]) @ T[:3, :3]
        return np.all(np.abs(local) <= np.asarray(self.half_extents, float) + margin, axis=1)

    def corners(self, T_world_tcp: np.ndarray) -> np.ndarray:
        """(8, 3) world corners [m] of the box, the tool at ``T_world_tcp``."""
        T = np.asarray(T_world_tcp, float) @ np.asarray(self.T_tcp_object, float)
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        return (signs * np.asarray(self.half_extents, float)) @ T[:3, :3].T + T[:3, 3]

    def lowest_z(self, T_world_tcp: np.ndarray) -> float:
        """World z [m] of the box's lowest corner, the tool at ``T_world_tcp``."""
        T = np.asarray(T_world_tcp, float) @ np.asarray(self.T_tcp_object, float)
        reach = np.abs(T[2, :3]) @ np.asarray(self.half_extents, float)  # the lowest corner's depth below the centre
        return float(T[2, 3] - reach)


def _region_key(allow: AllowedRegion | None):
    if allow is None:
        return None
    end = None if allow.end is None else tuple(np.round(np.asarray(allow.end, float), 9))
    return (tuple(np.round(np.asarray(allow.center, float), 9)), end, allow.radius)


def _attached_key(att: AttachedObject | None):
    if att is None:
        return None
    return (att.arm, tuple(att.half_extents), np.asarray(att.T_tcp_object, float).round(9).tobytes())


def tool_reach(robot: RobotModel) -> float:
    """How far [m] any tool shape reaches from its TCP (largest over both arms; bounding spheres)."""
    reach = 0.0
    for arm in ("left", "right"):
        tcp = robot.frame_id(robot.tcp_frame(arm))
        q = robot.neutral()
        frames = robot.fk_all(q)
        T_tcp = frames[robot.model.frames[tcp].name]
        for link in robot.desc.links:
            if link.arm != arm or robot.desc.link(link.name).group != "tool":
                continue
            for shape in link.shapes:
                T = frames[link.name] @ shape.T_link_shape
                r = float(np.linalg.norm(shape.size)) if shape.kind == "box" else float(shape.size[0] + shape.size[1])
                reach = max(reach, float(np.linalg.norm(T[:3, 3] - T_tcp[:3, 3])) + r)
    return reach


def static_boxes(cfg: PgsConfig) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``(name, centre, half extents)`` [m] of the table and the drop-off bins, as ``robot.world`` builds them."""
    t = cfg.world.table
    (_, x1), (y0, y1) = t.x_range, t.y_range
    boxes = [("table", np.array([(TABLE_BACK_X + x1) / 2, (y0 + y1) / 2, -t.thickness / 2]),
              np.array([(x1 - TABLE_BACK_X) / 2, (y1 - y0) / 2, t.thickness / 2]))]
    d, w = cfg.world.dropoff, BIN_WALL
    bx, by, bh = d.bin_size
    for arm in ("left", "right"):
        c = np.array([*getattr(d, arm), 0.0])
        boxes.append((f"dropoff_{arm}_floor", c + [0, 0, w / 2], np.array([bx / 2 + w, by / 2 + w, w / 2])))
        walls = [(bx / 2 + w / 2, 0, w / 2, by / 2 + w), (-bx / 2 - w / 2, 0, w / 2, by / 2 + w),
                 (0, by / 2 + w / 2, bx / 2 + w, w / 2), (0, -by / 2 - w / 2, bx / 2 + w, w / 2)]
        for k, (px, py, hx, hy) in enumerate(walls):
            boxes.append((f"dropoff_{arm}_wall{k}", c + [px, py, bh / 2], np.array([hx, hy, bh / 2])))
    return boxes


def voxel_octree(points: np.ndarray, resolution: float) -> coal.OcTree | None:
    """A coal octree of ``points`` [m] with leaves of ``resolution`` [m] (None for no points).

    Points are first reduced to one per occupied voxel (the octree would merge them anyway), which
    makes building it several times faster for a dense cloud.
    """
    if len(points) == 0:
        return None
    cells = np.floor(np.asarray(points, float) / resolution).astype(np.int64)
    lo = cells.min(axis=0)
    cells -= lo
    span = cells.max(axis=0) + 1
    flat = np.unique((cells[:, 0] * span[1] + cells[:, 1]) * span[2] + cells[:, 2])
    cells = np.column_stack([flat // (span[1] * span[2]), (flat // span[2]) % span[1], flat % span[2]]) + lo
    return coal.makeOctree((cells + 0.5) * resolution, resolution)


class CollisionWorld:
    """Robot, table, bins and the scene octree built from a perceived point cloud.

    Args:
        robot: the robot model.
        cfg: settings (``planning.collision`` and the world's table and bins).
        cloud: (N, 3) world points [m] of the scene (NaN rows are ignored); None or empty: empty table.
        q_capture: full configuration at capture time; points on the robot there are dropped.
        exclude: (N,) bool, points to leave out (e.g. a held object's own points).
    """

    def __init__(
        self,
        robot: RobotModel,
        cfg: PgsConfig,
        cloud: np.ndarray | None = None,
        q_capture: np.ndarray | None = None,
        exclude: np.ndarray | None = None,
    ):
        self.robot = robot
        self.cfg = cfg
        self.settings = cfg.planning.collision
        self.shapes = robot_shapes(robot)
        self._shape_set: ShapeSet | None = None
        self.never_colliding = never_colliding_pairs(robot, self.settings.sample_pairs)
        self.points = self._filter(cloud, q_capture, exclude)
        self.octree = voxel_octree(self.points, self.settings.octree_resolution)
        self.static = static_boxes(cfg)
        self.tool_reach = tool_reach(robot)

    # ------------------------------------------------------------------ the scene
    def _filter(self, cloud, q_capture, exclude) -> np.ndarray:
        if cloud is None:
            return np.zeros((0, 3))
        pts = np.asarray(cloud, dtype=float).reshape(-1, 3)
        keep = np.all(np.isfinite(pts), axis=1)
        if exclude is not None:
            keep &= ~np.asarray(exclude, bool).reshape(-1)
        keep &= pts[:, 2] >= self.settings.table_clearance
        pts = pts[keep]
        if q_capture is not None and len(pts):
            pts = pts[~self.shape_set.near_mask(pts, q_capture, self.settings.robot_filter_margin)]
        return pts

    @property
    def shape_set(self) -> ShapeSet:
        if self._shape_set is None:
            self._shape_set = ShapeSet(self.robot)
        return self._shape_set

    def without(self, mask: np.ndarray) -> "CollisionWorld":
        """The same world with the scene points ``mask`` (over :attr:`points`) removed (e.g. a picked object)."""
        out = object.__new__(CollisionWorld)
        out.__dict__.update(self.__dict__)
        out._checkers = {}
        out.points = self.points[~np.asarray(mask, bool)]
        out.octree = voxel_octree(out.points, self.settings.octree_resolution)
        return out

    def checker(self, arm: Arm, allow: AllowedRegion | None = None, attached: AttachedObject | None = None) -> "ArmChecker":
        """The checker for ``arm`` moving (kept: the same arguments give the same checker)."""
        key = (arm, _region_key(allow), _attached_key(attached))
        cache = self.__dict__.setdefault("_checkers", {})
        if key not in cache:
            if allow is None or self.octree is None:
                cache[key] = ArmChecker(self, arm, None, attached)
            else:
                # Everything but the tool against the scene (shared by every target), and the tool
                # against the scene outside the allowed region (small, built per target).
                rest_key = (arm, "no_tool_scene", _attached_key(attached))
                if rest_key not in cache:
                    cache[rest_key] = ArmChecker(self, arm, None, attached, part="no_tool_scene")
                cache[key] = CompositeChecker(cache[rest_key], ArmChecker(self, arm, allow, attached, part="tool_scene"))
        return cache[key]


@dataclass(frozen=True)
class RobotPairTable:
    """Per arm: the shape indices that move with it, those on its tool, and the robot shape pairs to check."""

    moving: dict[str, list[int]]
    tool: dict[str, set[int]]
    pairs: dict[str, list[tuple[int, int]]]


_PAIR_TABLES: dict[tuple[str, frozenset], RobotPairTable] = {}


def robot_pair_table(robot: RobotModel, never: frozenset) -> RobotPairTable:
    """Robot-robot pairs per moving arm: not joint neighbours, not never-colliding (cached per model)."""
    key = (robot.digest, never)
    if key in _PAIR_TABLES:
        return _PAIR_TABLES[key]
    shapes = robot_shapes(robot)
    desc = robot.desc
    links = sorted({s.link for s in shapes})
    skip = {(a, b) for a in links for b in links if desc.self_collision_excluded(a, b) or tuple(sorted((a, b))) in never}
    moving, tool, pairs = {}, {}, {}
    for arm in ("left", "right"):
        moving[arm] = [i for i, s in enumerate(shapes) if s.arm == arm]
        tool[arm] = {i for i in moving[arm] if desc.link(shapes[i].link).group == "tool"}
        pairs[arm] = [(i, k) for i in moving[arm] for k, other in enumerate(shapes)
                      if k != i and not (other.arm == arm and k < i) and (shapes[i].link, other.link) not in skip]
    table = RobotPairTable(moving, tool, pairs)
    _PAIR_TABLES[key] = table
    return table


class ArmChecker:
    """Whether configurations are collision-free while ``arm`` moves and everything else stays put.

    Every query takes a full configuration (Pinocchio order): the other arm and the fingers are
    obstacles at the pose it gives them.
    """

    def __init__(self, world: CollisionWorld, arm: Arm, allow: AllowedRegion | None, attached: AttachedObject | None,
                 part: str = "all"):
        """``part``: ``all`` (everything), ``no_tool_scene`` (all but the tool / held object against the
        scene) or ``tool_scene`` (only the tool / held object against the scene outside ``allow``)."""
        self.world, self.arm, self.allow, self.attached, self.part = world, arm, allow, attached, part
        robot = world.robot
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        table = robot_pair_table(robot, world.never_colliding)
        moving, tool = table.moving[arm], table.tool[arm]
        gm = pin.GeometryModel()
        all_shapes = world.shapes
        keep = sorted(tool) if part == "tool_scene" else list(range(len(all_shapes)))
        index = {k: i for i, k in enumerate(keep)}  # shape index -> geometry id
        shapes = [all_shapes[k] for k in keep]
        add_robot_geometries(robot, gm, shapes)
        self.names: list[str] = [s.name for s in shapes]
        env_ids: list[int] = []
        pad = world.settings.padding
        if part != "tool_scene":
            for name, center, half in world.static:
                # Grown by the padding (broad phase ignores security margins); the octree's voxels already
                # over-approximate the points by up to one leaf.
                grow = world.settings.table_padding if name == "table" else pad
                box = coal.Box(*(2 * (half + grow)))
                env_ids.append(gm.addGeometryObject(pin.GeometryObject(name, 0, 0, pin.SE3(np.eye(3), center), box)))
                self.names.append(name)
        scene_id = allowed_id = attached_id = None
        if world.octree is not None and part != "tool_scene":
            scene_id = gm.addGeometryObject(pin.GeometryObject("scene", 0, 0, pin.SE3.Identity(), world.octree))
            self.names.append("scene")
        if part == "tool_scene" and allow is not None and world.octree is not None:
            # The tool only nears the allowed region's points while it is within its reach of the
            # region: its octree holds the other points within that distance (cheap to build).
            rest = world.points[allow.nearby(world.points, world.tool_reach + world.settings.allow_distance)
                                & ~allow.contains(world.points)]
            if len(rest):
                tree = voxel_octree(rest, world.settings.octree_resolution)
                allowed_id = gm.addGeometryObject(pin.GeometryObject("scene_outside_allowed", 0, 0, pin.SE3.Identity(), tree))
                self.names.append("scene_outside_allowed")
        if attached is not None:
            tcp = robot.frame_id(robot.tcp_frame(attached.arm))
            frame = robot.model.frames[tcp]
            placement = frame.placement * pin.SE3(np.asarray(attached.T_tcp_object, float))
            # Shrunk by the padding and 2 mm: a held object may graze what it rested on (table, neighbours).
            half = np.maximum(np.asarray(attached.half_extents, float) - pad - HELD_SHRINK, 1e-3)
            attached_id = gm.addGeometryObject(pin.GeometryObject(
                "held_object", frame.parentJoint, tcp, placement, coal.Box(*(2 * half))))
            self.names.append("held_object")

        pairs: list[tuple[int, int]] = []
        if part == "tool_scene":
            if allowed_id is not None:
                pairs += [(index[i], allowed_id) for i in sorted(tool)]
                if attached_id is not None:
                    pairs.append((attached_id, allowed_id))
        else:
            pairs += list(table.pairs[arm])
            for i in moving:
                pairs += [(i, e) for e in env_ids]
                if scene_id is not None and not (part == "no_tool_scene" and i in tool):
                    pairs.append((i, scene_id))
            if attached_id is not None:
                held_arm_tool = table.tool[attached.arm]
                pairs += [(attached_id, k) for k in range(len(shapes)) if k not in held_arm_tool]
                pairs += [(attached_id, e) for e in env_ids]
                if scene_id is not None and part == "all":
                    pairs.append((attached_id, scene_id))
        n = gm.ngeoms
        active = np.zeros((n, n), dtype=bool)
        for a, b in pairs:
            active[min(a, b), max(a, b)] = True
        gm.setCollisionPairs(active, True)
        pairs = [(int(cp.first), int(cp.second)) for cp in gm.collisionPairs]
        self.geom_model = gm
        self.geom_data = pin.GeometryData(gm)
        # Broad phase (sweep and prune over AABBs) in front of coal's narrow phase: ~4x faster than
        # testing every pair, same answers (tests/test_collision_world.py checks that).
        self.broadphase = pin.BroadPhaseManager_SSaPCollisionManager(self.model, gm, self.geom_data)
        self.pair_names = [(self.names[a], self.names[b]) for a, b in pairs]
        # Which pairs hold a shape of the other arm (robot shapes keep their indices unless part="tool_scene").
        other = "right" if arm == "left" else "left"
        others = set(table.moving[other]) if part != "tool_scene" else set()
        self._with_other_arm = np.array([a in others or b in others for a, b in pairs], dtype=bool)
        self.q_idx = robot.q_indices(arm)
        self.checks = 0  # states checked so far (for statistics)

    # ------------------------------------------------------------------ queries
    @property
    def n_pairs(self) -> int:
        return len(self.pair_names)

    def is_valid(self, q_full: np.ndarray) -> bool:
        """No collision at the full configuration ``q_full``."""
        self.checks += 1
        return not pin.computeCollisions(self.model, self.data, self.broadphase, q_full, True)

    def collisions(self, q_full: np.ndarray) -> list[tuple[str, str]]:
        """Every colliding pair of geometry names at ``q_full`` (empty when valid)."""
        pin.computeCollisions(self.model, self.data, self.geom_model, self.geom_data, np.asarray(q_full, float), False)
        return [self.pair_names[k] for k, r in enumerate(self.geom_data.collisionResults) if r.isCollision()]

    def touches_other_arm(self, q_full: np.ndarray) -> bool:
        """Whether ``arm`` (or its held object) collides with the other arm at ``q_full`` (both arms
        where it gives them; the table, the bins and the scene are not asked about)."""
        pin.computeCollisions(self.model, self.data, self.geom_model, self.geom_data, np.asarray(q_full, float), False)
        hits = np.array([r.isCollision() for r in self.geom_data.collisionResults], dtype=bool)
        return bool(np.any(hits & self._with_other_arm))

    def arm_state_valid(self, q_base: np.ndarray, q_arm: np.ndarray) -> bool:
        q = np.array(q_base, dtype=float)
        q[self.q_idx] = q_arm
        return self.is_valid(q)

    def first_invalid(self, q_base: np.ndarray, Q_arm: np.ndarray, order: np.ndarray | None = None) -> int:
        """Index of the first invalid row of ``Q_arm`` (N x 7) in ``order`` (default: as given), -1 if none."""
        q = np.array(q_base, dtype=float)
        idx = self.q_idx
        model, data, bp = self.model, self.data, self.broadphase
        rows = range(len(Q_arm)) if order is None else order
        for i in rows:
            q[idx] = Q_arm[i]
            self.checks += 1
            if pin.computeCollisions(model, data, bp, q, True):
                return int(i)
        return -1

    def first_invalid_each(self, q_base: np.ndarray, Q_arm: np.ndarray, order: np.ndarray | None = None) -> int:
        """:meth:`first_invalid` by :meth:`is_valid`, one state at a time (checkers made of other checkers)."""
        q = np.array(q_base, dtype=float)
        for i in (range(len(Q_arm)) if order is None else order):
            q[self.q_idx] = Q_arm[i]
            if not self.is_valid(q):
                return int(i)
        return -1

    def segment_valid(self, q_base: np.ndarray, qa: np.ndarray, qb: np.ndarray, resolution: float, check_ends: bool = False) -> bool:
        """Whether the straight joint segment ``qa -> qb`` is valid at ``resolution`` [rad] (max over joints).

        States are checked coarse to fine (bisection order), which finds a collision sooner.
        """
        qa, qb = np.asarray(qa, float), np.asarray(qb, float)
        n = int(np.ceil(np.max(np.abs(qb - qa)) / resolution))
        if n <= 1:
            inner = np.zeros((0, len(qa)))
        else:
            s = bisection_order(n - 1) / n
            inner = qa + s[:, None] * (qb - qa)
        if check_ends:
            inner = np.vstack([qa, qb, inner])
        return self.first_invalid(q_base, inner) < 0


class CompositeChecker(ArmChecker):
    """Valid where every part is (parts of one arm's checks split for reuse): the ArmChecker interface."""

    def __init__(self, *parts: ArmChecker):
        self.parts = parts
        first = parts[0]
        self.world, self.arm, self.robot, self.model = first.world, first.arm, first.robot, first.model
        self.allow = next((p.allow for p in parts if p.allow is not None), None)
        self.attached = first.attached
        self.q_idx = first.q_idx
        self.checks = 0

    @property
    def n_pairs(self) -> int:
        return sum(p.n_pairs for p in self.parts)

    def is_valid(self, q_full: np.ndarray) -> bool:
        self.checks += 1
        return all(p.is_valid(q_full) for p in self.parts)

    def collisions(self, q_full: np.ndarray) -> list[tuple[str, str]]:
        return [hit for p in self.parts for hit in p.collisions(q_full)]

    first_invalid = ArmChecker.first_invalid_each


class ZonedChecker(ArmChecker):
    """``near`` where the arm's TCP is within ``distance`` [m] of ``center`` (the end of a motion into
    contact), ``far`` elsewhere: the same interface as :class:`ArmChecker`."""

    def __init__(self, far: ArmChecker, near: ArmChecker, center: np.ndarray, distance: float):
        self.far, self.near = far, near
        self.center, self.distance = np.asarray(center, float), float(distance)
        self.world, self.arm, self.robot, self.model = far.world, far.arm, far.robot, far.model
        self.q_idx = far.q_idx
        self.data = far.model.createData()
        self._tcp = far.robot.frame_id(far.robot.tcp_frame(far.arm))
        self.checks = 0

    def _checker(self, q_full: np.ndarray) -> ArmChecker:
        pin.forwardKinematics(self.model, self.data, q_full)
        p = pin.updateFramePlacement(self.model, self.data, self._tcp).translation
        return self.near if float(np.linalg.norm(p - self.center)) <= self.distance else self.far

    @property
    def n_pairs(self) -> int:
        return self.far.n_pairs

    def is_valid(self, q_full: np.ndarray) -> bool:
        self.checks += 1
        return self._checker(q_full).is_valid(q_full)

    def collisions(self, q_full: np.ndarray) -> list[tuple[str, str]]:
        return self._checker(np.asarray(q_full, float)).collisions(q_full)

    first_invalid = ArmChecker.first_invalid_each


class UprightChecker(ArmChecker):
    """Valid where ``inner`` is and the arm's tool z axis (the approach direction) stays within
    ``max_tilt_rad`` of straight down: a path constraint for carrying a held object (a joint path
    between two top-down poses may otherwise swing the tool over and fling the object)."""

    def __init__(self, inner: ArmChecker, max_tilt_rad: float):
        self.inner, self.max_tilt_rad = inner, float(max_tilt_rad)
        self.world, self.arm, self.robot, self.model = inner.world, inner.arm, inner.robot, inner.model
        self.allow, self.attached = getattr(inner, "allow", None), getattr(inner, "attached", None)
        self.q_idx = inner.q_idx
        self.data = inner.model.createData()
        self._tcp = inner.robot.frame_id(inner.robot.tcp_frame(inner.arm))
        self._min_down = float(np.cos(self.max_tilt_rad))
        self.checks = 0

    def _down(self, q_full: np.ndarray) -> float:
        """cos of the angle between the tool z axis and straight down at ``q_full``."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q_full, float))
        return float(-pin.updateFramePlacement(self.model, self.data, self._tcp).rotation[2, 2])

    def tilt_rad(self, q_full: np.ndarray) -> float:
        """Angle [rad] between the tool z axis and straight down at ``q_full``."""
        return float(np.arccos(np.clip(self._down(q_full), -1.0, 1.0)))

    @property
    def n_pairs(self) -> int:
        return self.inner.n_pairs

    def is_valid(self, q_full: np.ndarray) -> bool:
        self.checks += 1
        if self._down(q_full) < self._min_down:
            return False
        return self.inner.is_valid(q_full)

    def collisions(self, q_full: np.ndarray) -> list[tuple[str, str]]:
        hits = list(self.inner.collisions(q_full))
        tilt = self.tilt_rad(q_full)
        if tilt > self.max_tilt_rad:
            hits.append(("tool", f"tilted {np.degrees(tilt):.0f} deg > {np.degrees(self.max_tilt_rad):.0f} deg"))
        return hits

    first_invalid = ArmChecker.first_invalid_each


def bisection_order(n: int) -> np.ndarray:
    """The integers 1..n ordered coarse to fine (midpoint first, then quarter points, ...)."""
    if n <= 0:
        return np.zeros(0, dtype=int)
    out, seen = [], np.zeros(n + 2, bool)
    step = 1 << int(np.ceil(np.log2(n + 1)))
    while step >= 1:
        for k in range(step, n + 1, step):
            if not seen[k]:
                seen[k] = True
                out.append(k)
        step //= 2
    return np.asarray(out, dtype=float)
