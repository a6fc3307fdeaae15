"""Push proposals (paper, section III-C): move an object that no arm can pick where it lies into reach.

For an instance whose prehensile proposals no arm carrying that tool can reach, the rule-based push of
the paper is built from the segmentation:

* direction ``theta``: from the object toward the scene centre (and, with ``band_directions``,
  straight toward the picking arm's side of the table, world +y for the left arm, -y for the right),
  each also turned by the ``direction_offsets_deg``;
* start: the object's farthest point against the push direction (along the line through its
  centroid), plus the protecting distance and the tool's radius, at the push height: the tool's
  lowest point half the object's observed height above the table, between ``min_height`` and
  ``height`` (a 3 mm wire is pushed at its middle, not ridden over); where the tool would come down
  on a neighbour there, it starts behind that neighbour instead (up to ``max_setback`` farther back)
  and shoves it along (scored as a plough, below);
* stroke ``d``: the shortest multiple of ``stroke_step`` after which the object's own proposals,
  moved with it, are reachable by the picking arm (plus ``overshoot``); the tool travels the
  protecting distance and then ``d``;
* the swept footprint of the object and of the tool should stay ``path_clearance`` clear of every
  other instance (no ploughing into neighbours) and the object inside the table; in clutter where no
  direction is clear, a push that shoves neighbours along (they too staying on the table) is
  proposed with its score times ``plough_factor`` (0: never);
* the pushing arm must reach the tool poses at the start, middle and end of the stroke, top-down or
  tilted by ``tilts_deg``, each tilt leaning as ``tilt_leans`` lists: ``shoulder`` (the tool's top
  toward the arm's shoulder: farther reach) or ``stroke`` (the tip ahead of the top along the push:
  the housing trails over the ground the tool has come from); the first reachable pose whose housing
  clears the scene is kept. The housing (a cylinder about the tool axis) should stay
  ``path_clearance`` clear of the pushed object when the tip meets it, the tool riding higher (up
  to half the object's height) where a tall object needs it, and of every other instance along the
  stroke: a housing over a tall object presses on its top. Where no reachable pose keeps it clear,
  the least tilted reachable one at the push height is proposed as a shove (below). Where no pose at
  the push height is reachable, the same poses are tried at the raised height (half the object's
  observed height, at most ``raise_height``, when 4 mm or more higher: :func:`raised_push_height`):
  near its reach limit an arm reaches farther out over the table than at it (a lying bottle's push
  start 3 mm beyond the suction arm at 10 mm is reached at 20 mm).

Image form ``(x, y, theta, d)``: start pixel, direction in the image [rad] and length [px]; world form
``(x1, y1, x2, y2)``: the tool's start and end on the table [m]. Reach is the injected
``reachable(arm, T_world_tcp (N, 4, 4)) -> (N,) bool``. The scorers hand pushes out as
:class:`DeferredPushes`: made the first time they are read (most perception steps end in a pick).

Score: ``cos(offset) * (1 - 0.5 * d / max_stroke)``, times 0.25 when no stroke up to ``max_stroke``
brings the object into reach (then the push goes toward the centre by ``max_stroke`` at most and
one more push may follow).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from executive.config import PushProposalConfig
from perception.geometry import normalize
from perception.tool_geometry import GripperGeometry, SuctionGeometry
from robot.yumi.description import load_data

Reachable = Callable[[str, np.ndarray], np.ndarray]
#: Score factor of a push whose stroke does not bring the object into reach.
_NO_REACH_FACTOR = 0.25
#: [m] A raised push height is tried only this much or more over the push height.
MIN_PUSH_RAISE = 0.004
#: Pushes kept per instance (best first).
_PER_INSTANCE = 3


@dataclass(frozen=True)
class PushTool:
    """A tool as a pusher, in its TCP frame [m]: ``tip`` points that can be lowest (k, 3), the
    horizontal half-width of the tip (``half_width``), and the housing behind it (a cylinder of
    ``housing_radius`` about the tool axis from ``housing_z`` back by ``housing_height``, along -z of
    the TCP)."""

    kind: str
    tip: np.ndarray
    half_width: float
    housing_radius: float
    housing_z: float
    housing_height: float

    def lowest_z(self, R: np.ndarray) -> float:
        """[m] Height of the tool's lowest point over its TCP with the tool turned by ``R`` (3, 3)
        (world from TCP)."""
        return float(np.min((self.tip @ np.asarray(R, float).T)[:, 2]))


def push_tool(kind: str, gripper: GripperGeometry, suction: SuctionGeometry) -> PushTool:
    """The closed gripper's fingertips or the suction cup's rim as a pusher."""
    if kind == "gripper":
        tip = gripper.tip_corners(0.0)
        half = float(max(gripper.pad_half_width, gripper.pad_thickness))
        return PushTool(kind, tip, half, float(np.hypot(*gripper.housing_half)), gripper.palm_z, gripper.housing_height)
    phi = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    rim = np.column_stack([suction.cup_radius * np.cos(phi), suction.cup_radius * np.sin(phi), np.zeros_like(phi)])
    return PushTool(kind, rim, suction.cup_radius, suction.housing_radius, -(suction.cup_height + suction.tube_length),
                    suction.housing_height)


def shoulder_xy(arm: str) -> np.ndarray:
    """World x, y [m] of the arm's first joint (yumi.yaml), the centre the tool tilts away from."""
    return np.asarray(load_data()["chains"][arm][0]["xyz"][:2], dtype=float)


