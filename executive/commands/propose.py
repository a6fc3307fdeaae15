"""``pgs propose``: perception and action proposals on a scene, written as proposals.json + proposals.png.

    pgs propose --scene FILE --out DIR      # build and settle the scene, capture the depth sensor
    pgs propose --cloud cloud.npz --out DIR # a saved cloud (key ``points``; camera.json, depth.npy,
                                            # seg.npy beside it are used when present)

The proposals come from :class:`perception.scorer.AnalyticScorer`. Pushes need to know what each arm
reaches: ``--reach ik`` (default) asks the Pinocchio IK for each candidate TCP pose (collision-free
with the robot itself, from the home pose); ``--reach none`` skips pushes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from executive.commands.common import UsageError, add_common, config_from_args


def ik_reachable(cfg):
    """``reachable(arm, T_world_tcp (N, 4, 4)) -> (N,) bool`` by the Pinocchio IK from the home pose."""
    from planning.ik import PinocchioIK
    from robot.model import RobotModel
    from robot.world import description_from_config

    robot = RobotModel(description_from_config(cfg))
    q_home = robot.compose({"left": cfg.robot.home.left, "right": cfg.robot.home.right})
    budget = cfg.planning.ik.time_budget_ms / 1000.0
    solvers = {
        arm: PinocchioIK(robot, arm, tol_position=cfg.planning.ik.tol_position, tol_rotation=cfg.planning.ik.tol_rotation,
                         time_budget_s=budget, is_valid=lambda q: not robot.in_self_collision(q))
        for arm in ("left", "right")
    }
    rng = np.random.default_rng(0)

    def reachable(arm: str, T_world_tcp: np.ndarray) -> np.ndarray:
        return np.array([solvers[arm].solve(T, q_home, rng).success for T in np.asarray(T_world_tcp)], dtype=bool)

    return reachable


def _observation_from_scene(cfg, path, seed: int):
    from perception.observation import Observation
    from perception.sensor import DepthSensor
    from robot.scene import build_scene_world, load_scene

    try:
        scene = load_scene(path, cfg)
    except (OSError, ValueError) as e:  # SceneError is a ValueError
        raise UsageError(str(e) if str(path) in str(e) else f"{path}: {e}") from None
    rng = np.random.default_rng(seed)
    world = build_scene_world(cfg, scene, rng=rng)
    with DepthSensor(world, cfg) as sensor:
        return Observation.from_capture(sensor.capture(rng=rng))


def cmd_propose(args) -> int:
    from perception.observation import Observation
    from perception.proposal_drawing import draw_proposals
    from perception.scorer import AnalyticScorer

    cfg = config_from_args(args)
    if (args.scene is None) == (args.cloud is None):
        raise UsageError("give exactly one of --scene FILE or --cloud FILE.npz")
    if args.cloud is not None:
        if not args.cloud.exists():
            raise UsageError(f"{args.cloud}: no such file")
        try:
            obs = Observation.from_cloud_file(args.cloud)
        except ValueError as e:
            raise UsageError(str(e)) from None
    else:
        if not args.scene.exists():
            raise UsageError(f"{args.scene}: no such file")
        obs = _observation_from_scene(cfg, args.scene, args.seed)
    segmentation = args.segmentation or cfg.proposals.segmentation.method
    if segmentation == "oracle" and obs.point_seg is None:
        raise UsageError("--segmentation oracle needs the simulator's ids per point (--scene, or seg.npy + 'pixels' in the cloud file)")
    scorer = AnalyticScorer(cfg, segmentation=segmentation, suction_method=args.suction)
    reachable = ik_reachable(cfg) if args.reach == "ik" else None
    props = scorer.score(obs, reachable=reachable, rng=np.random.default_rng(args.seed))
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    json_path = props.write_json(out / "proposals.json")
    top_k = cfg.proposals.draw_top_k if args.top_k is None else args.top_k
    png_path = draw_proposals(props, obs, out / "proposals.png", top_k=top_k, cup_radius=cfg.robot.suction_cup_radius,
                              pad_half_width=scorer.gripper.pad_half_width)
    t = props.timings_ms
    print(f"{len(obs.points)} points, {len(props.instances)} instances ({props.segmentation.method}), {len(props.grasps)} grasps, "
          f"{len(props.suctions)} suctions ({props.suction_method}), {len(props.pushes)} pushes in {t.get('total', 0.0):.0f} ms")
    print(f"wrote {json_path} and {png_path}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("propose", help="segmentation + grasp, suction and push proposals on a scene")
    src = p.add_argument_group("input (one of)")
    src.add_argument("--scene", type=Path, default=None, help="scene file (YAML): built, settled and captured")
    src.add_argument("--cloud", type=Path, default=None, help="cloud.npz (key 'points', world frame)")
    p.add_argument("--segmentation", choices=["depth_edges", "euclidean", "oracle"], default=None,
                   help="instance segmentation (default: config); oracle = simulator masks, for ablations")
    p.add_argument("--suction", choices=["seal", "normal_std"], default=None, help="suction score (default: config)")
    p.add_argument("--reach", choices=["ik", "none"], default="ik", help="reach test for pushes (none: no pushes)")
    p.add_argument("--top-k", type=int, default=None, help="proposals of each kind drawn (default: config)")
    add_common(p, out=True, out_required=True)
    p.set_defaults(func=cmd_propose)
