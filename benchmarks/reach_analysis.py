"""Reach analysis of the YuMi model over the table: which arm reaches which (x, y) with a top-down tool.

Top-down tool poses (``rpy = [pi, 0, yaw]``, TCP 3 cm above the table top, two yaws) and tilted push
poses (tool leaning 30/60 deg outward, TCP 3 cm up) are solved on a grid with the Pinocchio IK, each
collision-free with the body. The result sizes the shipped table: a centre band both arms reach, one
band per arm, and outer strips only a tilted push reaches.

    python benchmarks/reach_analysis.py [--step 0.025] [--out docs]

Writes ``docs/reach_map.png`` and ``benchmarks/results/reach_analysis.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from executive.config import load_config  # noqa: E402
from planning.ik import PinocchioIK  # noqa: E402
from robot.model import RobotModel  # noqa: E402
from robot.transforms import make_T, rpy_to_matrix  # noqa: E402
from robot.world import description_from_config  # noqa: E402

TCP_HEIGHT = 0.03  # [m] above the table top
SHOULDER_XY = {"left": np.array([0.05, 0.07]), "right": np.array([0.05, -0.07])}


def tilted_pose(x: float, y: float, tilt: float, arm: str) -> np.ndarray:
    """Tool z tilted by ``tilt`` from straight down, leaning away from the arm's shoulder."""
    u = np.array([x, y]) - SHOULDER_XY[arm]
    u /= np.linalg.norm(u)
    z = np.array([np.sin(tilt) * u[0], np.sin(tilt) * u[1], -np.cos(tilt)])
    xa = np.array([-u[1], u[0], 0.0])
    return make_T(np.column_stack([xa, np.cross(z, xa), z]), [x, y, TCP_HEIGHT])


def _solve_row(args):
    arm, x, ys, seed = args
    cfg = load_config()
    robot = RobotModel(description_from_config(cfg))
    q_home = robot.compose({"left": cfg.robot.home.left, "right": cfg.robot.home.right})
    ik = PinocchioIK(robot, arm, time_budget_s=0.03, is_valid=lambda q: not robot.in_self_collision(q))
    rng = np.random.default_rng(seed)
    top, push = [], []
    for y in ys:
        ok_top = any(ik.solve(make_T(rpy_to_matrix([np.pi, 0.0, yaw]), [x, y, TCP_HEIGHT]), q_home, rng).success
                     for yaw in (0.0, np.pi / 2))
        ok_push = ok_top or any(ik.solve(tilted_pose(x, y, np.radians(t), arm), q_home, rng).success for t in (30.0, 60.0))
        top.append(ok_top)
        push.append(ok_push)
    return arm, x, top, push


def analyse(step: float, workers: int) -> dict:
    xs = np.round(np.arange(0.0, 0.70 + 1e-9, step), 4)
    ys = np.round(np.arange(-0.80, 0.80 + 1e-9, step), 4)
    jobs = [(arm, float(x), ys.tolist(), 1000 * i + k) for k, arm in enumerate(("left", "right")) for i, x in enumerate(xs)]
    grids = {arm: {"top": np.zeros((len(xs), len(ys)), bool), "push": np.zeros((len(xs), len(ys)), bool)} for arm in ("left", "right")}
    t0 = time.time()
    with ProcessPoolExecutor(workers) as pool:
        for n, (arm, x, top, push) in enumerate(pool.map(_solve_row, jobs), 1):
            i = int(np.argmin(np.abs(xs - x)))
            grids[arm]["top"][i], grids[arm]["push"][i] = top, push
            print(f"\r{n}/{len(jobs)} rows ({time.time() - t0:.0f} s)", end="", flush=True)
    print()
    return {"xs": xs, "ys": ys, "grids": grids}


def bands_at(result: dict, x: float) -> dict:
    """y-intervals at one x: both arms top-down, left only, right only, push only."""
    xs, ys, g = result["xs"], result["ys"], result["grids"]
    i = int(np.argmin(np.abs(xs - x)))
    lt, rt = g["left"]["top"][i], g["right"]["top"][i]
    lp, rp = g["left"]["push"][i], g["right"]["push"][i]

    def span(mask):
        return [float(ys[mask].min()), float(ys[mask].max())] if mask.any() else None

    return {"x": float(xs[i]), "both_top_down": span(lt & rt), "left_only": span(lt & ~rt), "right_only": span(rt & ~lt),
            "push_only": span((lp | rp) & ~lt & ~rt)}