@dataclass(frozen=True)
class PushProposal:
    """One push: ``arm`` pushes instance ``object`` along ``direction`` (unit world x, y); the TCP goes
    from ``T_start`` to ``T_end`` (world 4x4); the object moves by ``stroke`` [m]; ``target_arm`` picks
    it afterwards; ``reaches``: the stroke brings a proposal into that arm's reach; ``image``: the
    paper's image form ``(x, y, theta, d)`` [px, px, rad, px] when a camera is known."""

    arm: str
    object: int
    T_start: np.ndarray
    T_end: np.ndarray
    direction: np.ndarray
    stroke: float
    score: float
    target_arm: str
    reaches: bool
    image: tuple[float, float, float, float] | None = None

    @property
    def world(self) -> tuple[float, float, float, float]:
        """The paper's world form ``(x1, y1, x2, y2)`` [m]: TCP start and end on the table plane."""
        return (float(self.T_start[0, 3]), float(self.T_start[1, 3]), float(self.T_end[0, 3]), float(self.T_end[1, 3]))


class DeferredPushes(Sequence):
    """Push proposals made on first use: a sequence of :class:`PushProposal` that runs ``make`` (a
    callable returning them) the first time it is read, then keeps the result. Most perception steps
    end in a pick and never read their pushes; the tree's SelectPush reads them when no pick is left,
    and its compute job then pays for them. Equal to any sequence with the same proposals."""

    def __init__(self, make: Callable[[], Sequence[PushProposal]], on_made: Callable[[float], None] | None = None):
        self._make = make
        self._on_made = on_made  # called with the wall time [s] the proposals took
        self._items: tuple[PushProposal, ...] | None = None
        self._lock = threading.Lock()

    @property
    def made(self) -> bool:
        """Whether the proposals have been made (read at least once)."""
        return self._items is not None

    def _get(self) -> tuple[PushProposal, ...]:
        if self._items is None:
            with self._lock:
                if self._items is None:
                    t0 = time.perf_counter()
                    items = tuple(self._make())
                    self._make = None
                    self._items = items
                    if self._on_made is not None:
                        self._on_made(time.perf_counter() - t0)
        return self._items

    def filtered(self, keep: Callable[[PushProposal], bool]) -> "DeferredPushes":
        """The proposals ``keep`` accepts, made (from these) when first read."""
        return DeferredPushes(lambda: tuple(p for p in self._get() if keep(p)))

    def __getitem__(self, i):
        return self._get()[i]

    def __len__(self) -> int:
        return len(self._get())

    def __iter__(self):
        return iter(self._get())

    def __eq__(self, other) -> bool:
        if isinstance(other, (DeferredPushes, tuple, list)):
            return tuple(self) == tuple(other)
        return NotImplemented

    __hash__ = None

    def __repr__(self) -> str:
        return f"DeferredPushes({self._items!r})" if self.made else "DeferredPushes(<not made yet>)"


