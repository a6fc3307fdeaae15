"""One motion of one arm: a printable :class:`PlanRequest` in, a :class:`PlanResult` value out.

``plan(request)`` runs the motion pipeline:

1. **ik**: the tool target (tool-aware alternatives: a grasp may flip, a suction pose is free about its
   normal) is solved collision-free in the perceived world; with ``approach > 0`` the straight approach
   line from the pre-pose (``approach`` metres back along the tool z) is solved backwards from the goal
   so it is continuous, and each alternative is tried before the stage fails.
2. **plan**: a collision-free joint path from the start to the (pre-)pose (direct segment or OMPL);
   the approach line's last ``allow_distance`` may touch the target's neighbourhood.
3. **timing**: TOPPRA (or Ruckig) time-parameterizes the whole path, samples it at the control rate,
   checks every limit, and the samples are checked for collision once more (corners were rounded).

A held object (:class:`~planning.collision_world.AttachedObject`) moves with the tool; the scene is a
world-frame point cloud (never the simulator's ground truth). Expected failures are results
(``status``, ``stage``, ``reason``), never exceptions.
"""

from __future__ import annotations

import enum
import hashlib
import time
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from executive.config import PgsConfig
from planning.cartesian import check_line, first_blocked, tool_line
from planning.collision_world import AllowedRegion, ArmChecker, AttachedObject, CollisionWorld, UprightChecker, ZonedChecker
from planning.ik import RestartingIK, make_ik_solver
from planning.ik.result import IKResult, IKStatus
from planning.ik.seeds import SeedLibrary
from planning.ik.targets import Symmetry, ToolTarget, as_target, nearest_yaw, tool_symmetry
from planning.ompl_planner import JointPlanner, PathStatus
from planning.retime import make_retimer
from planning.retime.blended_path import reduce_waypoints
from planning.trajectory import Trajectory
from robot.model import RobotModel
from robot.transforms import T_to_pose, rot_z
from robot.yumi.description import ARMS, Arm

#: Waypoints of a tool line are thinned to this fraction of ``planning.timing.max_deviation``.
REDUCE_FRACTION = 0.25
#: Extra yaws [rad] tried for a suction target (free about its normal) after the nearest one.
SUCTION_YAW_OFFSETS = (np.pi / 2, -np.pi / 2, np.pi)


class PlanStatus(enum.Enum):
    SUCCESS = "success"
    BAD_REQUEST = "bad_request"  # the request itself is inconsistent (e.g. start outside joint limits)
    START_IN_COLLISION = "start_in_collision"
    OUT_OF_REACH = "out_of_reach"
    NO_IK = "no_ik"  # no collision-free IK solution within the budget
    IK_IN_COLLISION = "ik_in_collision"  # IK converged, but every solution collides
    LINE_FAILED = "line_failed"  # the approach / stroke line cannot be followed collision-free
    NO_PATH = "no_path"
    TIMING_FAILED = "timing_failed"


#: collision worlds kept (each holds one cloud's octree)
WORLD_CACHE_SIZE = 3


