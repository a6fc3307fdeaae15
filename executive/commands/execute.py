"""``pgs execute``: run one trajectory on an arm backend and report how well the TCP tracked it."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from executive.commands.common import CommandFailed, UsageError, add_common
from executive.config import load_config


def _world(cfg, scene_path: Path | None, seed: int):
    from robot.world import World

    if scene_path is None:
        return World.build(cfg)
    try:
        from robot import scene as scene_module  # built by the scene branch; optional here
    except ImportError:
        raise UsageError("--scene needs robot.scene, which this installation does not have") from None
    try:
        scene = scene_module.load_scene(scene_path)
    except OSError as e:
        raise UsageError(f"{scene_path}: cannot read scene file ({e.strerror})") from None
    except ValueError as e:  # SceneError is a ValueError with one line naming the entry
        raise UsageError(f"{scene_path}: {e}") from None
    return scene_module.build_scene_world(cfg, scene, np.random.default_rng(seed))


def cmd_execute(args) -> int:
    from planning.trajectory import Trajectory
    from robot.backends.base import BackendError
    from robot.backends.registry import make_backend

    overrides = {"robot": {"backend": args.backend}} if args.backend else None
    cfg = load_config(args.config, overrides)
    try:
        traj = Trajectory.load(args.trajectory)
    except OSError as e:
        raise UsageError(f"{args.trajectory}: cannot read trajectory file ({e.strerror})") from None
    except (ValueError, KeyError, TypeError) as e:
        raise UsageError(f"{args.trajectory}: not a valid trajectory.json ({e})") from None
    if args.video is not None and args.video.suffix.lower() != ".mp4":
        raise UsageError(f"--video {args.video}: must name an .mp4 file")
    world = _world(cfg, args.scene, args.seed)
    backend = make_backend(cfg.robot.backend, world, cfg)
    if traj.arm not in backend.arms:
        raise UsageError(f"{args.trajectory}: arm {traj.arm!r} is not valid (valid: {', '.join(backend.arms)})")
    gap = float(np.max(np.abs(backend.q(traj.arm) - traj.q[0])))
    if gap > cfg.control.tracking.start_tolerance_rad:
        print(f"placing the {traj.arm} arm at the trajectory's first sample ({gap:.3f} rad from home)")
        backend.set_arm(traj.arm, traj.q[0])
    recorder = None
    if args.video is not None:
        from robot.backends.recorder import VideoRecorder

        recorder = VideoRecorder(backend, args.video, width=args.video_size[0], height=args.video_size[1])
    t_wall = time.perf_counter()
    t0 = backend.time_s
    try:
        backend.start(traj)
    except BackendError as e:
        raise UsageError(f"{args.trajectory}: {e}") from None
    timeout = traj.duration + cfg.control.tracking.settle_timeout_s + 1.0
    backend.run_until_idle(timeout)
    wall = time.perf_counter() - t_wall
    sim = backend.time_s - t0
    st = backend.motion(traj.arm)
    render_s = 0.0
    if recorder is not None:
        render_s = recorder.render_s
        wall -= render_s
        backend.run_for(0.3)  # a moment at rest at the end of the video
        recorder.close()
    print(f"backend {backend.name}, arm {traj.arm}: {st.phase.value} after {st.elapsed_s:.3f} s "
          f"(trajectory {traj.duration:.3f} s, {len(traj)} samples)")
    print(f"tracking error at the TCP: max {st.max_tcp_error_m * 1000:.3f} mm, final {st.tcp_error_m * 1000:.3f} mm; "
          f"max joint error {st.max_joint_error_rad * 1000:.3f} mrad")
    print(f"simulated {sim:.3f} s in {wall:.3f} s wall ({sim / max(wall, 1e-9):.1f}x real time)")
    if recorder is not None:
        print(f"wrote {recorder.path} ({recorder.frames} frames, {recorder.render_s:.1f} s rendering)")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        summary = {"backend": backend.name, "arm": traj.arm, "phase": st.phase.value, "reason": st.reason,
                   "duration_s": traj.duration, "elapsed_s": st.elapsed_s, "max_tcp_error_m": st.max_tcp_error_m,
                   "final_tcp_error_m": st.tcp_error_m, "max_joint_error_rad": st.max_joint_error_rad,
                   "sim_time_s": sim, "wall_time_s": wall, "video_render_s": render_s, "q_final": backend.q(traj.arm).tolist()}
        path = args.out / "execution.json"
        path.write_text(json.dumps(summary, indent=1))
        print(f"wrote {path}")
    if not st.succeeded:
        raise CommandFailed(f"execute: {st.reason or st.phase.value}")
    return 0


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, e.g. 640x480, got {text!r}") from None
    if w % 16 or h % 16 or not (64 <= w <= 1920 and 64 <= h <= 1080):
        raise argparse.ArgumentTypeError(f"width and height must be multiples of 16 in [64, 1920] x [64, 1080], got {text!r}")
    return w, h


def register(sub) -> None:
    from robot.backends.registry import backend_names

    p = sub.add_parser("execute", help="run a trajectory.json on an arm backend; print the tracking error")
    p.add_argument("--trajectory", type=Path, required=True, help="trajectory.json (from `pgs plan`)")
    p.add_argument("--backend", choices=backend_names(), default=None, help="arm backend (default: robot.backend in the config)")
    p.add_argument("--scene", type=Path, default=None, help="scene YAML to execute in (default: the empty world)")
    p.add_argument("--video", type=Path, default=None, help="record the motion from the viewing camera to FILE.mp4")
    p.add_argument("--video-size", type=_size, default=(640, 480), metavar="WxH", help="video size in px (multiples of 16)")
    add_common(p)
    p.add_argument("--out", type=Path, default=None, help="also write execution.json (tracking summary) here")
    p.set_defaults(func=cmd_execute)
