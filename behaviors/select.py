"""Choosing what to do: SelectPrehensile (grasp or suction, which arm), SelectPush, GiveUp.

SelectPrehensile ranks the method's prehensile proposals by score, keeps those the arm carrying that
tool can reach (the reachability map first, then exact IK and a collision-free plan for the best few:
the next candidate, the other arm or tool are tried in that order), and hands the first one that
plans on to the Pick sequence. When none plans, the object it wanted is recorded for SelectPush, which
takes a push proposal for that object (at most ``mission.max_pushes_per_object`` per object); when no
push serves, GiveUp gives the object up.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace

import numpy as np
from py_trees.common import Status

from behaviors.base import JobLeaf, MissionLeaf
from perception.push_proposals import MIN_PUSH_RAISE, push_tool, raised_push_height
from perception.tool_geometry import suction_geometry
from planning.collision_world import AllowedRegion, AttachedObject
from planning.motion import PlanRequest, PlanStatus
from planning.trajectory import Trajectory
from robot.transforms import T_inv, make_T, rot_z

#: [m] smallest half extent of a held object's collision box
MIN_HALF_EXTENT = 0.004
#: [m] around a pose exact IK could not reach, the reachability map is not trusted (for pushes)
FAILED_REACH_RADIUS = 0.03
#: [m] a lid over the bin a tool is leaving lies this much farther than the collision padding below the
#: arm's lowest point, as cloud points this far apart [m]
BIN_LID_GAP = 0.003
BIN_LID_SPACING = 0.01


def preopen_width(mission, arm: str, width: float) -> float:
    """[m] how far the fingers open on the way to a grasp ``width`` [m] wide: wider by
    ``mission.gripper_preopen_margin`` (slack for perception error), at most fully open."""
    return min(mission.tools[arm].max_opening, width + mission.cfg.mission.gripper_preopen_margin)


#: the Lift leaf's shortest lift, as a fraction of ``mission.lift_height`` (also what selection checks)
SHORT_LIFT_FRACTION = 0.6
#: [m] A push stroke cut short stops this far before where the arm could no longer follow it.
CUT_MARGIN = 0.005


@dataclass
class PickAction:
    """A planned grasp or suction: ``kind`` grasp|suction by ``arm`` at ``T_world_tcp`` (the pose the
    plan reached), ``width`` [m] (grasp), the instance and tracked object, the approach trajectory."""

    kind: str
    arm: str
    T_world_tcp: np.ndarray
    width: float
    score: float
    instance: int
    tracked: object
    approach: Trajectory
    attached: AttachedObject
    exclude: np.ndarray
    after_push: bool = False
    attempted: bool = False
    logged: bool = False
    failure: tuple[str, str] | None = None
    engaged: str = ""  # the tool sensors' reading after engaging
    lifted: str = ""  # the tool sensors' reading after the lift
    engaged_error_m: float = 0.0  # [m] measured TCP vs the planned pose after the approach
    engaged_vacuum: float = 0.0  # [0, 1] the vacuum sensor after engaging (suction)
    grip_depth_m: float = float("inf")  # [m] (grasp) how far along the approach the pads hold the object (:func:`grip_depth`)


@dataclass
class PushAction:
    """A planned push: three trajectories (down onto the start, the stroke, the retreat)."""

    arm: str
    proposal: object
    instance: int
    tracked: object
    trajectories: list[Trajectory] = field(default_factory=list)


def lowest_point_z(mission, arm: str, q: np.ndarray | None = None) -> float:
    """[m] world height of the lowest point of ``arm``'s collision shapes at the full configuration
    ``q`` (default: where the arm is now)."""
    return mission.shape_set.lowest_z(mission.q_full() if q is None else q, arm)


def over_bin(mission, arm: str, xy: np.ndarray) -> bool:
    """Whether world point ``xy`` [m] lies above ``arm``'s bin (within its walls, seen from above)."""
    d = mission.cfg.world.dropoff
    return bool(np.all(np.abs(np.asarray(xy) - np.asarray(getattr(d, arm), float)) <= 0.5 * np.asarray(d.bin_size[:2], float)))


def tool_over_bin(mission, arm: str) -> bool:
    """Whether ``arm``'s tool is above its bin now."""
    return over_bin(mission, arm, mission.backend.T_world_tcp(arm)[:2, 3])


