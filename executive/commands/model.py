"""``pgs model show|export|render``: the robot model's joint table, its files, pictures of the world."""

from __future__ import annotations

import numpy as np

from executive.commands.common import add_common, config_from_args


def cmd_show(args) -> int:
    from robot.world import description_from_config

    desc = description_from_config(config_from_args(args))
    print(f"YuMi IRB 14000 model: {desc.total_mass:.1f} kg, tools: left={desc.tools['left'].kind}, right={desc.tools['right'].kind}")
    header = (f"{'joint':<20}{'ABB axis':>9}{'lower [deg]':>13}{'upper [deg]':>13}{'vel [deg/s]':>13}"
              f"{'acc [rad/s2]':>14}{'jerk [rad/s3]':>15}")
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


def cmd_export(args) -> int:
    from robot.model import RobotModel
    from robot.world import World

    world = World.build(config_from_args(args))
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    (out / "yumi.urdf").write_text(RobotModel(world.desc).urdf)
    path = world.export(out)
    print(f"wrote {out / 'yumi.urdf'} and {path}")
    return 0


def cmd_render(args) -> int:
    from robot.render import render_world_views
    from robot.world import World

    world = World.build(config_from_args(args))
    for path in render_world_views(world, args.out):
        print(f"wrote {path}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("model", help="the robot model: joint table, export, pictures")
    msub = p.add_subparsers(dest="subcommand", metavar="SUBCOMMAND")
    q = msub.add_parser("show", help="print the joint table (limits, velocity limits)")
    add_common(q)
    q.set_defaults(func=cmd_show)
    q = msub.add_parser("export", help="write the robot URDF and the world scene.xml (standalone MJCF)")
    add_common(q, out=True, out_required=True)
    q.set_defaults(func=cmd_export)
    q = msub.add_parser("render", help="save pictures of the world at home (overhead camera, viewing camera)")
    add_common(q, out=True, out_required=True)
    q.set_defaults(func=cmd_render)