@dataclass(frozen=True)
class PlanRequest:
    """What to plan: one arm from ``q_start`` to a tool pose, a joint goal, or along a tool stroke.

    Exactly one of ``target`` (a :class:`ToolTarget` or 4x4 ``T_world_tcp``), ``q_goal`` (7 arm joints
    [rad]) and ``stroke`` (world TCP displacement (3,) [m], orientation kept: lifts, pushes) is set.

    Attributes:
        arm: ``left`` or ``right``.
        q_start: full robot configuration [rad] (Pinocchio order); the other arm is an obstacle there.
        approach: [m] pre-pose offset back along the tool z; the last ``approach`` metres are a straight line.
        cloud: (N, 3) world points of the perceived scene [m]; None: the empty table.
        exclude: (N,) bool, cloud points to ignore (e.g. the held object's own points).
        attached: a held object moving with ``arm``'s tool.
        allow: the region the tool may touch (default: the target's neighbourhood near the end of an
            approach, the start's neighbourhood at the start of a stroke).
        retimer: ``toppra`` | ``ruckig`` (default from the config).
        speed: fraction (0, 1] of the arm's velocity, acceleration and jerk limits (lower while
            carrying an object, so the grip holds through the accelerations).
        velocity: fraction (0, 1] of the velocity limits alone, in place of ``speed`` for them; None:
            ``speed`` (a carry may cruise faster than it may accelerate).
        seed: randomness of IK restarts and the planner; the same seed gives the same plan.
        max_tilt_rad: a path constraint: the tool z axis stays within this angle [rad] of straight
            down all along a joint path (carrying a held object); None: no constraint.
        max_iterations: the joint planner's iteration budget for this request (None:
            ``planning.planner.max_iterations``): a smaller one where a cheaper fallback follows a
            failure, so that a hopeless query gives up early.
    """

    arm: Arm
    q_start: np.ndarray = field(repr=False)
    target: ToolTarget | np.ndarray | None = None
    q_goal: np.ndarray | None = field(default=None, repr=False)
    stroke: np.ndarray | None = field(default=None, repr=False)
    approach: float = 0.0
    cloud: np.ndarray | None = field(default=None, repr=False)
    exclude: np.ndarray | None = field(default=None, repr=False)
    attached: AttachedObject | None = None
    allow: AllowedRegion | None = None
    retimer: str | None = None
    speed: float = 1.0
    velocity: float | None = None
    seed: int = 0
    max_tilt_rad: float | None = None
    max_iterations: int | None = None

    def __repr__(self) -> str:
        parts = [f"arm={self.arm}"]
        if self.target is not None:
            if isinstance(self.target, ToolTarget):
                parts.append(f"target={T_to_pose(self.target.T_world_tcp)} ({self.target.symmetry.value})")
            else:
                parts.append(f"target={T_to_pose(np.asarray(self.target, float))} (tool symmetry)")
        if self.q_goal is not None:
            parts.append(f"q_goal={np.round(np.asarray(self.q_goal, float), 3).tolist()}")
        if self.stroke is not None:
            parts.append(f"stroke={np.round(np.asarray(self.stroke, float), 3).tolist()}")
        if self.approach:
            parts.append(f"approach={self.approach:.3f} m")
        parts.append(f"cloud={0 if self.cloud is None else len(self.cloud)} points")
        if self.attached is not None:
            parts.append(f"attached={self.attached.half_extents}")
        if self.allow is not None:
            parts.append(repr(self.allow))
        if self.retimer:
            parts.append(f"retimer={self.retimer}")
        if self.speed != 1.0:
            parts.append(f"speed={self.speed:g}")
        if self.velocity is not None:
            parts.append(f"velocity={self.velocity:g}")
        parts.append(f"seed={self.seed}")
        if self.max_tilt_rad is not None:
            parts.append(f"max_tilt={np.degrees(self.max_tilt_rad):.0f} deg")
        return f"PlanRequest({', '.join(parts)})"

    def problems(self, robot: RobotModel) -> list[str]:
        """What is wrong with the request (empty when it can be planned)."""
        out = []
        if self.arm not in ARMS:
            out.append(f"arm {self.arm!r} is not one of {', '.join(ARMS)}")
            return out
        goals = sum(x is not None for x in (self.target, self.q_goal, self.stroke))
        if goals != 1:
            out.append(f"exactly one of target, q_goal, stroke must be given (got {goals})")
        q = np.asarray(self.q_start, float)
        if q.shape != (robot.nq,):
            out.append(f"q_start needs {robot.nq} values (full configuration), got {q.shape}")
        elif not robot.within_limits(robot.arm_q(q, self.arm), self.arm, tol=1e-6):
            out.append("q_start is outside the arm's joint limits")
        if self.q_goal is not None:
            qg = np.asarray(self.q_goal, float)
            if qg.shape != (7,):
                out.append(f"q_goal needs 7 arm joints, got {qg.shape}")
            elif not robot.within_limits(qg, self.arm, tol=1e-6):
                out.append("q_goal is outside the arm's joint limits")
        if self.approach < 0:
            out.append(f"approach must be >= 0 m, got {self.approach}")
        if not 0.0 < self.speed <= 1.0:
            out.append(f"speed must be in (0, 1], got {self.speed}")
        if self.velocity is not None and not 0.0 < self.velocity <= 1.0:
            out.append(f"velocity must be in (0, 1], got {self.velocity}")
        if self.cloud is not None and np.asarray(self.cloud).ndim != 2:
            out.append("cloud must be an N x 3 array")
        if self.max_tilt_rad is not None and not 0.0 < self.max_tilt_rad <= np.pi:
            out.append(f"max_tilt_rad must be in (0, pi], got {self.max_tilt_rad}")
        return out