#: How a tilted push tool leans: its top toward the arm's shoulder, or its tip ahead along the stroke.
TILT_LEANS = ("shoulder", "stroke")


def push_frames(start_xy: np.ndarray, end_xy: np.ndarray, direction: np.ndarray, tool: PushTool, tilt: float,
                arm: str, table_z: float, height: float, n: int = 3, lean: str = "shoulder") -> np.ndarray:
    """TCP poses (n, 4, 4) along a stroke: TCP x along the push, z down tilted by ``tilt`` [rad] (the tip
    away from the arm's shoulder, ``lean="shoulder"``, or ahead along ``direction``, ``lean="stroke"``),
    and the tool's lowest point ``height`` [m] above the table."""
    if lean not in TILT_LEANS:
        raise ValueError(f"unknown tilt lean {lean!r}; valid: {', '.join(TILT_LEANS)}")
    s = np.linspace(0.0, 1.0, n)
    xy = start_xy[None] + s[:, None] * (end_xy - start_xy)[None]
    out = np.zeros((n, 4, 4))
    for i, p in enumerate(xy):
        away = normalize(p - shoulder_xy(arm)) if lean == "shoulder" else np.asarray(direction[:2], float)
        z = np.array([np.sin(tilt) * away[0], np.sin(tilt) * away[1], -np.cos(tilt)])
        x = np.array([direction[0], direction[1], 0.0])
        x = normalize(x - (x @ z) * z)
        y = np.cross(z, x)
        R = np.column_stack([x, y, z])
        low = tool.lowest_z(R)
        out[i, :3, :3] = R
        out[i, :3, 3] = [p[0], p[1], table_z + height - low]
        out[i, 3, 3] = 1.0
    return out


