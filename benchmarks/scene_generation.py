"""Time to generate, settle and capture a random cluttered scene (default 20 objects).

Per run (seed ``seed + k``): draw the objects and their drop poses (``random_scene``), compile the
MuJoCo world (``compile_scene_world``), settle it (``settle_world``), open the depth sensor (one
``mujoco.Renderer``, GL context included) and take one noisy full-resolution capture (depth,
segmentation, back-projection, crop, farthest point sampling to 16,384 points). The first run also
pays for the one-time EGL start-up and is reported apart; the target (< 3 s) is for the median of
the others. Process start-up and imports are not counted.

    python benchmarks/scene_generation.py [--objects 20] [--runs 6] [--seed 0] [--out benchmarks/results]

Writes ``<out>/scene_generation.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")

from executive.config import load_config  # noqa: E402
from perception.sensor import DepthSensor  # noqa: E402
from robot.scene import compile_scene_world, random_scene, settle_world  # noqa: E402

STAGES = ("generate", "compile", "settle", "sensor", "capture")
TARGET_S = 3.0


def run_once(cfg, n: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    t = [time.perf_counter()]
    scene = random_scene(n, rng, cfg)
    t.append(time.perf_counter())
    world = compile_scene_world(cfg, scene)
    t.append(time.perf_counter())
    result = settle_world(world, rng)
    t.append(time.perf_counter())
    sensor = DepthSensor(world)
    t.append(time.perf_counter())
    capture = sensor.capture(rng=rng)
    t.append(time.perf_counter())
    sensor.close()
    times = {s: t[i + 1] - t[i] for i, s in enumerate(STAGES)}
    times["total"] = t[-1] - t[0]
    return {"seed": seed, "times_s": {k: round(v, 4) for k, v in times.items()}, "settle_sim_s": round(result.sim_time_s, 3),
            "at_rest": result.at_rest, "redropped": list(result.redropped), "cloud_points": int(len(capture.cloud)),
            "geoms": int(world.model.ngeom), "meshes": int(world.model.nmesh)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--objects", type=int, default=20)
    ap.add_argument("--runs", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = ap.parse_args()
    cfg = load_config()
    load_before = os.getloadavg()
    runs = [run_once(cfg, args.objects, args.seed + k) for k in range(args.runs)]
    load_after = os.getloadavg()
    warm = runs[1:] or runs
    med = {s: float(np.median([r["times_s"][s] for r in warm])) for s in (*STAGES, "total")}
    worst = max(r["times_s"]["total"] for r in warm)
    w, h = cfg.world.camera.resolution
    print(f"{args.objects}-object scenes, {w}x{h} px capture, {args.runs} runs (seeds {args.seed}..{args.seed + args.runs - 1})")
    print(f"{'seed':>5}" + "".join(f"{s:>10}" for s in (*STAGES, "total")) + f"{'sim [s]':>9}  at rest")
    for r in runs:
        print(f"{r['seed']:>5}" + "".join(f"{r['times_s'][s]:>10.3f}" for s in (*STAGES, "total"))
              + f"{r['settle_sim_s']:>9.2f}  {r['at_rest']}" + (f"  re-dropped {', '.join(r['redropped'])}" if r["redropped"] else ""))
    print(f"median (runs after the first): " + ", ".join(f"{s} {med[s]:.3f} s" for s in (*STAGES, "total")))
    verdict = "meets" if med["total"] < TARGET_S else "MISSES"
    print(f"median total {med['total']:.2f} s, worst {worst:.2f} s: {verdict} the {TARGET_S:.0f} s target "
          f"(first run, with EGL start-up: {runs[0]['times_s']['total']:.2f} s)")
    print(f"machine: {os.cpu_count()} cores, load average {load_before[0]:.2f} before, {load_after[0]:.2f} after "
          "(shared with other developers: times are inflated by their load)")
    args.out.mkdir(parents=True, exist_ok=True)
    out = args.out / "scene_generation.json"
    out.write_text(json.dumps({
        "command": "python benchmarks/scene_generation.py " + " ".join(sys.argv[1:]),
        "objects": args.objects, "resolution": [w, h], "cloud_points": cfg.sensor.cloud_points,
        "target_s": TARGET_S, "median_s": {k: round(v, 4) for k, v in med.items()}, "worst_total_s": round(worst, 4),
        "first_run_total_s": runs[0]["times_s"]["total"], "meets_target": med["total"] < TARGET_S,
        "machine": {"cpus": os.cpu_count(), "load_avg_1min_before": round(load_before[0], 2),
                    "load_avg_1min_after": round(load_after[0], 2), "python": platform.python_version(),
                    "note": "2 shared cores, other developers' jobs running at the same time"},
        "runs": runs,
    }, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