def bin_lid(mission, arm: str, q: np.ndarray | None = None) -> np.ndarray:
    """Points (n, 3) world [m] of a lid over ``arm``'s bin just under the arm's lowest point, when its
    tool is above the bin (none otherwise). The camera does not see into the bins, and what the arm
    dropped there piles up to just under the tool: a path out of the bin may not go down until it has
    left the bin's footprint. ``q``: the full configuration the arm's next motion starts from (default:
    now)."""
    q = mission.q_full() if q is None else q
    d = mission.cfg.world.dropoff
    if not over_bin(mission, arm, mission.robot.fk(q, mission.robot.tcp_frame(arm))[:2, 3]):
        return np.zeros((0, 3))
    centre = np.asarray(getattr(d, arm), float)
    half = 0.5 * np.asarray(d.bin_size[:2], float)
    # The scene octree's leaf holding a lid point may reach one leaf above it.
    col = mission.cfg.planning.collision
    z = lowest_point_z(mission, arm, q) - col.padding - col.octree_resolution - BIN_LID_GAP
    if z <= d.bin_size[2]:
        return np.zeros((0, 3))
    xs = centre[0] + np.arange(-half[0], half[0] + 1e-9, BIN_LID_SPACING)
    ys = centre[1] + np.arange(-half[1], half[1] + 1e-9, BIN_LID_SPACING)
    X, Y = np.meshgrid(xs, ys)
    return np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])


def bin_pile(mission, bin_arm: str) -> np.ndarray:
    """Points (n, 3) world [m] filling ``bin_arm``'s bin up to the top the objects delivered there may
    reach (:meth:`executive.mission.Mission.pile_top`), ``BIN_LID_SPACING`` apart; none while it is empty.
    The camera does not see into the bins: without this a path over a bin may sweep through its pile."""
    top = mission.pile_top(bin_arm)
    if top <= 0.0:
        return np.zeros((0, 3))
    d = mission.cfg.world.dropoff
    centre = np.asarray(getattr(d, bin_arm), float)
    half = 0.5 * np.asarray(d.bin_size[:2], float) - 0.5 * BIN_LID_SPACING
    xs = centre[0] + np.arange(-half[0], half[0] + 1e-9, BIN_LID_SPACING)
    ys = centre[1] + np.arange(-half[1], half[1] + 1e-9, BIN_LID_SPACING)
    zs = np.arange(top, 0.0, -mission.cfg.planning.collision.octree_resolution)
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])


def with_bin_piles(mission, arm: str, cloud: np.ndarray | None, q: np.ndarray | None = None) -> np.ndarray | None:
    """``cloud`` (None: the empty table) with the piles in the bins (:func:`bin_pile`) that ``arm``'s
    tool is not above at the full configuration ``q`` (default: now): a motion that starts over a bin
    leaves it by its lid (:func:`bin_lid`), not through the pile it is above."""
    if not mission.cfg.mission.bin_piles:
        return cloud
    q = mission.q_full() if q is None else q
    xy = mission.robot.fk(q, mission.robot.tcp_frame(arm))[:2, 3]
    piles = [bin_pile(mission, b) for b in ("left", "right") if not over_bin(mission, b, xy)]
    piles = [p for p in piles if len(p)]
    if not piles:
        return cloud
    return np.vstack(([] if cloud is None else [np.asarray(cloud, float).reshape(-1, 3)]) + piles)


def top_centres(cloud: np.ndarray, segmentation, depth: float = 0.01) -> dict[int, np.ndarray]:
    """Per instance, the centre (x, y) of its top within ``depth`` [m] of its highest point: the
    overhead camera also sees side faces, which pull the plain centroid sideways."""
    out = {}
    for inst in segmentation.instances:
        pts = cloud[segmentation.labels == inst.id]
        if len(pts) == 0:
            out[inst.id] = np.asarray(inst.centroid, float)[:2]
            continue
        top = pts[pts[:, 2] >= pts[:, 2].max() - depth]
        out[inst.id] = 0.5 * (top[:, :2].min(axis=0) + top[:, :2].max(axis=0))
    return out


def top_heights(cloud: np.ndarray, segmentation) -> dict[int, float]:
    """Per instance, the height [m] of its highest points above the table plane (95th percentile)."""
    n, c = np.asarray(segmentation.table_normal, float), float(segmentation.table_offset)
    out = {}
    for inst in segmentation.instances:
        pts = cloud[segmentation.labels == inst.id]
        out[inst.id] = float(np.percentile(pts @ n - c, 95)) if len(pts) else 0.0
    return out