def propose_pushes(
    points: np.ndarray,
    labels: np.ndarray,
    heights: np.ndarray,
    instances: Sequence,
    pick_options: dict[int, list[tuple[str, np.ndarray]]],
    tools: dict[str, PushTool],
    reachable: Reachable,
    cfg: PushProposalConfig,
    table_x: tuple[float, float],
    table_y: tuple[float, float],
    table_z: float = 0.0,
    project: Callable[[np.ndarray], np.ndarray] | None = None,
    fixtures: np.ndarray | None = None,
) -> list[PushProposal]:
    """Pushes for the instances that need one, best first per instance.

    Args:
        points: (N, 3) world [m]; labels: (N,) instance id per point (< 0: table / noise);
        heights: (N,) [m] height of each point above the table plane.
        instances: the segmentation's instances (``id``, ``centroid``, ``points``).
        pick_options: instance id -> [(picking arm, its proposals' TCP poses on that instance (k, 4, 4))]
            for the instances no arm reaches now; other instances get no push.
        tools: arm -> its :class:`PushTool`.
        reachable: ``reachable(arm, T_world_tcp (N, 4, 4)) -> (N,) bool``.
        cfg: the ``proposals.push`` settings.
        table_x, table_y: the table's extents [m] (the object must stay on it).
        table_z: the table plane's height [m].
        project: world points (..., 3) -> pixels (..., 2) as (u, v), for the image form.
        fixtures: (M, 3) world points [m] on fixed obstacles the camera does not see as instances (the
            drop-off bins' walls, :func:`fixture_points`): no pose whose housing comes near them is
            proposed, not even as a shove.
    """
    pts = np.asarray(points, dtype=float)
    labels = np.asarray(labels)
    centre = np.asarray(cfg.center if cfg.center is not None else ((table_x[0] + table_x[1]) / 2, (table_y[0] + table_y[1]) / 2))
    obstacle = (labels >= 0) & (heights > 0.0)  # points of instances (noise fragments are not obstacles)
    out: list[PushProposal] = []
    fixtures = np.zeros((0, 3)) if fixtures is None else np.asarray(fixtures, float).reshape(-1, 3)
    by_id = {inst.id: inst for inst in instances}
    for inst_id, options in pick_options.items():
        inst = by_id[inst_id]
        own = np.asarray(inst.points, dtype=int)
        c = np.asarray(inst.centroid, dtype=float)[:2]
        h_push = push_height(heights[own], cfg)
        h_top = _object_top(heights[own], cfg)
        h_raised = raised_push_height(heights[own], cfg)
        push_heights = (h_push,) if h_raised is None else (h_push, h_raised)
        others = obstacle.copy()
        others[own] = False
        other_xy, other_h = pts[others, :2], heights[others]
        own_pts = pts[own]
        blocking = np.vstack([pts[others], fixtures])  # what the housing must keep clear of along a stroke
        cands: list[PushProposal] = []
        shoves: list[bool] = []  # per candidate: it shoves a neighbour along
        for target_arm, poses in options:
            for u, offset in _directions(c, centre, target_arm, cfg):
                stroke, reaches = _stroke(poses, u, target_arm, reachable, cfg)
                if stroke is None:
                    continue
                rel = pts[own, :2] - c
                s_obj, r_obj = rel @ u, rel @ np.array([-u[1], u[0]])
                moved = pts[own, :2] + stroke * u
                if not _on_table(moved, table_x, table_y, cfg.table_margin):
                    continue
                ploughed = _ploughed(other_xy, c, u, s_obj, r_obj, stroke, cfg)
                if ploughed.any():
                    # Neighbours in the way are shoved along: allowed only as a second choice, and only
                    # if they too stay on the table.
                    if cfg.plough_factor <= 0.0:
                        continue
                    rel = other_xy[ploughed] - c
                    ahead = s_obj.max() + stroke + cfg.path_clearance - rel @ u
                    if not _on_table(other_xy[ploughed] + np.maximum(ahead, 0.0)[:, None] * u, table_x, table_y, 0.0):
                        continue
                for arm, tool in tools.items():
                    back = float(s_obj.min())
                    start = c + (back - cfg.protect_distance - tool.half_width) * u
                    end = start + (cfg.protect_distance + stroke) * u
                    start = _clear_start(other_xy, other_h, c, u, start, end, tool, cfg, h_push, table_x, table_y)
                    if start is None:
                        continue  # the tool would come down on a neighbour, however far back
                    tool_ploughs = _tool_hits(other_xy, other_h, c, u, start, end, tool, cfg, h_push)
                    if tool_ploughs and cfg.plough_factor <= 0.0:
                        continue
                    # The least tilted reachable pose whose housing keeps clear; failing that, the least
                    # tilted reachable one at the push height, as a shove (its housing touches). None
                    # reachable at the push height: the same at the raised height (farther out).
                    T = touching = None
                    for h in push_heights:
                        for tilt, lean in _tilt_options(cfg):
                            Tc = _frames_clear_of_object(own_pts, start, end, u, tool, tilt, lean, arm, table_z, h,
                                                         h_top, cfg)
                            if (Tc is not None and np.all(reachable(arm, Tc))
                                    and not _housing_hits_others(blocking, Tc[0], Tc[-1], u, tool, cfg)):
                                T = Tc
                                break
                            if touching is None:
                                Tt = push_frames(start, end, u, tool, tilt, arm, table_z, h, lean=lean)
                                if np.all(reachable(arm, Tt)) and not _housing_hits_others(fixtures, Tt[0], Tt[-1], u, tool, cfg):
                                    touching = Tt
                        if T is not None or touching is not None:
                            break  # the raised height only where nothing at the push height is reachable
                    presses = T is None
                    T = touching if presses else T
                    if T is None or (presses and cfg.plough_factor <= 0.0):
                        continue
                    shove = bool(ploughed.any() or tool_ploughs or presses)
                    score = float(np.cos(np.radians(offset)) * (1.0 - 0.5 * stroke / cfg.max_stroke))
                    score *= 1.0 if reaches else _NO_REACH_FACTOR
                    if shove:
                        score *= cfg.plough_factor
                    image = _image_form(project, start, end, T[0, 2, 3] + tool.lowest_z(T[0, :3, :3])) if project else None
                    cands.append(PushProposal(arm, inst_id, T[0], T[-1], u, stroke, score, target_arm, reaches, image))
                    shoves.append(shove)
        if not all(shoves):  # a clean push exists: no shoving
            cands = [p for p, sh in zip(cands, shoves) if not sh]
        cands.sort(key=lambda p: -p.score)
        out.extend(cands[:_PER_INSTANCE])
    return out


