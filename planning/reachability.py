"""Which tool poses can an arm reach: a precomputed map over the table and a fast batch query.

:class:`ReachabilityMap` covers, per arm and its tool, a grid of TCP positions over the table (grown by
``planning.reachability.margin``, at the heights ``z_levels``) times approach directions (straight down
and tilted by ``tilts_deg`` at ``azimuths`` azimuths) times, for a gripper, ``yaw_bins`` yaws over
180 deg (a grasp flipped by 180 deg is the same grasp; a suction cup is free about its normal). A cell
is reachable when batched damped least squares (:mod:`planning.arm_chain`) from the nearest seed-library
configurations converges to a configuration clear of the body, the other arm at home, the table and the
bins. The map is cached on disk per robot model and config (:mod:`planning.cache`) and answers
:meth:`Reachability.reachable` for thousands of poses in about a millisecond, before exact IK; each
reachable cell also keeps its joint solution, a good IK seed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from executive.config import PgsConfig
from planning.arm_chain import ArmChain
from planning.cache import content_hash, load_or_build_npz, planning_cache_path
from planning.collision_world import CollisionWorld
from planning.ik.seeds import SeedLibrary, home_configuration
from robot.model import RobotModel
from robot.transforms import rot_z
from robot.yumi.description import ARMS, Arm

_VERSION = 1
#: Tolerances a map cell's batched IK must reach [m], [rad] (the map is a filter; exact IK follows).
MAP_TOL_POSITION = 1e-3
MAP_TOL_ROTATION = 1e-2
#: Problems per batched IK call while building (bounds the memory used).
CHUNK = 60000


def approach_directions(tilts_deg, azimuths: int) -> np.ndarray:
    """(D, 3) unit approach vectors (tool z in world): straight down, then each tilt at ``azimuths`` azimuths."""
    out = []
    for tilt in tilts_deg:
        t = np.radians(tilt)
        if t < 1e-9:
            out.append([0.0, 0.0, -1.0])
            continue
        for k in range(azimuths):
            a = 2 * np.pi * k / azimuths
            out.append([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), -np.cos(t)])
    return np.array(out)


def direction_frames(directions: np.ndarray) -> np.ndarray:
    """(D, 3, 3) tool rotations at yaw 0 per direction: the top-down frame (rpy [pi, 0, 0]) turned by the
    smallest rotation that takes straight down onto the direction."""
    R0 = np.diag([1.0, -1.0, -1.0])  # rpy [pi, 0, 0]: z straight down
    down = np.array([0.0, 0.0, -1.0])
    out = []
    for d in directions:
        axis = np.cross(down, d)
        s, c = np.linalg.norm(axis), float(down @ d)
        if s < 1e-12:
            R = np.eye(3)
        else:
            k = axis / s
            K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            R = np.eye(3) + s * K + (1 - c) * K @ K
        out.append(R @ R0)
    return np.array(out)


@dataclass(frozen=True)
class MapGrid:
    """The cells of a map: positions (x, y, z levels) x directions x yaws."""

    xs: np.ndarray = field(repr=False)
    ys: np.ndarray = field(repr=False)
    zs: np.ndarray = field(repr=False)
    directions: np.ndarray = field(repr=False)
    yaws: np.ndarray = field(repr=False)  # [rad], one 0 for a suction tool

    @property
    def shape(self) -> tuple[int, ...]:
        return (len(self.xs), len(self.ys), len(self.zs), len(self.directions), len(self.yaws))

    @classmethod
    def from_config(cls, cfg: PgsConfig, tool_kind: str) -> "MapGrid":
        r = cfg.planning.reachability
        (x0, x1), (y0, y1) = cfg.world.table.x_range, cfg.world.table.y_range
        xs = np.arange(x0 - r.margin, x1 + r.margin + 1e-9, r.step)
        ys = np.arange(y0 - r.margin, y1 + r.margin + 1e-9, r.step)
        yaws = np.pi * np.arange(r.yaw_bins) / r.yaw_bins if tool_kind == "gripper" else np.zeros(1)
        return cls(xs, ys, np.array(sorted(r.z_levels)), approach_directions(r.tilts_deg, r.azimuths), yaws)

    def poses(self) -> np.ndarray:
        """(cells, 4, 4) tool poses of every cell in C order of :attr:`shape`."""
        frames = direction_frames(self.directions)
        R = np.einsum("dij,yjk->dyik", frames, np.array([rot_z(y) for y in self.yaws]))
        X, Y, Z = np.meshgrid(self.xs, self.ys, self.zs, indexing="ij")
        P = np.stack([X, Y, Z], -1).reshape(-1, 3)
        n_rot = R.shape[0] * R.shape[1]
        T = np.zeros((len(P), n_rot, 4, 4))
        T[:, :, :3, :3] = R.reshape(1, n_rot, 3, 3)
        T[:, :, :3, 3] = P[:, None, :]
        T[:, :, 3, 3] = 1.0
        return T.reshape(-1, 4, 4)


class ReachabilityMap:
    """The map of one arm and its tool (see the module docstring)."""

    def __init__(self, arm: Arm, tool_kind: str, grid: MapGrid, reachable: np.ndarray, seeds: np.ndarray, build_s: float = 0.0):
        self.arm, self.tool_kind, self.grid = arm, tool_kind, grid
        self.reachable_cells = np.asarray(reachable, bool).reshape(grid.shape)
        self.seeds = np.asarray(seeds, np.float32).reshape(*grid.shape, 7)
        self.build_s = build_s
        self._frames = direction_frames(grid.directions)
        step = np.diff(grid.xs[:2]) if len(grid.xs) > 1 else np.array([1.0])
        self._step = float(step[0])

    @property
    def fraction(self) -> float:
        return float(self.reachable_cells.mean())

    def cells(self, T_world_tcp: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
        """For N poses: inside the map (N,) and the nearest cell's indices (5 arrays)."""
        T = np.asarray(T_world_tcp, float).reshape(-1, 4, 4)
        g = self.grid
        p = T[:, :3, 3]
        ix = np.rint((p[:, 0] - g.xs[0]) / self._step).astype(int)
        iy = np.rint((p[:, 1] - g.ys[0]) / self._step).astype(int)
        iz = np.abs(p[:, 2][:, None] - g.zs[None, :]).argmin(axis=1)
        half_z = np.max(np.diff(g.zs)) / 2 if len(g.zs) > 1 else self._step / 2
        inside = (ix >= 0) & (ix < len(g.xs)) & (iy >= 0) & (iy < len(g.ys)) & (np.abs(p[:, 2] - g.zs[iz]) <= half_z + 1e-9)
        z_axis = T[:, :3, 2]
        idir = (z_axis @ g.directions.T).argmax(axis=1)
        if len(g.yaws) > 1:
            F = self._frames[idir]  # yaw-0 frames of the chosen directions
            x_axis = T[:, :3, 0]
            yaw = np.arctan2(np.einsum("ni,ni->n", x_axis, F[:, :, 1]), np.einsum("ni,ni->n", x_axis, F[:, :, 0]))
            width = np.pi / len(g.yaws)
            iyaw = np.rint(np.mod(yaw, np.pi) / width).astype(int) % len(g.yaws)
        else:
            iyaw = np.zeros(len(T), int)
        clip = (np.clip(ix, 0, len(g.xs) - 1), np.clip(iy, 0, len(g.ys) - 1), iz, idir, iyaw)
        return inside, clip

    def query(self, T_world_tcp: np.ndarray) -> np.ndarray:
        """(N,) bool: a pose is reachable when its nearest cell in x, y, approach direction and yaw is
        reachable at either of the two TCP heights around it (the height grid is coarse, and reach
        changes fast with height near the table): the map errs toward reachable, exact IK decides
        (False outside the map). Below the lowest height only the lowest counts: near the edge of
        reach the arm reaches farther the higher the tool, so the next height up would take a push
        stroke on the table for reachable where IK finds it 4-9 cm short."""
        T = np.asarray(T_world_tcp, float).reshape(-1, 4, 4)
        inside, (ix, iy, iz, idir, iyaw) = self.cells(T)
        zs = self.grid.zs
        above = np.searchsorted(zs, T[:, 2, 3])  # the first height at or above the pose's
        z1 = np.clip(above, 0, len(zs) - 1)
        z0 = np.clip(above - 1, 0, len(zs) - 1)
        out = self.reachable_cells[ix, iy, z0, idir, iyaw] | self.reachable_cells[ix, iy, z1, idir, iyaw]
        return inside & out

    def seed(self, T_world_tcp: np.ndarray) -> np.ndarray | None:
        """The joint solution of the pose's cell (an IK seed), None when unreachable or outside."""
        inside, idx = self.cells(T_world_tcp)
        if not (inside[0] and self.reachable_cells[tuple(i[0] for i in idx)]):
            return None
        return self.seeds[tuple(i[0] for i in idx)].astype(float)

    # ------------------------------------------------------------------ building
    @classmethod
    def build(cls, robot: RobotModel, cfg: PgsConfig, arm: Arm, library: SeedLibrary | None = None) -> "ReachabilityMap":
        t0 = time.perf_counter()
        tool_kind = robot.desc.tools[arm].kind
        grid = MapGrid.from_config(cfg, tool_kind)
        T = grid.poses()
        n = len(T)
        library = library or SeedLibrary.load_or_build(robot, cfg, arm)
        chain = ArmChain(robot, arm)
        r = cfg.planning.reachability
        ok = np.zeros(n, bool)
        seeds = np.zeros((n, 7))
        # Cells out of the arm's reach never converge; leave them out from the start.
        todo = np.flatnonzero(np.linalg.norm(T[:, :3, 3] - library.shoulder, axis=1) <= library.reach)
        neighbours = library.nearest_batch(T[todo, :3, 3], T[todo, :3, 2], r.seed_rounds) if len(todo) else np.zeros((0, 1), int)
        checker = CollisionWorld(robot, cfg).checker(arm)
        base = home_configuration(robot, cfg)
        free = tool_kind == "suction"
        for round_ in range(r.seed_rounds):
            left = ~ok[todo]
            cand = todo[left]
            if len(cand) == 0:
                break
            Q0 = library.q[neighbours[left, round_]]
            T_goal = T[cand].copy()
            if tool_kind == "gripper":
                # A grasp flipped by pi is the same grasp: aim for the alternative nearer the seed's tool x.
                x_seed = chain.tcp(Q0)[:, :3, 0]
                flip = np.einsum("ni,ni->n", x_seed, T_goal[:, :3, 0]) < 0
                T_goal[flip, :3, :2] *= -1.0
            for a in range(0, len(cand), CHUNK):
                sl = slice(a, a + CHUNK)
                res = chain.solve(T_goal[sl], Q0[sl], free_yaw=free, iterations=r.iterations,
                                  tol_position=MAP_TOL_POSITION, tol_rotation=MAP_TOL_ROTATION)
                for j in np.flatnonzero(res.converged):
                    if checker.arm_state_valid(base, res.q[j]):
                        cell = cand[a + j]
                        ok[cell] = True
                        seeds[cell] = res.q[j]
        return cls(arm, tool_kind, grid, ok, seeds, time.perf_counter() - t0)

    @classmethod
    def load_or_build(cls, robot: RobotModel, cfg: PgsConfig, arm: Arm) -> "ReachabilityMap":
        """The cached map for this robot model and config (built and cached on a miss)."""
        tool_kind = robot.desc.tools[arm].kind
        key = content_hash(robot.digest, arm, tool_kind, cfg.planning.reachability, cfg.world.table, cfg.world.dropoff,
                           cfg.robot.home, cfg.planning.collision.padding, cfg.planning.collision.sample_pairs, _VERSION)
        path = planning_cache_path(f"reach_{arm}_{tool_kind}_{key}.npz")
        built: dict = {}

        def build() -> dict[str, np.ndarray]:
            m = cls.build(robot, cfg, arm)
            built["map"] = m
            return {"reachable": np.packbits(m.reachable_cells.reshape(-1)), "seeds": m.seeds.reshape(-1, 7),
                    "build_s": np.array(m.build_s)}

        a = load_or_build_npz(path, build, f"the {arm} arm's reachability map")
        if "map" in built:
            return built["map"]
        grid = MapGrid.from_config(cfg, tool_kind)
        n = int(np.prod(grid.shape))
        reachable = np.unpackbits(a["reachable"])[:n].astype(bool)
        return cls(arm, tool_kind, grid, reachable, a["seeds"], float(a["build_s"]))