@functools.cache
def _gripper():
    from perception.tool_geometry import gripper_geometry

    return gripper_geometry()


def grip_depth(points: np.ndarray, T_world_tcp: np.ndarray, opening: float, gripper) -> float:
    """[m] how far along the approach the pads of a hand at ``T_world_tcp`` opened to ``opening`` [m]
    hold the object whose cloud ``points`` (world) are given: from the object's nearest point to the
    palm in the closing region (between the pads, ``gripper``: a ``GripperGeometry``) to the
    fingertips; the closing depth when the cloud shows the object above the palm face, inf when it
    shows nothing between the pads."""
    if len(points) == 0:
        return float("inf")
    local = (np.asarray(points, float) - T_world_tcp[:3, 3]) @ T_world_tcp[:3, :3]
    between = (np.abs(local[:, 0]) <= gripper.pad_half_width) & (np.abs(local[:, 1]) <= opening / 2.0) & (local[:, 2] <= gripper.tip_z)
    if not np.any(between):
        return float("inf")
    return float(gripper.tip_z - max(float(local[between, 2].min()), gripper.palm_z))


def held_box(points: np.ndarray, T_world_tcp: np.ndarray, arm: str) -> AttachedObject:
    """The held object's collision box in the TCP frame, from its cloud points (the unseen underside
    is filled down to the table)."""
    if len(points) == 0:
        return AttachedObject(arm, (0.02, 0.02, 0.02), np.eye(4))
    low = points.copy()
    low[:, 2] = 0.0
    p = np.vstack([points, low])
    local = (T_inv(T_world_tcp) @ np.column_stack([p, np.ones(len(p))]).T).T[:, :3]
    lo, hi = local.min(axis=0), local.max(axis=0)
    half = np.maximum((hi - lo) / 2.0, MIN_HALF_EXTENT)
    T = np.eye(4)
    T[:3, 3] = (hi + lo) / 2.0
    return AttachedObject(arm, tuple(float(v) for v in half), T)