def fixture_points(boxes, spacing: float = 0.01) -> np.ndarray:
    """(M, 3) world points [m] filling ``boxes`` (``(name, centre, half extents)``, e.g. the drop-off
    bins' walls) on a grid of ``spacing`` [m], each box's faces included."""
    out = []
    for _, c, half in boxes:
        axes = [np.linspace(-h, h, max(2, int(np.ceil(2 * h / spacing)) + 1)) for h in np.asarray(half, float)]
        g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        out.append(g + np.asarray(c, float))
    return np.vstack(out) if out else np.zeros((0, 3))


def _tilt_options(cfg: PushProposalConfig):
    """(tilt [rad], lean) pairs in the order tried: least tilted first; a tilt of 0 leans no way."""
    for tilt in cfg.tilts_deg:
        for lean in (("shoulder",) if tilt == 0.0 else cfg.tilt_leans):
            yield float(np.radians(tilt)), lean


def _in_housing(points: np.ndarray, T_world_tcp: np.ndarray, tool: PushTool, clearance: float) -> np.ndarray:
    """(N,) bool: world ``points`` [m] within ``clearance`` of the tool's housing cylinder, the TCP at
    ``T_world_tcp``."""
    local = (np.asarray(points, float) - T_world_tcp[:3, 3]) @ T_world_tcp[:3, :3]
    axial = local[:, 2]
    radial = np.hypot(local[:, 0], local[:, 1])
    top, bottom = tool.housing_z - tool.housing_height, tool.housing_z
    return (axial >= top - clearance) & (axial <= bottom + clearance) & (radial <= tool.housing_radius + clearance)


def _frames_clear_of_object(own, start, end, u, tool: PushTool, tilt: float, lean: str, arm: str, table_z: float,
                            height: float, top: float, cfg: PushProposalConfig) -> np.ndarray | None:
    """The stroke's TCP poses (3, 4, 4) with the tool's lowest point ``height`` [m] over the table, or
    raised in 2 mm steps up to half the object's height ``top`` [m] until the housing stays
    ``path_clearance`` clear of the object (world points ``own`` [m]) when the tip meets it (the start
    moved on by the protecting distance). None when no such height is found: the housing would press
    on the object's top."""
    lift = max(height, 0.5 * top)
    for h in np.arange(height, lift + 1e-9, 0.002) if lift > height else (height,):
        T = push_frames(start, end, u, tool, tilt, arm, table_z, float(h), lean=lean)
        contact = T[0].copy()
        contact[:2, 3] += cfg.protect_distance * np.asarray(u[:2], float)
        if len(own) == 0 or not np.any(_in_housing(own, contact, tool, cfg.path_clearance)):
            return T
    return None


