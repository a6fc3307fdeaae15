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
* the pushing arm must reach the tool poses at the start, middle and end of the stroke (top-down or
  tilted away from its shoulder by ``tilts_deg``).

Image form ``(x, y, theta, d)``: start pixel, direction in the image [rad] and length [px]; world form
``(x1, y1, x2, y2)``: the tool's start and end on the table [m]. Reach is the injected
``reachable(arm, T_world_tcp (N, 4, 4)) -> (N,) bool``.

Score: ``cos(offset) * (1 - 0.5 * d / max_stroke)``, times 0.25 when no stroke up to ``max_stroke``
brings the object into reach (then the push goes toward the centre by ``max_stroke`` at most and
one more push may follow).
"""

from __future__ import annotations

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
#: Pushes kept per instance (best first).
_PER_INSTANCE = 3


@dataclass(frozen=True)
class PushTool:
    """A tool as a pusher, in its TCP frame [m]: ``tip`` points that can be lowest (k, 3), the
    horizontal half-width of the tip (``half_width``), and the housing behind it (``housing_radius``
    from ``housing_z`` back, along -z of the TCP)."""

    kind: str
    tip: np.ndarray
    half_width: float
    housing_radius: float
    housing_z: float


def push_tool(kind: str, gripper: GripperGeometry, suction: SuctionGeometry) -> PushTool:
    """The closed gripper's fingertips or the suction cup's rim as a pusher."""
    if kind == "gripper":
        tip = gripper.tip_corners(0.0)
        half = float(max(gripper.pad_half_width, gripper.pad_thickness))
        return PushTool(kind, tip, half, float(np.hypot(*gripper.housing_half)), gripper.palm_z)
    phi = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    rim = np.column_stack([suction.cup_radius * np.cos(phi), suction.cup_radius * np.sin(phi), np.zeros_like(phi)])
    return PushTool(kind, rim, suction.cup_radius, suction.housing_radius, -(suction.cup_height + suction.tube_length))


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


def push_frames(start_xy: np.ndarray, end_xy: np.ndarray, direction: np.ndarray, tool: PushTool, tilt: float,
                arm: str, table_z: float, height: float, n: int = 3) -> np.ndarray:
    """TCP poses (n, 4, 4) along a stroke: TCP x along the push, z down tilted by ``tilt`` [rad] away from
    the arm's shoulder, and the tool's lowest point ``height`` [m] above the table."""
    s = np.linspace(0.0, 1.0, n)
    xy = start_xy[None] + s[:, None] * (end_xy - start_xy)[None]
    out = np.zeros((n, 4, 4))
    for i, p in enumerate(xy):
        away = normalize(p - shoulder_xy(arm))
        z = np.array([np.sin(tilt) * away[0], np.sin(tilt) * away[1], -np.cos(tilt)])
        x = np.array([direction[0], direction[1], 0.0])
        x = normalize(x - (x @ z) * z)
        y = np.cross(z, x)
        R = np.column_stack([x, y, z])
        low = float(np.min((tool.tip @ R.T)[:, 2]))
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
    """
    pts = np.asarray(points, dtype=float)
    labels = np.asarray(labels)
    centre = np.asarray(cfg.center if cfg.center is not None else ((table_x[0] + table_x[1]) / 2, (table_y[0] + table_y[1]) / 2))
    obstacle = (labels >= 0) & (heights > 0.0)  # points of instances (noise fragments are not obstacles)
    out: list[PushProposal] = []
    by_id = {inst.id: inst for inst in instances}
    for inst_id, options in pick_options.items():
        inst = by_id[inst_id]
        own = np.asarray(inst.points, dtype=int)
        c = np.asarray(inst.centroid, dtype=float)[:2]
        h_push = push_height(heights[own], cfg)
        others = obstacle.copy()
        others[own] = False
        other_xy, other_h = pts[others, :2], heights[others]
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
                    for tilt in np.radians(cfg.tilts_deg):
                        T = push_frames(start, end, u, tool, float(tilt), arm, table_z, h_push)
                        if not np.all(reachable(arm, T)):
                            continue
                        score = float(np.cos(np.radians(offset)) * (1.0 - 0.5 * stroke / cfg.max_stroke))
                        score *= 1.0 if reaches else _NO_REACH_FACTOR
                        if ploughed.any() or tool_ploughs:
                            score *= cfg.plough_factor
                        image = _image_form(project, start, end, table_z + h_push) if project else None
                        cands.append(PushProposal(arm, inst_id, T[0], T[-1], u, stroke, score, target_arm, reaches, image))
                        shoves.append(bool(ploughed.any() or tool_ploughs))
                        break  # the least tilted reachable pose for this arm
        if not all(shoves):  # a clean push exists: no shoving
            cands = [p for p, sh in zip(cands, shoves) if not sh]
        cands.sort(key=lambda p: -p.score)
        out.extend(cands[:_PER_INSTANCE])
    return out


def push_height(heights: np.ndarray, cfg: PushProposalConfig) -> float:
    """[m] The tool's lowest point above the table when pushing an object whose points stand
    ``heights`` [m] above it: half the object's observed height (its 95th percentile, against a stray
    high point), between ``cfg.min_height`` and ``cfg.height``."""
    top = float(np.percentile(heights, 95)) if len(heights) else cfg.height
    return float(np.clip(0.5 * top, cfg.min_height, cfg.height))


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