@dataclass(frozen=True)
class PlanResult:
    """The outcome of :func:`plan`.

    ``stage`` is where it failed (``ik``, ``plan`` or ``timing``; empty on success); ``path`` the
    joint waypoints (M x 7) that were timed; ``q_goal`` the arm joints at the goal; ``T_world_tcp``
    the tool pose reached (the alternative used); ``timings_ms`` the time per stage [ms].
    """

    status: PlanStatus
    stage: str = ""
    reason: str = ""
    trajectory: Trajectory | None = field(default=None, repr=False)
    path: np.ndarray | None = field(default=None, repr=False)
    q_goal: np.ndarray | None = field(default=None, repr=False)
    T_world_tcp: np.ndarray | None = field(default=None, repr=False)
    ik: IKResult | None = field(default=None, repr=False)
    timings_ms: dict = field(default_factory=dict)
    optimal_duration: float = 0.0  # [s] the timing's continuous duration before sampling
    line_followed: float = 0.0  # [m] a stroke that failed: how far from its start the arm can follow it, free

    @property
    def success(self) -> bool:
        return self.status is PlanStatus.SUCCESS


def _fail(status: PlanStatus, stage: str, reason: str, timings: dict, **kw) -> PlanResult:
    return PlanResult(status, stage, reason, timings_ms=timings, **kw)


def _cloud_key(cloud, q_capture, exclude) -> str:
    h = hashlib.sha1()
    for a in (cloud, q_capture, exclude):
        if a is None:
            h.update(b"-")
        else:
            arr = np.ascontiguousarray(a)
            h.update(str(arr.shape).encode())
            h.update(arr.tobytes())
    return h.hexdigest()