def _housing_hits_others(others: np.ndarray, T_start: np.ndarray, T_end: np.ndarray, u: np.ndarray,
                         tool: PushTool, cfg: PushProposalConfig) -> bool:
    """Does the housing come within ``path_clearance`` of any ``others`` (world points [m]) along the
    stroke (sampled every centimetre)? The housing's tilt is the start pose's (the stroke keeps it
    within a few degrees)."""
    if len(others) == 0:
        return False
    cl = cfg.path_clearance
    length = float(np.linalg.norm(T_end[:2, 3] - T_start[:2, 3]))
    # Only points near the swept housing can be in it: a cheap horizontal prefilter.
    reach = tool.housing_radius + tool.housing_height - tool.housing_z + cl
    rel = others[:, :2] - T_start[:2, 3]
    s = rel @ u[:2]
    r = np.abs(rel @ np.array([-u[1], u[0]]))
    near = others[(s >= -reach) & (s <= length + reach) & (r <= reach)]
    if len(near) == 0:
        return False
    for d in np.linspace(0.0, length, max(2, int(np.ceil(length / 0.01)) + 1)):
        T = np.array(T_start, dtype=float)
        T[:2, 3] += d * np.asarray(u[:2], float)
        if np.any(_in_housing(near, T, tool, cl)):
            return True
    return False


def _object_top(heights: np.ndarray, cfg: PushProposalConfig) -> float:
    """[m] An object's observed height over the table (its points' 95th percentile, against a stray point)."""
    return float(np.percentile(heights, 95)) if len(heights) else cfg.height


def push_height(heights: np.ndarray, cfg: PushProposalConfig) -> float:
    """[m] The tool's lowest point above the table when pushing an object whose points stand
    ``heights`` [m] above it: half the object's observed height (its 95th percentile, against a stray
    high point), between ``cfg.min_height`` and ``cfg.height``."""
    return float(np.clip(0.5 * _object_top(heights, cfg), cfg.min_height, cfg.height))


def raised_push_height(heights: np.ndarray, cfg: PushProposalConfig) -> float | None:
    """[m] The raised push height of an object whose points stand ``heights`` [m] over the table:
    half its observed height, at most ``cfg.raise_height``, when that is at least
    :data:`MIN_PUSH_RAISE` over :func:`push_height`; else None. Near the reach limit the arm reaches
    farther out a centimetre or two over the table than at it; the tip still meets the object at or
    below its middle."""
    h = min(0.5 * _object_top(heights, cfg), cfg.raise_height)
    return float(h) if h >= push_height(heights, cfg) + MIN_PUSH_RAISE else None


def _directions(c: np.ndarray, centre: np.ndarray, target_arm: str, cfg: PushProposalConfig):
    """(unit direction, offset [deg]) pairs: toward the centre and toward the picking arm's side."""
    bases = []
    to_centre = centre - c
    if np.linalg.norm(to_centre) > 1e-6:
        bases.append(to_centre / np.linalg.norm(to_centre))
    if cfg.band_directions:
        bases.append(np.array([0.0, 1.0 if target_arm == "left" else -1.0]))
    for base in bases:
        for off in cfg.direction_offsets_deg:
            a = np.radians(off)
            ca, sa = np.cos(a), np.sin(a)
            yield np.array([ca * base[0] - sa * base[1], sa * base[0] + ca * base[1]]), off


def _stroke(poses: np.ndarray, u: np.ndarray, arm: str, reachable: Reachable, cfg: PushProposalConfig):
    """Shortest stroke [m] after which a proposal moved along ``u`` is reachable; (max, False) if none."""
    steps = np.arange(cfg.stroke_step, cfg.max_stroke + 1e-9, cfg.stroke_step)
    if len(steps) == 0 or len(poses) == 0:
        return None, False
    shift = np.zeros((len(steps), 1, 4, 4))
    shift[:, 0, :2, 3] = steps[:, None] * u[None]
    moved = (poses[None] + shift).reshape(-1, 4, 4)
    ok = np.asarray(reachable(arm, moved), dtype=bool).reshape(len(steps), len(poses)).any(axis=1)
    if ok.any():
        return min(float(steps[np.argmax(ok)]) + cfg.overshoot, cfg.max_stroke + cfg.overshoot), True
    return float(steps[-1]), False


