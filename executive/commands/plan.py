"""``pgs plan``: IK + collision-free plan + timing of one arm to a tool pose, written as ``trajectory.json``.

The scene the planner avoids is what the depth sensor sees of ``--scene FILE`` (built and captured with
``robot.scene`` and ``perception.sensor``), or the point cloud in ``--cloud FILE.npz`` (key ``points``,
N x 3 world [m]); with neither the table is empty. Unreachable targets and failed plans exit with
status 3 and the stage (ik, plan, timing) and reason.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from executive.commands.common import CommandFailed, UsageError, add_common, config_from_args


def _floats(text: str, n: int, flag: str, sep: str | None) -> np.ndarray:
    parts = text.replace(",", " ").split() if sep is None else text.split(sep)
    try:
        values = np.array([float(p) for p in parts if p.strip()])
    except ValueError:
        raise UsageError(f"{flag} needs {n} numbers, got {text!r}") from None
    if values.shape != (n,):
        raise UsageError(f"{flag} needs {n} numbers, got {len(values)}")
    return values


def _scene_cloud(args, cfg):
    """(cloud or None, the config with the scene's table when it has one)."""
    if args.scene is not None and args.cloud is not None:
        raise UsageError("give --scene or --cloud, not both")
    if args.cloud is not None:
        try:
            with np.load(args.cloud) as f:
                if "points" not in f.files:
                    raise UsageError(f"{args.cloud}: no 'points' array (has: {', '.join(f.files) or 'nothing'})")
                points = np.asarray(f["points"], dtype=float)
        except (OSError, ValueError) as e:
            raise UsageError(f"{args.cloud}: cannot read the cloud ({e})") from None
        if points.ndim != 2 or points.shape[1] != 3:
            raise UsageError(f"{args.cloud}: 'points' must be N x 3, got shape {points.shape}")
        return points, cfg
    if args.scene is None:
        return None, cfg
    from perception.sensor import DepthSensor
    from robot.scene import build_scene_world, config_for_scene, load_scene

    try:
        scene = load_scene(args.scene, cfg)
    except OSError as e:
        raise UsageError(f"{args.scene}: cannot read scene file ({e.strerror})") from None
    cfg = config_for_scene(cfg, scene)
    world = build_scene_world(cfg, scene, rng=np.random.default_rng(args.seed))
    with DepthSensor(world, cfg) as sensor:
        capture = sensor.capture(rng=np.random.default_rng(args.seed))
    return np.asarray(capture.cloud, dtype=float), cfg


def cmd_plan(args) -> int:
    from planning.ik.seeds import home_configuration
    from planning.motion import MotionPlanner, PlanRequest
    from robot.transforms import T_from_xyz_rpy

    cfg = config_from_args(args)
    target = _floats(args.to, 6, "--to", None)
    if args.approach < 0:
        raise UsageError(f"--approach must be >= 0 m, got {args.approach}")
    cloud, cfg = _scene_cloud(args, cfg)
    planner = MotionPlanner(cfg)
    robot = planner.robot
    q_start = home_configuration(robot, cfg)
    if args.start is not None:
        q_arm = _floats(args.start, 7, "--from", ",")
        if not robot.within_limits(q_arm, args.arm, tol=1e-9):
            lim = robot.limits(args.arm)
            raise UsageError(f"--from is outside the {args.arm} arm's joint limits "
                             f"[{', '.join(f'{a:.3f}..{b:.3f}' for a, b in zip(lim.lower, lim.upper))}] rad")
        q_start[robot.q_indices(args.arm)] = q_arm
    request = PlanRequest(args.arm, q_start, target=T_from_xyz_rpy(target[:3], target[3:]), approach=args.approach,
                          cloud=cloud, retimer=args.retimer, seed=args.seed)
    result = planner.plan(request)
    if not result.success:
        raise CommandFailed(f"{result.stage}: {result.reason}")
    traj = result.trajectory
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = traj.save(out / "trajectory.json")
    ms = result.timings_ms
    print(f"wrote {path}: {len(traj)} samples, {traj.duration:.3f} s at {1 / traj.dt:.0f} Hz; "
          f"planned in {ms.get('total', 0.0):.1f} ms (ik {ms.get('ik', 0.0):.1f}, plan {ms.get('plan', 0.0):.1f}, "
          f"timing {ms.get('timing', 0.0):.1f})")
    if args.verbose:
        print(json.dumps({"request": repr(request), "timings_ms": ms}, indent=1))
    return 0


def register(sub) -> None:
    p = sub.add_parser("plan", help="IK + collision-free plan + timing of one arm to a tool pose (trajectory.json)")
    add_common(p, out=True, out_required=True)
    p.add_argument("--arm", choices=("left", "right"), required=True, help="the arm to move")
    p.add_argument("--to", required=True, metavar='"x y z roll pitch yaw"',
                   help="target TCP pose in world [m, rad] (extrinsic roll-pitch-yaw); top-down: roll = pi")
    p.add_argument("--from", dest="start", default=None, metavar="q1,...,q7",
                   help="start joints of the arm [rad] (kinematic order 1,2,7,3,4,5,6; default: home)")
    p.add_argument("--scene", type=Path, default=None, help="scene file (YAML): the planner avoids what the sensor sees of it")
    p.add_argument("--cloud", type=Path, default=None, help="scene point cloud (.npz with 'points', N x 3 world [m])")
    p.add_argument("--approach", type=float, default=0.0,
                   help="pre-pose offset [m] back along the tool z; the last part is a straight line (default 0)")
    p.add_argument("--retimer", choices=("toppra", "ruckig"), default=None, help="timing (default from the config)")
    p.add_argument("--verbose", action="store_true", help="print the request and the stage timings")
    p.set_defaults(func=cmd_plan)