class MotionPlanner:
    """Plans :class:`PlanRequest` s for the robot of ``cfg``; keeps IK solvers, seed libraries and the last
    collision world (rebuilt only when the cloud changes)."""

    def __init__(self, cfg: PgsConfig, robot: RobotModel | None = None):
        from robot.world import description_from_config

        self.cfg = cfg
        self.robot = robot or RobotModel(description_from_config(cfg))
        self._ik: dict[str, RestartingIK] = {}
        self._worlds: dict[str, CollisionWorld] = {}  # the latest few, newest last
        self._data = self.robot.model.createData()
        self._retimers: dict[tuple[str, str], object] = {}

    # ------------------------------------------------------------------ parts
    def ik_solver(self, arm: Arm) -> RestartingIK:
        if arm not in self._ik:
            self._ik[arm] = make_ik_solver(self.cfg, self.robot, arm, is_valid=None,
                                           library=SeedLibrary.load_or_build(self.robot, self.cfg, arm))
        return self._ik[arm]

    def retimer(self, arm: Arm, name: str | None = None, speed: float = 1.0, velocity: float | None = None):
        """The retimer ``name`` (default from the config) for ``arm`` at ``speed`` x the limits, the
        velocity limits at ``velocity`` x when given (kept)."""
        key = (arm, name or self.cfg.planning.timing.retimer, float(speed), float(speed if velocity is None else velocity))
        if key not in self._retimers:
            self._retimers[key] = make_retimer(self.cfg, self.robot, arm, key[1], speed=key[2], velocity=key[3])
        return self._retimers[key]

    def world(self, cloud: np.ndarray | None, q_capture: np.ndarray | None = None, exclude: np.ndarray | None = None) -> CollisionWorld:
        """The collision world of a cloud (the latest :data:`WORLD_CACHE_SIZE` are kept: a selection
        alternates between the scene and the empty table)."""
        # Without a cloud neither the capture pose nor the exclusions change the world: one empty world.
        key = _cloud_key(cloud, q_capture, exclude) if cloud is not None else "empty"
        world = self._worlds.pop(key, None)
        if world is None:
            world = CollisionWorld(self.robot, self.cfg, cloud, q_capture=q_capture, exclude=exclude)
            while len(self._worlds) >= WORLD_CACHE_SIZE:
                self._worlds.pop(next(iter(self._worlds)))
        self._worlds[key] = world
        return world

    # ------------------------------------------------------------------ the pipeline
    def plan(self, request: PlanRequest) -> PlanResult:
        """Run the pipeline (see the module docstring); never raises for an expected failure."""
        timings: dict[str, float] = {}
        problems = request.problems(self.robot)
        if problems:
            return _fail(PlanStatus.BAD_REQUEST, "plan", "; ".join(problems), timings)
        self.ik_solver(request.arm)  # built once (seed library, PlaCo model): not part of a plan's time
        t0 = time.perf_counter()
        cfg, robot, arm = self.cfg, self.robot, request.arm
        q_start = np.array(request.q_start, dtype=float)
        world = self.world(request.cloud, q_start, request.exclude)
        transit = world.checker(arm, attached=request.attached)
        if request.max_tilt_rad is not None:
            transit = UprightChecker(transit, request.max_tilt_rad)
        timings["world"] = (time.perf_counter() - t0) * 1000.0
        if not transit.is_valid(q_start) and request.stroke is None:
            hits = ", ".join(f"{a}-{b}" for a, b in transit.collisions(q_start)[:3])
            return _fail(PlanStatus.START_IN_COLLISION, "plan", f"start configuration in collision ({hits})", timings)

        ik = self.ik_solver(arm)
        rng = np.random.default_rng(request.seed)
        t_ik = time.perf_counter()
        line_waypoints = None
        ik_result = None
        T_reached = None
        if request.target is not None:
            target = as_target(request.target, tool_symmetry(robot.desc.tools[arm].kind))
            out = self._solve_target(request, target, world, transit, ik, q_start, rng)
            if isinstance(out, PlanResult):
                timings["ik"] = (time.perf_counter() - t_ik) * 1000.0
                return replace(out, timings_ms={**timings, **out.timings_ms})
            ik_result, q_goal, line_waypoints, T_reached = out
            q_pre = line_waypoints[0] if line_waypoints is not None else q_goal
        elif request.q_goal is not None:
            q_goal = np.asarray(request.q_goal, float)
            q_pre = q_goal
        else:
            out = self._solve_stroke(request, world, transit, ik, q_start)
            if isinstance(out, PlanResult):
                timings["ik"] = (time.perf_counter() - t_ik) * 1000.0
                return replace(out, timings_ms={**timings, **out.timings_ms})
            line_waypoints, T_reached = out
            q_goal = line_waypoints[-1]
            q_pre = q_start[robot.q_indices(arm)]
        timings["ik"] = (time.perf_counter() - t_ik) * 1000.0

        # ---- plan: start -> (pre-)pose
        t_plan = time.perf_counter()
        q_arm0 = q_start[robot.q_indices(arm)]
        if request.stroke is not None:
            waypoints = line_waypoints
        else:
            checker = transit
            if request.target is not None:
                # The goal may touch the target: near it the target's neighbourhood is allowed.
                near = self._near_checker(request, world, transit, T_reached[:3, 3])
                if near is not transit:
                    checker = ZonedChecker(transit, near, T_reached[:3, 3], cfg.planning.collision.allow_distance)
            path = JointPlanner(checker, cfg.planning.planner).plan(q_start, q_arm0, q_pre, seed=request.seed,
                                                                     max_iterations=request.max_iterations)
            if not path.success:
                timings["plan"] = (time.perf_counter() - t_plan) * 1000.0
                status = PlanStatus.START_IN_COLLISION if path.status is PathStatus.START_INVALID else PlanStatus.NO_PATH
                return _fail(status, "plan", path.reason, timings, q_goal=q_goal, ik=ik_result, T_world_tcp=T_reached)
            waypoints = path.waypoints
            if line_waypoints is not None:
                waypoints = np.vstack([waypoints, line_waypoints[1:]])
        timings["plan"] = (time.perf_counter() - t_plan) * 1000.0

        # ---- timing
        t_time = time.perf_counter()
        result = self._time(request, waypoints, world, transit, q_start, T_reached)
        timings["timing"] = (time.perf_counter() - t_time) * 1000.0
        timings["total"] = (time.perf_counter() - t0) * 1000.0
        if isinstance(result, str):
            return _fail(PlanStatus.TIMING_FAILED, "timing", result, timings, path=waypoints, q_goal=q_goal, ik=ik_result,
                         T_world_tcp=T_reached)
        traj, optimal = result
        traj = replace(traj, planning_ms={k: round(v, 3) for k, v in timings.items()})
        return PlanResult(PlanStatus.SUCCESS, "", "", traj, waypoints, q_goal, T_reached, ik_result, timings, optimal)

    # ------------------------------------------------------------------ stages
    def _near_checker(self, request: PlanRequest, world: CollisionWorld, transit: ArmChecker, center: np.ndarray) -> ArmChecker:
        allow = request.allow or AllowedRegion(np.asarray(center, float), self.cfg.planning.collision.allow_radius)
        if world.octree is None or allow.radius <= 0.0:
            return transit
        return world.checker(request.arm, allow=allow, attached=request.attached)

    def _alternatives(self, target: ToolTarget, R_start: np.ndarray) -> list[np.ndarray]:
        """Exact tool poses to try, nearest to the current tool rotation first."""
        goals = target.goals(R_start)
        if target.symmetry is Symmetry.FREE:
            R0 = nearest_yaw(target.T_world_tcp[:3, :3], R_start)
            out = []
            for off in (0.0, *SUCTION_YAW_OFFSETS):
                T = np.array(target.T_world_tcp, dtype=float)
                T[:3, :3] = R0 @ rot_z(off)
                out.append(T)
            return out
        return [np.asarray(g.T_world_tcp, float) for g in goals]

    def _solve_target(self, request, target: ToolTarget, world, transit, ik, q_start, rng):
        cfg, arm = self.cfg, request.arm
        near = self._near_checker(request, world, transit, target.position)
        budget = cfg.planning.ik.time_budget_ms / 1000.0
        deadline = time.perf_counter() + budget * 4
        R_start = ik.tcp_pose(q_start[ik.idx_q], q_start)[:3, :3]
        reasons = []
        first: IKResult | None = None
        statuses = []
        for T_alt in self._alternatives(target, R_start):
            left = deadline - time.perf_counter()
            if left <= 0:
                break
            res = ik.solve(ToolTarget(T_alt, Symmetry.NONE), q_start, rng=rng, time_budget_s=min(budget, left), is_valid=near.is_valid)
            first = first or res
            statuses.append(res.status)
            if res.status is IKStatus.OUT_OF_REACH:
                return _fail(PlanStatus.OUT_OF_REACH, "ik", res.reason, {}, ik=res)
            if not res.success:
                reasons.append(res.reason)
                continue
            if request.approach <= 0:
                return res, res.q, None, res.T_world_tcp
            q_goal_full = q_start.copy()
            q_goal_full[ik.idx_q] = res.q
            T_pre = np.array(res.T_world_tcp, dtype=float)
            T_pre[:3, 3] -= request.approach * T_pre[:3, 2]
            c = cfg.planning.cartesian
            line = tool_line(ik, q_goal_full, T_pre, c.step, c.max_joint_step)
            if not line.success:
                reasons.append(f"approach: {line.reason}")
                continue
            W = line.waypoints[::-1]  # pre-pose -> goal
            dist = line.length - line.distances[::-1]  # distance from the pre-pose
            keep = reduce_waypoints(W, REDUCE_FRACTION * cfg.planning.timing.max_deviation, return_index=True)
            W, dist = W[keep], dist[keep]  # the polyline that is checked is the one that is timed
            near_from = line.length - cfg.planning.collision.allow_distance
            why = check_line(q_start, W, dist, lambda d: near if d >= near_from else transit, cfg.planning.planner.resolution)
            if why:
                reasons.append(f"approach: {why}")
                continue
            return res, res.q, W, res.T_world_tcp
        if statuses and all(s is IKStatus.COLLISION for s in statuses):
            return _fail(PlanStatus.IK_IN_COLLISION, "ik", "; ".join(reasons[:2]), {}, ik=first)
        status = PlanStatus.LINE_FAILED if any("approach" in r for r in reasons) else PlanStatus.NO_IK
        return _fail(status, "ik", "; ".join(dict.fromkeys(reasons)) or "IK budget spent", {}, ik=first)

    def _solve_stroke(self, request, world, transit, ik, q_start):
        cfg = self.cfg
        T0 = ik.tcp_pose(q_start[ik.idx_q], q_start)
        T1 = T0.copy()
        T1[:3, 3] += np.asarray(request.stroke, float)
        c = cfg.planning.cartesian
        line = tool_line(ik, q_start, T1, c.step, c.max_joint_step)
        if not line.success:
            return _fail(PlanStatus.LINE_FAILED, "ik", f"stroke: {line.reason}", {}, line_followed=line.followed)
        keep = reduce_waypoints(line.waypoints, REDUCE_FRACTION * cfg.planning.timing.max_deviation, return_index=True)
        W, dist = line.waypoints[keep], line.distances[keep]
        near = self._near_checker(request, world, transit, T0[:3, 3])
        if request.allow is not None:
            checker_at = lambda d: near  # noqa: E731 (a push: its band is allowed all along)
        else:
            until = cfg.planning.collision.allow_distance
            checker_at = lambda d: near if d <= until else transit  # noqa: E731 (a lift: departure allowed)
        k, why = first_blocked(q_start, W, dist, checker_at, cfg.planning.planner.resolution)
        if why:  # the arm joints at the line's end (on the start's branch) are a goal for a free path
            followed = float(dist[k - 1]) if k > 0 else 0.0
            return _fail(PlanStatus.LINE_FAILED, "plan", f"stroke: {why}", {}, q_goal=W[-1].copy(), T_world_tcp=T1,
                         line_followed=followed)
        return W, T1

    def _time(self, request, waypoints, world, transit, q_start, T_goal):
        """(trajectory, duration) or the reason timing failed; the samples are checked for collision."""
        cfg, robot, arm = self.cfg, self.robot, request.arm
        retimer = self.retimer(arm, request.retimer, request.speed, request.velocity)
        res = retimer.retime(waypoints)
        if not res.success:
            return res.reason
        traj = res.trajectory
        bad = self._trajectory_collision(request, traj, res.off_polyline, world, transit, q_start, T_goal)
        if bad and retimer.name == "toppra":
            # Rounded corners touched something: time the exact polyline through rest instead.
            res = self.retimer(arm, "ruckig", request.speed, request.velocity).retime(waypoints)
            if not res.success:
                return res.reason
            traj = res.trajectory
            bad = self._trajectory_collision(request, traj, res.off_polyline, world, transit, q_start, T_goal)
        if bad:
            return bad
        return traj, res.duration_planned

    def _trajectory_collision(self, request, traj: Trajectory, off_polyline, world, transit, q_start, T_goal) -> str:
        """'' when the trajectory's samples off the checked polyline (``off_polyline``; None: all of them),
        thinned to the planner's resolution, are collision-free."""
        cfg, robot, arm = self.cfg, self.robot, request.arm
        q = traj.q
        candidates = np.arange(len(q)) if off_polyline is None else np.flatnonzero(off_polyline)
        if len(candidates) == 0:
            return ""
        step = float(np.max(np.abs(np.diff(q, axis=0)))) if len(q) > 1 else 0.0
        every = max(1, int(cfg.planning.planner.resolution / max(step, 1e-12)))
        picks = candidates[::every]
        if picks[-1] != candidates[-1]:
            picks = np.append(picks, candidates[-1])
        near = zone = None
        everywhere = False
        if request.stroke is not None:
            zone = robot.fk(q_start, robot.tcp_frame(arm))[:3, 3]
            near = self._near_checker(request, world, transit, zone)
            everywhere = request.allow is not None
        elif request.target is not None and T_goal is not None:
            zone = T_goal[:3, 3]
            near = self._near_checker(request, world, transit, zone)
        radius = cfg.planning.collision.allow_distance + 1e-9
        base = np.array(q_start, dtype=float)
        idx = robot.q_indices(arm)
        model, data = robot.model, self._data
        fid = robot.frame_id(robot.tcp_frame(arm))
        for i in picks:
            base[idx] = q[i]
            checker = transit
            if near is not None and near is not transit:
                if everywhere:
                    checker = near
                else:
                    pin.forwardKinematics(model, data, base)
                    p = pin.updateFramePlacement(model, data, fid).translation
                    if float(np.linalg.norm(p - zone)) <= radius:
                        checker = near
            if not checker.is_valid(base):
                return f"timed trajectory in collision at t = {traj.t[i]:.3f} s"
        return ""


_PLANNERS: dict[PgsConfig, MotionPlanner] = {}


def plan(request: PlanRequest, cfg: PgsConfig | None = None) -> PlanResult:
    """Plan ``request`` with a :class:`MotionPlanner` for ``cfg`` (default: the shipped config), kept between calls."""
    from executive.config import load_config

    cfg = cfg or load_config()
    if cfg not in _PLANNERS:
        _PLANNERS[cfg] = MotionPlanner(cfg)
    return _PLANNERS[cfg].plan(request)
