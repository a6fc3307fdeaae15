"""``pgs scene`` (build and settle a scene, capture the depth sensor) and ``pgs objects`` (the library)."""

from __future__ import annotations

import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from executive.commands.common import UsageError, add_common, config_from_args


def cmd_scene(args) -> int:
    from perception.capture import write_capture
    from perception.sensor import DepthSensor
    from PIL import Image
    from robot.scene import (compile_scene_world, export_scene_xml, load_scene, random_scene, save_scene, settle_world,
                             settled_scene)

    cfg = config_from_args(args)
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    if args.scene is not None:  # a bad file raises SceneError, a UsageError: one line, exit 2
        scene = load_scene(args.scene, cfg)
        if args.objects is not None and args.objects != len(scene.objects):
            print(f"pgs: note: --objects {args.objects} ignored: {args.scene} holds {len(scene.objects)} objects", file=sys.stderr)
    else:
        n = cfg.scene.objects if args.objects is None else args.objects
        if not 1 <= n <= 60:
            raise UsageError(f"--objects {n}: must be in [1, 60]")
        scene = random_scene(n, rng, cfg)
    t1 = time.perf_counter()
    world = compile_scene_world(cfg, scene)
    t2 = time.perf_counter()
    result = settle_world(world, rng) if scene.settle else None
    t3 = time.perf_counter()
    with DepthSensor(world) as sensor:
        capture = sensor.capture(rng=rng, noise=False if args.no_noise else None)
        rgb = sensor.render_rgb()
    t4 = time.perf_counter()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    settled = settled_scene(world)
    paths = [save_scene(settled, out / "scene.yaml"), export_scene_xml(world, out)]
    paths += write_capture(capture, out)
    Image.fromarray(rgb).save(out / "overhead.png")
    paths.append(out / "overhead.png")
    families = Counter(o.family or o.shape for o in settled.objects)
    print(f"scene: {len(settled.objects)} objects ({', '.join(f'{k} {v}' for k, v in sorted(families.items()))})")
    if result is not None:
        extra = f", dropped again: {', '.join(result.redropped)}" if result.redropped else ""
        print(f"settled: {result.sim_time_s:.2f} s simulated in {t3 - t2:.2f} s, {'at rest' if result.at_rest else 'NOT at rest'}"
              f" (fastest {result.max_speed * 1000:.1f} mm/s){extra}")
    print(f"capture: {capture.width}x{capture.height} px, {int(capture.valid.sum())} valid, cloud {len(capture.cloud)} points"
          f", noise {'on' if capture.noise else 'off'}")
    print(f"time: scene {t1 - t0:.2f} s, compile {t2 - t1:.2f} s, settle {t3 - t2:.2f} s, capture {t4 - t3:.2f} s")
    print(f"wrote {', '.join(p.name for p in paths)} in {out}")
    return 0


def cmd_objects(args) -> int:
    from robot.library import FAMILIES

    print(f"{'family':<12}{'grasp':>7}{'suction':>9}{'porous':>8}{'friction':>11}   kinds (size; mass)")
    for fam in FAMILIES:
        first = True
        for kind in fam.kinds:
            head = (f"{fam.name:<12}{'yes' if fam.graspable else 'no':>7}{'yes' if fam.suctionable else 'no':>9}"
                    f"{'yes' if fam.porous else 'no':>8}{f'{fam.friction[0]:.1f}-{fam.friction[1]:.1f}':>11}") if first else " " * 47
            print(f"{head}   {kind.name}: {kind.sizes}; {kind.mass[0] * 1000:.0f}-{kind.mass[1] * 1000:.0f} g")
            first = False
        print(f"{'':<47}   ({fam.description})")
    if args.render is not None:
        from robot.library.sheet import render_sheet

        path = render_sheet(Path(args.render) / "objects.png", np.random.default_rng(args.seed))
        print(f"wrote {path}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("scene", help="build (random, or --scene FILE) and settle a scene; capture the overhead depth sensor")
    add_common(p, out=True, out_required=True)
    p.add_argument("--objects", type=int, default=None, help="objects in a random scene (default: scene.objects, 14)")
    p.add_argument("--scene", type=Path, default=None, help="scene YAML file (INTERFACES.md) instead of a random scene")
    p.add_argument("--no-noise", action="store_true", help="ideal depth (the noise model off)")
    p.set_defaults(func=cmd_scene)
    q = sub.add_parser("objects", help="list the object library's families; --render DIR saves a picture sheet")
    add_common(q)
    q.add_argument("--render", type=Path, default=None, metavar="DIR", help="write DIR/objects.png")
    q.set_defaults(func=cmd_objects)