def _on_table(xy: np.ndarray, tx, ty, margin: float) -> bool:
    return bool(np.all((xy[:, 0] >= tx[0] + margin) & (xy[:, 0] <= tx[1] - margin)
                       & (xy[:, 1] >= ty[0] + margin) & (xy[:, 1] <= ty[1] - margin)))


def _ploughed(other_xy, c, u, s_obj, r_obj, stroke, cfg: PushProposalConfig) -> np.ndarray:
    """Which other instances' points the object's footprint, swept by ``stroke`` along ``u``, comes near."""
    if len(other_xy) == 0:
        return np.zeros(0, bool)
    rel = other_xy - c
    s, r = rel @ u, rel @ np.array([-u[1], u[0]])
    cl = cfg.path_clearance
    return (s >= s_obj.min() - cl) & (s <= s_obj.max() + stroke + cl) & (r >= r_obj.min() - cl) & (r <= r_obj.max() + cl)


def _ploughs(other_xy, other_h, c, u, s_obj, r_obj, stroke, cfg: PushProposalConfig) -> bool:
    """Does the object's footprint, swept by ``stroke`` along ``u``, come near another instance?"""
    return bool(np.any(_ploughed(other_xy, c, u, s_obj, r_obj, stroke, cfg)))


def _tool_hits(other_xy, other_h, c, u, start, end, tool: PushTool, cfg: PushProposalConfig, height: float) -> bool:
    """Does the tool, its lowest point ``height`` [m] over the table, lowered at the start and swept to
    the end, touch another instance?"""
    if len(other_xy) == 0:
        return False
    rel = other_xy - start
    s, r = rel @ u, rel @ np.array([-u[1], u[0]])
    length = float(np.linalg.norm(end - start))
    cl = cfg.path_clearance
    tip = (s >= -tool.half_width - cl) & (s <= length + tool.half_width + cl) & (np.abs(r) <= tool.half_width + cl)
    tip &= other_h >= height - cl
    housing_bottom = height + float(tool.tip[:, 2].max()) - tool.housing_z  # housing above the lowest point
    house = (s >= -tool.housing_radius) & (s <= length + tool.housing_radius) & (np.abs(r) <= tool.housing_radius)
    house &= other_h >= housing_bottom - cl
    return bool(np.any(tip | house))


def _clear_start(other_xy, other_h, c, u, start, end, tool: PushTool, cfg: PushProposalConfig, height: float,
                 table_x, table_y) -> np.ndarray | None:
    """The tool's start [m]: ``start`` where the tool comes down clear of other instances; else moved
    back against ``u`` in 1 cm steps, at most ``cfg.max_setback``, to the first place clear of them:
    the stroke to ``end`` then shoves the neighbours between along, ahead of the tool, and those must
    stay on the table when moved as far as the tool travels. None when there is no such start."""
    if not _tool_hits(other_xy, other_h, c, u, start, start, tool, cfg, height):
        return start
    for back in np.arange(0.01, cfg.max_setback + 1e-9, 0.01):
        s0 = start - back * u
        if _tool_hits(other_xy, other_h, c, u, s0, s0, tool, cfg, height):
            continue
        rel = other_xy - s0
        s, r = rel @ u, rel @ np.array([-u[1], u[0]])
        shoved = (s >= 0.0) & (s <= back + tool.half_width) & (np.abs(r) <= tool.housing_radius)
        travel = float(np.linalg.norm(end - s0))
        if shoved.any() and not _on_table(other_xy[shoved] + travel * u, table_x, table_y, 0.0):
            return None
        return s0
    return None


def _image_form(project, start: np.ndarray, end: np.ndarray, z: float) -> tuple[float, float, float, float]:
    uv = project(np.array([[start[0], start[1], z], [end[0], end[1], z]]))
    d = uv[1] - uv[0]
    return (float(uv[0, 0]), float(uv[0, 1]), float(np.arctan2(d[1], d[0])), float(np.hypot(d[0], d[1])))