def draw(result: dict, cfg, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    xs, ys, g = result["xs"], result["ys"], result["grids"]
    lt, rt = g["left"]["top"], g["right"]["top"]
    push = (g["left"]["push"] | g["right"]["push"]) & ~lt & ~rt
    img = np.ones((len(xs), len(ys), 3))
    img[push] = (0.85, 0.85, 0.85)
    img[lt & ~rt] = (0.55, 0.75, 1.0)
    img[rt & ~lt] = (1.0, 0.65, 0.55)
    img[lt & rt] = (0.6, 0.9, 0.6)
    step = float(xs[1] - xs[0])
    fig, ax = plt.subplots(figsize=(9, 4.6))
    # Top view, robot at the bottom: x up the page, +y (the robot's left) to the left.
    ax.imshow(img, origin="lower", extent=[ys[0] - step / 2, ys[-1] + step / 2, xs[0] - step / 2, xs[-1] + step / 2],
              interpolation="nearest")
    t = cfg.world.table
    (x0, x1), (y0, y1) = t.x_range, t.y_range
    ax.add_patch(Rectangle((y0, x0), y1 - y0, x1 - x0, fill=False, lw=2, ec="k", label="table (clearing area)"))
    ax.add_patch(Rectangle((-0.1997, -0.36), 0.3994, 0.36 + 0.135, fc="0.4", ec="k", label="YuMi body"))
    d = cfg.world.dropoff
    for arm in ("left", "right"):
        cx, cy = getattr(d, arm)
        bx, by, _ = d.bin_size
        ax.add_patch(Rectangle((cy - by / 2, cx - bx / 2), by, bx, fc="none", ec="purple", lw=1.5, ls="--"))
        ax.text(cy, cx, f"drop\n{arm}", ha="center", va="center", fontsize=7, color="purple")
    handles = [Rectangle((0, 0), 1, 1, fc=c) for c in [(0.6, 0.9, 0.6), (0.55, 0.75, 1.0), (1.0, 0.65, 0.55), (0.85, 0.85, 0.85)]]
    ax.legend(handles + [Rectangle((0, 0), 1, 1, fill=False, ec="k", lw=2)],
              ["both arms (top-down)", "left arm only (suction)", "right arm only (gripper)", "tilted push only", "table"],
              loc="lower left", fontsize=7, framealpha=0.9)
    ax.set_xlabel("world y [m]   (<- robot's left | robot's right ->)")
    ax.set_ylabel("world x [m] (away from the robot)")
    ax.set_title(f"YuMi reach at TCP height {TCP_HEIGHT * 100:.0f} cm over the table (grid {step * 100:.1f} cm)")
    ax.set_xlim(ys[-1] + step / 2, ys[0] - step / 2)
    ax.set_ylim(-0.38, xs[-1] + step / 2)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--step", type=float, default=0.025, help="grid step [m]")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "docs")
    args = ap.parse_args()
    cfg = load_config()
    result = analyse(args.step, args.workers)
    draw(result, cfg, args.out / "reach_map.png")
    t = cfg.world.table
    summary = {
        "command": "python benchmarks/reach_analysis.py --step %g" % args.step,
        "tcp_height_m": TCP_HEIGHT,
        "table": {"size": list(t.size), "center": list(t.center)},
        "bands": [bands_at(result, x) for x in (t.x_range[0] + 0.05, t.center[0], t.x_range[1] - 0.05)],
        "fraction_of_table": {},
    }
    xs, ys, g = result["xs"], result["ys"], result["grids"]
    inside = (xs[:, None] >= t.x_range[0]) & (xs[:, None] <= t.x_range[1]) & (ys[None, :] >= t.y_range[0]) & (ys[None, :] <= t.y_range[1])
    lt, rt = g["left"]["top"], g["right"]["top"]
    push = (g["left"]["push"] | g["right"]["push"]) & ~lt & ~rt
    n = inside.sum()
    summary["fraction_of_table"] = {
        "both_top_down": round(float((inside & lt & rt).sum() / n), 3),
        "left_only": round(float((inside & lt & ~rt).sum() / n), 3),
        "right_only": round(float((inside & rt & ~lt).sum() / n), 3),
        "push_only": round(float((inside & push).sum() / n), 3),
        "unreachable": round(float((inside & ~lt & ~rt & ~push).sum() / n), 3),
    }
    res = ROOT / "benchmarks" / "results"
    res.mkdir(parents=True, exist_ok=True)
    (res / "reach_analysis.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))
    print(f"wrote {args.out / 'reach_map.png'}")


if __name__ == "__main__":
    main()