class Reachability:
    """Both arms' maps: ``reachable(arm, T_world_tcp)`` -> (N,) bool, the callable push generation takes."""

    def __init__(self, maps: dict[str, ReachabilityMap]):
        self.maps = maps

    @classmethod
    def load_or_build(cls, robot: RobotModel, cfg: PgsConfig) -> "Reachability":
        return cls({arm: ReachabilityMap.load_or_build(robot, cfg, arm) for arm in ARMS})

    def reachable(self, arm: str, T_world_tcp: np.ndarray) -> np.ndarray:
        if arm not in self.maps:
            raise ValueError(f"unknown arm {arm!r} (valid: {', '.join(self.maps)})")
        return self.maps[arm].query(T_world_tcp)

    __call__ = reachable


_DEFAULT: dict[PgsConfig, Reachability] = {}


def reachable(arm: str, T_world_tcp: np.ndarray, cfg: PgsConfig | None = None) -> np.ndarray:
    """(N,) bool: which of the N tool poses (N, 4, 4) ``arm`` can reach, from the cached maps of ``cfg``
    (default: the shipped config). The callable push generation takes."""
    from executive.config import load_config
    from robot.world import description_from_config

    cfg = cfg or load_config()
    if cfg not in _DEFAULT:
        _DEFAULT[cfg] = Reachability.load_or_build(RobotModel(description_from_config(cfg)), cfg)
    return _DEFAULT[cfg].reachable(arm, np.asarray(T_world_tcp, float).reshape(-1, 4, 4))