class SelectPrehensile(JobLeaf):
    """Rank, filter by reach, plan the best few; SUCCESS with ``mission.action`` set, or FAILURE with
    ``mission.wanted`` set to the object that could not be picked."""

    job_stage = "selection"

    def compute(self):
        m = self.mission
        props, perc = m.proposals, m.perception
        tracked = perc.tracked
        candidates = []  # (rank, reachable, kind, arm, index)
        centroids = top_centres(perc.capture.cloud, perc.segmentation)
        # A cup holds against the moment of the object's weight about it: measure the suction's lever arm
        # from the centroid of all the object's points (a tilted object's top strip is one edge of it).
        mass_centres = {inst.id: np.asarray(inst.centroid, float)[:2] for inst in perc.segmentation.instances}
        tops = top_heights(perc.capture.cloud, perc.segmentation)
        sigma = m.cfg.mission.centre_sigma
        for arm, tool in m.tools.items():
            if not m.method.allows(tool.kind):
                continue
            p = props.grasps if tool.kind == "gripper" else props.suctions
            kind = "grasp" if tool.kind == "gripper" else "suction"
            if len(p) == 0:
                continue
            # A surface the cup never sealed on (no vacuum at all, the cup where it should be) this often
            # is not for suction: grasp it, push it to the gripper, or give it up.
            max_unsealed = m.cfg.mission.max_unsealed_suctions if kind == "suction" else np.inf
            ok_obj = np.array([int(i) in tracked and not tracked[int(i)].given_up and tracked[int(i)].unsealed < max_unsealed
                               and int(i) not in perc.hidden for i in p.instance], dtype=bool)
            reach = m.reach.reachable(arm, p.T_world_tcp) if len(p) else np.zeros(0, bool)
            # Each tool's scores on its own scale: relative to its best proposal this step.
            best = float(np.max(p.score)) if len(p) else 1.0
            for i in np.flatnonzero(ok_obj):
                inst = int(p.instance[i])
                obj = tracked[inst]
                # Wrench resistance: a tool far from the object's centre lets it tip out of the grip.
                centre = (mass_centres if kind == "suction" else centroids).get(inst)
                d = float(np.linalg.norm(p.T_world_tcp[i][:2, 3] - centre[:2])) if centre is not None else 0.0
                rank = float(p.score[i]) / max(best, 1e-9) * float(np.exp(-0.5 * (d / sigma) ** 2))
                # Top of the pile first: what lies on another object comes off before what it pins down.
                rank *= 1.0 + m.cfg.mission.height_preference * tops.get(inst, 0.0) / 0.1
                # An object that slipped or did not seal with this tool before: prefer the other tool.
                rank *= 0.5 ** obj.failed_kinds.get(kind, 0)
                # Both arms at work: the arm whose carry goes on can start only once it is over.
                if arm in m.background and m.cfg.mission.pick_overlap:
                    rank *= m.cfg.mission.busy_arm_rank
                candidates.append((rank, bool(reach[i]), kind, arm, int(i)))
        if not candidates:
            return None, [], self._wanted_without_candidates()
        candidates.sort(key=lambda c: -c[0])
        wanted = next(props_instance(props, c) for c in candidates)
        q = m.q_plan()
        cloud = perc.capture.cloud
        cfg = m.cfg.mission
        # The reachability map first (it errs toward reachable); exact IK decides. A few the map calls
        # out of reach get an exact try after them.
        reachable = [c for c in candidates if c[1]][: cfg.max_candidates]
        reachable += [c for c in candidates if not c[1]][: cfg.max_unmapped_candidates]
        tried = []
        clouds = {arm: with_bin_piles(m, arm, np.vstack([cloud, bin_lid(m, arm, q)]) if cfg.bin_lid else cloud, q) for arm in m.tools}
        for _, _, kind, arm, i in reachable:
            p = props.grasps if kind == "grasp" else props.suctions
            score = float(p.score[i])
            T = np.array(p.T_world_tcp[i], dtype=float)
            if kind == "suction":
                T[:3, 3] -= cfg.suction_standoff * T[:3, 2]
            inst = int(p.instance[i])
            # The fingers open to the grasp's pre-opening on the way (Approach): the approach is
            # checked with them there.
            q_plan = m.with_fingers(q, arm, preopen_width(m, arm, float(p.width[i]))) if kind == "grasp" else q
            result = m.plan(PlanRequest(arm, q_plan, target=T, approach=cfg.approach_distance, cloud=clouds[arm], seed=m.seed + len(tried)),
                            f"{kind}-approach")
            tried.append({"action": kind, "arm": arm, "score": round(score, 4), "object": inst, "ok": result.success,
                          "stage": result.stage, "reason": result.reason})
            if not result.success:
                if result.stage == "ik":
                    # No IK solution, none free of collision, or no way along the approach line: the
                    # arm cannot take the object there (a push may bring it where it can).
                    m.out_of_reach.append((arm, np.array(T)))
                continue
            why = lift_blocked(m, arm, m.robot.compose({arm: result.trajectory.q[-1]}, q_plan)) if cfg.lift_check else ""
            if why:
                tried[-1].update(ok=False, stage="lift", reason=why)
                continue
            T_reached = result.T_world_tcp
            near = np.linalg.norm(perc.capture.cloud[:, :2] - T_reached[:2, 3], axis=1) <= cfg.held_radius
            pts = perc.capture.cloud[(perc.segmentation.labels == inst) & near]
            width = float(props.grasps.width[i]) if kind == "grasp" else 0.0
            depth = grip_depth(pts, T_reached, width, _gripper()) if kind == "grasp" else float("inf")
            obj = tracked.get(inst)
            return PickAction(kind, arm, T_reached, width, score, inst, obj, result.trajectory, held_box(pts, T_reached, arm),
                              perc.segmentation.labels == inst, after_push=bool(obj is not None and obj.pushes > 0),
                              grip_depth_m=depth), tried, inst
        return None, tried, wanted

    def _wanted_without_candidates(self) -> int | None:
        """An active instance without any proposal of the method (it can only be pushed or given up)."""
        m = self.mission
        active = [iid for iid, o in m.perception.tracked.items() if not o.given_up]
        return active[0] if active else None

    def finish(self, result) -> Status:
        m = self.mission
        action, tried, wanted = result
        if action is None:
            m.wanted = wanted
            best = tried[0] if tried else None
            m.log.emit("select", action=None, arm=None, score=None, candidates=len(tried), tried=tried[:10], wanted=wanted)
            reason = (f"none of {len(tried)} reachable candidates planned (best: {best['stage']}: {best['reason']})" if tried
                      else "no reachable prehensile proposal")
            self.feedback_message = reason
            m.log.emit("failure", stage="select", reason=reason, leaf=self.name)
            return Status.FAILURE
        m.action = action
        m.note(action=f"{action.kind} {action.arm} {action.score:.2f}", target=f"instance {action.instance}")
        extra = {"grip_depth_m": round(action.grip_depth_m, 4)} if np.isfinite(action.grip_depth_m) else {}
        m.log.emit("select", action=action.kind, arm=action.arm, score=round(action.score, 4), candidates=len(tried), tried=tried[:10],
                   object_instance=action.instance, after_push=action.after_push, **extra)
        self.feedback_message = f"{action.kind} with the {action.arm} arm (score {action.score:.2f})"
        return Status.SUCCESS


