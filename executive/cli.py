"""The ``pgs`` command line.

Every command accepts ``--config FILE`` and ``--seed N``; commands that write files take ``--out DIR``.
Bad input ends with one line on stderr (``pgs: error: ...``) and a non-zero exit status:
2 for bad arguments, configs and files, 3 for unreachable targets and failed plans.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from executive.config import ConfigError, PgsConfig, dump_config, load_config

EXIT_BAD_INPUT = 2
EXIT_UNREACHABLE = 3


class UsageError(Exception):
    """Bad input from the user (file, flag or value); the message is one line."""


class CommandFailed(Exception):
    """An expected failure the user asked about (no IK, no path): exit 3 with the stage and reason."""


def _common(p: argparse.ArgumentParser, out: bool = False, out_required: bool = False) -> None:
    p.add_argument("--config", type=Path, default=None, help="YAML file overriding the shipped defaults")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    if out:
        p.add_argument("--out", type=Path, required=out_required, default=None if out_required else Path("out"),
                       help="output directory")


def _cfg(args) -> PgsConfig:
    return load_config(args.config)


# ------------------------------------------------------------------------------------------------
# Commands
# ------------------------------------------------------------------------------------------------
def cmd_config_show(args) -> int:
    print(dump_config(_cfg(args)), end="")
    return 0


def cmd_model_show(args) -> int:
    import numpy as np

    from robot.world import description_from_config

    cfg = _cfg(args)
    desc = description_from_config(cfg)
    print(f"YuMi IRB 14000 model: {desc.total_mass:.1f} kg, tools: left={desc.tools['left'].kind}, right={desc.tools['right'].kind}")
    header = f"{'joint':<20}{'ABB axis':>9}{'lower [deg]':>13}{'upper [deg]':>13}{'vel [deg/s]':>13}{'acc [rad/s2]':>14}{'jerk [rad/s3]':>15}"
    print(header)
    print("-" * len(header))
    for arm in ("left", "right"):
        for name in desc.arm_joints[arm]:
            j = desc.joint(name)
            print(f"{name:<20}{j.abb_axis:>9}{np.degrees(j.lower):>13.1f}{np.degrees(j.upper):>13.1f}"
                  f"{np.degrees(j.velocity):>13.0f}{j.acceleration:>14.0f}{j.jerk:>15.0f}")
    for arm in ("left", "right"):
        tool = desc.tools[arm]
        for name in tool.finger_joints:
            j = desc.joint(name)
            print(f"{name:<20}{'finger':>9}{j.lower * 1000:>10.1f} mm{j.upper * 1000:>10.1f} mm{j.velocity * 1000:>8.0f} mm/s"
                  f"   force <= {j.effort:.0f} N")
        if tool.kind == "suction":
            print(f"{tool.cup_body:<20}{'cup':>9}   radius {tool.cup_radius * 1000:.1f} mm, hold force {tool.max_hold_force:.1f} N")
    return 0


def cmd_model_export(args) -> int:
    from robot.model import RobotModel
    from robot.world import World

    cfg = _cfg(args)
    world = World.build(cfg)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    (out / "yumi.urdf").write_text(RobotModel(world.desc).urdf)
    path = world.export(out)
    print(f"wrote {out / 'yumi.urdf'} and {path}")
    return 0


def cmd_model_render(args) -> int:
    from robot.render import render_world_views
    from robot.world import World

    world = World.build(_cfg(args))
    for path in render_world_views(world, args.out):
        print(f"wrote {path}")
    return 0


# ------------------------------------------------------------------------------------------------
# Parser
# ------------------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pgs", description="Push-Grasp-Suction: clear cluttered tables with a dual-arm YuMi.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("config", help="show the effective configuration")
    csub = p.add_subparsers(dest="subcommand", metavar="SUBCOMMAND")
    q = csub.add_parser("show", help="print the effective config as YAML")
    _common(q)
    q.set_defaults(func=cmd_config_show)

    p = sub.add_parser("model", help="the robot model: joint table, export, pictures")
    msub = p.add_subparsers(dest="subcommand", metavar="SUBCOMMAND")
    q = msub.add_parser("show", help="print the joint table (limits, velocity limits)")
    _common(q)
    q.set_defaults(func=cmd_model_show)
    q = msub.add_parser("export", help="write the robot URDF and the world scene.xml (standalone MJCF)")
    _common(q, out=True, out_required=True)
    q.set_defaults(func=cmd_model_export)
    q = msub.add_parser("render", help="save pictures of the world at home (overhead camera, viewing camera)")
    _common(q, out=True, out_required=True)
    q.set_defaults(func=cmd_model_render)
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 0 if args.command is None else EXIT_BAD_INPUT
    try:
        return int(func(args) or 0)
    except (ConfigError, UsageError) as e:
        print(f"pgs: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CommandFailed as e:
        print(f"pgs: failed: {e}", file=sys.stderr)
        return EXIT_UNREACHABLE
    except BrokenPipeError:  # output piped into `head` and the like
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
