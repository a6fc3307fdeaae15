"""``proposals.png``: the best grasps, suctions and pushes drawn over the depth image, or over a top-down
rendering of the cloud when there is no depth image (image right = world -y, image down = world -x,
as the overhead camera sees the table)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from perception.observation import Observation  # noqa: E402

#: Pixels per metre of the top-down rendering when there is no camera (1 mm pixels).
_TOPDOWN_PX_PER_M = 1000.0


def draw_proposals(proposals, obs: Observation, path: str | Path, top_k: int = 15, cup_radius: float = 0.01,
                   pad_half_width: float = 0.0106) -> Path:
    """Save the picture; ``proposals`` is a :class:`perception.scorer.Proposals`.

    Grasps: the two pads (lines across the closing axis) joined by the closing axis, green by score;
    suctions: the cup circle, blue by score; pushes: red arrows from the tool's start to its end;
    instances: their id at the centroid.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if obs.has_camera and obs.depth is not None:
        to_px = obs.project
        depth = np.asarray(obs.depth, dtype=float)
        valid = depth > 0
        d_cloud = (np.asarray(obs.points) - np.asarray(obs.T_world_camera)[:3, 3]) @ np.asarray(obs.T_world_camera)[:3, 2]
        vmin, vmax = (np.percentile(d_cloud, [0.5, 99.5]) if len(d_cloud) else (0.0, 1.0))
        background = np.where(valid, depth, np.nan)
        # Show the part of the image the cloud covers (the table), not the robot and the bins.
        uv = obs.project(np.asarray(obs.points))
        cols = np.clip(uv[:, 0], 0, depth.shape[1] - 1)
        rows = np.clip(uv[:, 1], 0, depth.shape[0] - 1)
        box = (int(cols.min()) - 5, int(cols.max()) + 6, int(rows.max()) + 6, int(rows.min()) - 5)  # x0, x1, y bottom, y top
        cmap = "gray_r"
    else:
        # A top-down height image of the cloud, 1 mm pixels, oriented as the overhead camera sees it.
        pts = np.asarray(obs.points)
        hi = pts[:, :2].max(axis=0) + 0.01
        lo = pts[:, :2].min(axis=0) - 0.01

        def to_px(p):
            p = np.asarray(p, dtype=float)
            return np.stack([(hi[1] - p[..., 1]) * _TOPDOWN_PX_PER_M, (hi[0] - p[..., 0]) * _TOPDOWN_PX_PER_M], axis=-1)

        w, h = int(np.ceil((hi[1] - lo[1]) * _TOPDOWN_PX_PER_M)), int(np.ceil((hi[0] - lo[0]) * _TOPDOWN_PX_PER_M))
        uv = np.clip(to_px(pts).astype(int), 0, [w - 1, h - 1])
        background = np.full((h, w), np.nan)
        order = np.argsort(pts[:, 2])  # higher points drawn last
        r = 2  # splat radius [px]
        for du in range(-r, r + 1):
            for dv in range(-r, r + 1):
                background[np.clip(uv[order, 1] + dv, 0, h - 1), np.clip(uv[order, 0] + du, 0, w - 1)] = pts[order, 2]
        vmin, vmax = -0.03, max(0.05, float(np.nanpercentile(background, 99.5)))
        box = (0, w, h, 0)
        cmap = "gray"
    width_px, height_px = box[1] - box[0], box[2] - box[3]
    fig, ax = plt.subplots(figsize=(12, max(12 * height_px / max(width_px, 1), 3)), dpi=100)
    cm = plt.get_cmap(cmap).with_extremes(bad="black")
    ax.imshow(background, cmap=cm, vmin=vmin, vmax=vmax, interpolation="nearest")
    ax.set_xlim(box[0], box[1])
    ax.set_ylim(box[2], box[3])
    g, s = proposals.grasps, proposals.suctions
    cmap_g, cmap_s = plt.get_cmap("summer_r"), plt.get_cmap("winter")
    segs, colors = [], []
    for i in range(min(top_k, len(g))):
        T, half = g.T_world_tcp[i], g.width[i] / 2
        X, Y, c = T[:3, 0], T[:3, 1], T[:3, 3]
        pad = [c + sy * half * Y + sx * pad_half_width * X for sy in (-1, 1) for sx in (-1, 1)]
        uv = to_px(np.array(pad))
        segs += [uv[[0, 1]], uv[[2, 3]], to_px(np.array([c - half * Y, c + half * Y]))]
        colors += [cmap_g(g.score[i])] * 3
    if segs:
        ax.add_collection(LineCollection(segs, colors=colors, linewidths=2.0))
    for i in range(min(top_k, len(s))):
        T = s.T_world_tcp[i]
        c, X = T[:3, 3], T[:3, 0]
        uv = to_px(np.array([c, c + cup_radius * X]))
        r = float(np.linalg.norm(uv[1] - uv[0]))
        ax.add_patch(Circle(tuple(uv[0]), r, fill=False, color=cmap_s(s.score[i]), linewidth=1.5))
    for p in proposals.pushes[:top_k]:
        a, b = to_px(np.array([p.T_start[:3, 3], p.T_end[:3, 3]]))
        ax.annotate("", xy=tuple(b), xytext=tuple(a), arrowprops=dict(arrowstyle="->", color="red", lw=2.0))
        ax.text(a[0], a[1], p.arm[0].upper(), color="red", fontsize=9)
    for inst in proposals.instances:
        uv = to_px(np.asarray(inst.centroid))
        ax.text(uv[0], uv[1], str(inst.id), color="yellow", fontsize=8, ha="center", va="center")
    ax.set_title(f"{len(g)} grasps (green), {len(s)} suctions (blue), {len(proposals.pushes)} pushes (red), "
                 f"{len(proposals.instances)} instances; best {top_k} of each drawn")
    ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