def lift_blocked(m, arm: str, q_full: np.ndarray) -> str:
    """Why ``arm`` could not lift straight up from ``q_full`` (full configuration [rad], the tool at a
    candidate's pose), '' when it can: the shortest lift the Lift leaf tries
    (:data:`SHORT_LIFT_FRACTION` x ``mission.lift_height``) planned against the robot, the table and
    the bins alone. Neither the held object nor the scene is in it (the Lift leaf has fallbacks for
    both); what it finds is the arm itself: IK that cannot follow the line near the arm's reach, or a
    line that runs it into its body."""
    up = SHORT_LIFT_FRACTION * m.cfg.mission.lift_height
    res = m.plan(PlanRequest(arm, q_full, stroke=np.array([0.0, 0.0, up]), seed=m.seed), "lift-check")
    return "" if res.success else f"lift: {res.reason}"


def props_instance(props, candidate) -> int:
    _, _, kind, _, i = candidate
    p = props.grasps if kind == "grasp" else props.suctions
    return int(p.instance[i])


def partial_view(leaf) -> bool:
    """Whether the latest perception was carried over with a carrying arm in the camera's view (see
    ``behaviors.perceive.Perceive``): then no push and no give-up is decided on it, the next perception
    waits for the whole view (``Mission.need_full_view``)."""
    m = leaf.mission
    if m.perception is None or not m.perception.partial:
        return False
    m.need_full_view = True
    return True


