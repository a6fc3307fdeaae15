"""Benchmark of the analytic proposals on cluttered 16,384-point scenes (target: under 1 s a scene).

Scenes (``--source``): ``sim``: random 20-object scenes of the object library, dropped and settled
in MuJoCo and captured by the depth sensor with its noise model (robot.scene, perception.sensor);
``synthetic``: random boxes, cylinders and pens ray cast by the configured camera with 0.5 mm depth
noise (perception.synthetic_view). The :class:`~perception.scorer.AnalyticScorer` proposes grasps,
suctions, instances and pushes, with the reach bands of CONTRACTS.md as the injected reach test
(top-down: both arms |y| < 0.28 m, the left arm alone y in [0.28, 0.53], the right alone y in
[-0.53, -0.28]; tilted push tools to |y| < 0.70; x in [0.15, 0.50] m). Only ``score`` is timed.
Segmentation is scored against the simulator's masks: the share of objects that are exactly one
instance holding no other object's points, objects split in several, and instances mixing objects.

    python benchmarks/proposals.py [--source sim] [--scenes 10] [--objects 20] [--repeats 3]

Writes ``benchmarks/results/proposals.json``: per-stage median / p90 / max times [ms], counts, the
segmentation scores and the machine (with its load: the development machine is shared).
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
import trimesh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from executive.config import load_config  # noqa: E402
from perception.scorer import AnalyticScorer  # noqa: E402
from perception.synthetic_view import overhead_observation  # noqa: E402


def band_reach(arm: str, T: np.ndarray) -> np.ndarray:
    """The reach bands of CONTRACTS.md for a tool 3 cm over the table; a tool tilted outward (a push)
    also reaches the outer strips out to the table edge."""
    T = np.asarray(T)
    x, y = T[:, 0, 3], T[:, 1, 3]
    tilted = T[:, 2, 2] > -np.cos(np.radians(15.0))
    outer = np.where(tilted, 0.70, 0.53)
    ok_x = (x >= 0.15) & (x <= 0.50)
    if arm == "left":
        return ok_x & (y >= -0.28) & (y <= outer)
    return ok_x & (y <= 0.28) & (y >= -outer)


def random_scene(rng: np.random.Generator, n: int, table_x, table_y) -> list[trimesh.Trimesh]:
    """``n`` objects at random on the table without overlaps (footprint circles 5 mm apart)."""
    meshes, placed = [], []
    tries = 0
    while len(meshes) < n and tries < 5000:
        tries += 1
        kind = rng.choice(["cube", "flat", "standing", "lying", "pen"], p=[0.3, 0.25, 0.15, 0.15, 0.15])
        yaw = rng.uniform(0, np.pi)
        if kind == "cube":
            s = rng.uniform(0.025, 0.045, 3)
            m, r = trimesh.creation.box(extents=s), 0.5 * np.hypot(s[0], s[1])
            z = s[2] / 2
        elif kind == "flat":
            s = np.array([rng.uniform(0.06, 0.12), rng.uniform(0.05, 0.09), rng.uniform(0.015, 0.04)])
            m, r, z = trimesh.creation.box(extents=s), 0.5 * np.hypot(s[0], s[1]), s[2] / 2
        elif kind == "standing":
            rad, h = rng.uniform(0.015, 0.035), rng.uniform(0.04, 0.10)
            m, r, z = trimesh.creation.cylinder(radius=rad, height=h, sections=24), rad, h / 2
        else:
            rad, length = (rng.uniform(0.004, 0.006), rng.uniform(0.10, 0.15)) if kind == "pen" else (rng.uniform(0.015, 0.03), rng.uniform(0.06, 0.12))
            m = trimesh.creation.cylinder(radius=rad, height=length, sections=24)
            m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
            r, z = 0.5 * np.hypot(length, 2 * rad), rad
        xy = np.array([rng.uniform(table_x[0] + r, table_x[1] - r), rng.uniform(table_y[0] + r, table_y[1] - r)])
        if any(np.linalg.norm(xy - q) < r + rq + 0.005 for q, rq in placed):
            continue
        T = trimesh.transformations.rotation_matrix(yaw, [0, 0, 1])
        T[:3, 3] = [xy[0], xy[1], z]
        m.apply_transform(T)
        meshes.append(m)
        placed.append((xy, r))
    return meshes


def sim_scenes(cfg, n_scenes: int, n_objects: int, rng: np.random.Generator):
    """Observations of settled random scenes captured by the depth sensor (needs robot.scene)."""
    from perception.observation import Observation
    from perception.sensor import DepthSensor
    from robot.scene import build_scene_world, random_scene as library_scene

    for _ in range(n_scenes):
        scene = library_scene(n_objects, rng, cfg)
        world = build_scene_world(cfg, scene, rng=rng)
        with DepthSensor(world, cfg) as sensor:
            cap = sensor.capture(rng=rng)
        yield len(scene.objects), Observation.from_capture(cap)


def synthetic_scenes(cfg, n_scenes: int, n_objects: int, rng: np.random.Generator):
    cam, table = cfg.world.camera, cfg.world.table
    for _ in range(n_scenes):
        meshes = random_scene(rng, n_objects, table.x_range, table.y_range)
        yield len(meshes), overhead_observation(meshes, cam.position, cam.fovy_deg, cam.resolution, table.x_range,
                                                table.y_range, 16384, rng, noise=cam.noise.depth_std)


def segmentation_scores(seg, point_seg) -> dict[str, int]:
    """Objects exactly one pure instance, objects split, instances mixing objects (vs the oracle ids)."""
    exact = split = 0
    objects = np.unique(point_seg[point_seg >= 2])
    for k in objects:
        insts = np.unique(seg.labels[(point_seg == k) & (seg.labels >= 0)])
        split += len(insts) > 1
        exact += len(insts) == 1 and set(np.unique(point_seg[seg.labels == insts[0]]).tolist()) <= {1, int(k)}
    mixed = sum(len(set(np.unique(point_seg[i.points]).tolist()) - {0, 1}) > 1 for i in seg.instances)
    return {"objects": int(len(objects)), "exact": int(exact), "split": int(split), "mixed_instances": int(mixed)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", choices=["sim", "synthetic"], default="sim")
    ap.add_argument("--scenes", type=int, default=10)
    ap.add_argument("--objects", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = ap.parse_args(argv)
    cfg = load_config()
    scorer = AnalyticScorer(cfg)
    rng = np.random.default_rng(args.seed)
    scenes = (sim_scenes if args.source == "sim" else synthetic_scenes)(cfg, args.scenes, args.objects, rng)
    stages: dict[str, list[float]] = {}
    counts = {"points": [], "instances": [], "objects": [], "grasps": [], "suctions": [], "pushes": []}
    seg_total = {"objects": 0, "exact": 0, "split": 0, "mixed_instances": 0}
    load_start = os.getloadavg()[0]
    for k, (n_obj, obs) in enumerate(scenes):
        for rep in range(args.repeats):
            t = time.perf_counter()
            props = scorer.score(obs, reachable=band_reach, rng=np.random.default_rng(rep))
            wall = (time.perf_counter() - t) * 1000
            for name, v in props.timings_ms.items():
                stages.setdefault(name, []).append(v)
            stages.setdefault("wall", []).append(wall)
        for key, v in segmentation_scores(props.segmentation, obs.point_seg).items():
            seg_total[key] += v
        for key, v in (("points", len(obs.points)), ("objects", n_obj), ("instances", len(props.instances)),
                       ("grasps", len(props.grasps)), ("suctions", len(props.suctions)), ("pushes", len(props.pushes))):
            counts[key].append(v)
        print(f"scene {k}: {n_obj} objects, {len(props.instances)} instances, {len(props.grasps)} grasps, "
              f"{len(props.suctions)} suctions, {len(props.pushes)} pushes, {np.median(stages['wall'][-args.repeats:]):.0f} ms")
    result = {
        "what": f"AnalyticScorer.score on {args.source} 16,384-point scenes, band reach model (see the script's doc)",
        "source": args.source, "scenes": args.scenes, "objects_per_scene": args.objects, "repeats": args.repeats,
        "seed": args.seed, "target_ms": 1000,
        "time_ms": {k: {"median": round(float(np.median(v)), 1), "p90": round(float(np.percentile(v, 90)), 1),
                        "max": round(float(np.max(v)), 1)} for k, v in stages.items()},
        "counts_mean": {k: round(float(np.mean(v)), 1) for k, v in counts.items()},
        "segmentation": seg_total | {"exact_share": round(seg_total["exact"] / max(seg_total["objects"], 1), 3)},
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                    "load_avg_1m": [round(load_start, 2), round(os.getloadavg()[0], 2)],
                    "note": "shared 2-core development machine with other developers' jobs running: times are inflated"},
    }
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / ("proposals.json" if args.source == "sim" else f"proposals_{args.source}.json")
    path.write_text(json.dumps(result, indent=1))
    print(json.dumps({k: result[k] for k in ("time_ms", "segmentation", "counts_mean")}, indent=1))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
