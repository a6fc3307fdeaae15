"""Replaying a trajectory in MuJoCo to find contacts: a collision check independent of the planner's."""

from __future__ import annotations

import mujoco

from robot.world import World


def robot_contacts(world: World, traj, ignore_bodies=()) -> list[tuple[float, str, str]]:
    """Replay the arm's samples kinematically in MuJoCo; every contact involving a robot geom."""
    m, d = world.model, world.data
    world.reset()
    robot_bodies = {m.body(link.name).id for link in world.desc.links if link.shapes}
    ignore = {m.body(b).id for b in ignore_bodies}
    adr = [m.jnt_qposadr[m.joint(n).id] for n in traj.joint_names]
    out = []
    for t, q in zip(traj.t, traj.q):
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        for c in d.contact[: d.ncon]:
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            if (b1 in robot_bodies or b2 in robot_bodies) and not ({b1, b2} & ignore) and c.dist < -1e-4:
                out.append((float(t), m.geom(c.geom1).name, m.geom(c.geom2).name))
    world.reset()
    return out