class SelectPush(JobLeaf):
    """Plan a push for the wanted object (or, failing that, any object that needs one). A stroke the
    arm can follow only part of the way (its IK loses the line near the reach limit, or the line runs
    into something) is cut short of there when the object still moves ``mission.push_min_motion``:
    a shorter push, and a second one may follow. Not on a partial view (:func:`partial_view`)."""

    job_stage = "selection"

    def initialise(self) -> None:
        self._partial = partial_view(self)
        if not self._partial:
            super().initialise()

    def update(self) -> Status:
        if self._partial:
            self.feedback_message = "a carrying arm hides part of the view: no push decided"
            return Status.FAILURE
        return super().update()

    def compute(self):
        m = self.mission
        props, perc = m.proposals, m.perception
        limit = m.cfg.mission.max_pushes_per_object
        pushes = [p for p in props.pushes
                  if p.object in perc.tracked and not perc.tracked[p.object].given_up and perc.tracked[p.object].pushes < limit]
        pushes.sort(key=lambda p: (p.object != m.wanted, -p.score))
        if m.wanted is not None:
            pushes = [p for p in pushes if p.object == m.wanted]
            obj = perc.tracked.get(m.wanted)
            if not pushes and m.out_of_reach and obj is not None and obj.pushes < limit and hasattr(m.scorer, "pushes_for"):
                # The map took the wanted object for reachable, exact IK did not: push it, with a reach
                # test that knows what IK could not reach.
                pushes = m.scorer.pushes_for(perc.observation, props, self._reach_knowing_failures(), instances=[m.wanted])
        cloud = perc.capture.cloud
        q = m.q_plan()
        piled = {arm: with_bin_piles(m, arm, cloud, q) for arm in m.tools}
        tried = []
        for prop in pushes[: m.cfg.mission.max_push_candidates]:
            action = self._plan_push(prop, q, cloud, piled[prop.arm], tried)
            if action is None:
                # Near the reach limit the arm reaches farther out over the table than at it: the same
                # push with the tool higher on the object (at most half its height up), where the
                # proposal's reach map took the low one for reachable.
                raised = self._raised(prop)
                if raised is not None:
                    action = self._plan_push(raised, q, cloud, piled[prop.arm], tried,
                                             raised_m=float(raised.T_start[2, 3] - prop.T_start[2, 3]))
            if action is not None:
                return action, tried
        return None, tried

    def _plan_push(self, prop, q, cloud, piled, tried: list, raised_m: float = 0.0):
        """Plan push ``prop`` from the arms' joint positions ``q``: down onto its start (the tool turned
        about its axis, up to ``mission.push_start_solutions`` IK solutions, until the stroke can be
        followed), the stroke (cut short where the arm loses it) and the retreat. Appends what it
        tried to ``tried``; a :class:`PushAction`, or None."""
        m, perc = self.mission, self.mission.perception
        cfg = m.cfg.mission
        arm = prop.arm
        band = AllowedRegion(prop.T_start[:3, 3], m.cfg.proposals.push.protect_distance + 0.05, end=prop.T_end[:3, 3])
        # The pushed object moves ahead of the tool all along the stroke (the proposal keeps the
        # housing clear of it where the tip meets it): the stroke and the retreat are checked
        # against the rest of the scene, not against where the object lay before.
        pushed = perc.segmentation.labels == prop.object
        down = push = None
        # The stroke is a straight line from wherever IK put the arm at its start; when the arm cannot
        # follow it from there, another solution (the tool turned about its axis) may.
        for k in range(cfg.push_start_solutions):
            # The closed fingers / the cup push alike turned about the tool axis: each turn is
            # another IK solution.
            T_start = prop.T_start @ make_T(rot_z(k * np.pi / cfg.push_start_solutions))
            down = m.plan(PlanRequest(arm, q, target=T_start, approach=cfg.push_approach, cloud=piled, seed=m.seed + 17 * k),
                          "push-approach")
            tried.append({"arm": arm, "object": prop.object, "score": round(float(prop.score), 4), "turn": k,
                          "ok": down.success, "reason": down.reason, **({"raised_m": round(raised_m, 4)} if raised_m else {})})
            if not down.success:
                if down.status is PlanStatus.IK_IN_COLLISION:
                    continue  # the arm hit something at the start (a bin's wall): the tool turned may not
                break
            q1 = m.robot.compose({arm: down.trajectory.q[-1]}, q)

            def plan_stroke(p, q1=q1, band=band):
                return m.plan(PlanRequest(arm, q1, stroke=p.T_end[:3, 3] - p.T_start[:3, 3], cloud=cloud, exclude=pushed,
                                          allow=band, speed=cfg.push_speed, seed=m.seed), "push-stroke")

            push = plan_stroke(prop)
            if push.success:
                break
            tried[-1].update(ok=False, reason=f"stroke: {push.reason}")
            cut = self._cut_stroke(prop, push)
            if cut is not None:
                push = plan_stroke(cut)
                if push.success:
                    tried[-1].update(ok=True, reason=f"stroke cut to {cut.stroke + m.cfg.proposals.push.protect_distance:.3f} m")
                    prop = cut
                    break
        if down is None or not down.success or push is None or not push.success:
            return None
        q2 = m.robot.compose({arm: push.trajectory.q[-1]}, q)
        up = m.plan(PlanRequest(arm, q2, stroke=np.array([0.0, 0.0, cfg.push_retreat]), cloud=cloud, exclude=pushed,
                                allow=AllowedRegion(prop.T_end[:3, 3], 0.08), seed=m.seed), "push-retreat")
        trajs = [down.trajectory, push.trajectory] + ([up.trajectory] if up.success else [])
        return PushAction(arm, prop, prop.object, perc.tracked[prop.object], trajs)

    def _raised(self, prop):
        """The push ``prop`` with the tool's lowest point at the object's raised push height
        (:func:`~perception.push_proposals.raised_push_height`: half its observed height, at most
        ``proposals.push.raise_height``) when that is at least ``MIN_PUSH_RAISE`` over the
        proposal's; else None. The housing rises with the tool, farther from what the proposal kept it
        clear of."""
        m, perc = self.mission, self.mission.perception
        seg = perc.segmentation
        pts = perc.capture.cloud[seg.labels == prop.object]
        pcfg = m.cfg.proposals.push
        if pcfg.raise_height <= 0.0 or len(pts) == 0:
            return None
        h = raised_push_height(seg.table_height(pts), pcfg)
        if h is None:
            return None
        tool = push_tool(m.tools[prop.arm].kind, _gripper(), suction_geometry(m.cfg.robot.suction_cup_radius))
        # The tool's lowest point over the table's height, as the proposal's frames were built.
        dz = h - (float(prop.T_start[2, 3]) + tool.lowest_z(prop.T_start[:3, :3]) - seg.table_z)
        if dz < MIN_PUSH_RAISE:
            return None
        T_start, T_end = prop.T_start.copy(), prop.T_end.copy()
        T_start[2, 3] += dz
        T_end[2, 3] += dz
        return replace(prop, T_start=T_start, T_end=T_end)

    def _cut_stroke(self, prop, failed):
        """The push ``prop`` with its stroke cut short of where the arm could no longer follow it
        (``failed.line_followed``, less a 5 mm margin), when the object still moves
        ``mission.push_min_motion`` [m]; else None."""
        m = self.mission
        keep = m.cfg.mission.push_min_motion
        protect = m.cfg.proposals.push.protect_distance
        travel = failed.line_followed - CUT_MARGIN
        if keep <= 0.0 or travel - protect < keep:
            return None
        full = float(np.linalg.norm(prop.T_end[:3, 3] - prop.T_start[:3, 3]))
        if travel >= full:
            return None
        T_end = prop.T_start.copy()
        T_end[:3, 3] += (travel / full) * (prop.T_end[:3, 3] - prop.T_start[:3, 3])
        return replace(prop, T_end=T_end, stroke=travel - protect, reaches=False)

    def _reach_knowing_failures(self):
        m = self.mission
        failed = {"left": [], "right": []}
        for arm, T in m.out_of_reach:
            failed[arm].append(T)

        def reachable(arm: str, T_world_tcp: np.ndarray) -> np.ndarray:
            T = np.asarray(T_world_tcp, float).reshape(-1, 4, 4)
            ok = m.reach.reachable(arm, T)
            for F in failed[arm]:
                # Exact IK failed here: the map is wrong about this neighbourhood, whatever the tool's turn.
                ok &= np.linalg.norm(T[:, :3, 3] - F[:3, 3], axis=1) >= FAILED_REACH_RADIUS
            return ok

        return reachable

    def finish(self, result) -> Status:
        m = self.mission
        action, tried = result
        if action is None:
            self.feedback_message = f"no push planned ({len(tried)} tried)" if tried else "no push proposal for the wanted object"
            m.log.emit("select", action=None, arm=None, score=None, candidates=len(tried), tried=tried, wanted=m.wanted, kind="push")
            return Status.FAILURE
        m.push_action = action
        p = action.proposal
        m.note(action=f"push {action.arm} {p.score:.2f}", target=f"instance {action.instance}")
        m.log.emit("select", action="push", arm=action.arm, score=round(float(p.score), 4), candidates=len(tried), tried=tried,
                   object_instance=action.instance, target_arm=p.target_arm)
        self.feedback_message = f"push instance {action.instance} with the {action.arm} arm toward the {p.target_arm} arm"
        return Status.SUCCESS


class GiveUp(MissionLeaf):
    """Give up the object nothing can serve (it counts as not removed)."""

    def update(self) -> Status:
        m = self.mission
        if partial_view(self):
            self.feedback_message = "a carrying arm hides part of the view: nothing given up"
            return Status.FAILURE
        tracked = m.perception.tracked if m.perception is not None else {}
        iid = m.wanted if m.wanted in tracked else next((i for i, o in tracked.items() if not o.given_up), None)
        if iid is None:
            return Status.SUCCESS
        obj = tracked[iid]
        limit = m.cfg.mission.max_pushes_per_object
        at_limit = obj.pushes >= limit
        m.tracker.give_up(obj, "push_limit" if at_limit else "no_action")
        why = "push limit reached" if at_limit else "no prehensile or push action serves it"
        m.log.emit("give_up", instance=int(iid), centroid=obj.xy.tolist(), pushes=obj.pushes, reason=why)
        self.feedback_message = f"gave up instance {iid}: {why}"
        return Status.SUCCESS
