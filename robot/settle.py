"""Settling a dropped scene in MuJoCo until every object is at rest.

Only the objects move (the arms hold home on their servos and are put back at home exactly at the
end); the step runs without the no-slip pass, which only matters for grasps. A round ends when every
object has been slower than ``rest_speed`` [m/s] and ``rest_angular_speed`` [rad/s] for
``rest_time`` [s] (after ``min_time``), or at ``max_time``. An object that ended off the table is
dropped again over a free, reachable spot (positions from the generator passed in) and the scene
settles once more, at most ``redrop_rounds`` times. The settled poses become the world's initial
state: ``qpos0``, the ``home`` keyframe and the spec's bodies, so ``World.reset`` and an exported
``scene.xml`` start from them.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from executive.config import SceneConfig, TableConfig
from robot.placement import inside_table, sample_free_xy
from robot.world import World


#: [s] time constant of the viscous damping of objects while settling (terminal speed g * tau).
DAMPING_TIME = 0.15
LINEAR_DAMPING_SCALE = 1.0


@dataclass(frozen=True)
class SettleResult:
    """How settling went: simulated time [s], steps, whether the last round ended at rest, the
    objects dropped again (by name, per drop), rounds, and the fastest object at the end [m/s]."""

    sim_time_s: float
    steps: int
    at_rest: bool
    redropped: tuple[str, ...]
    rounds: int
    max_speed: float


def _object_dofs(world: World) -> tuple[list[str], np.ndarray, np.ndarray]:
    m = world.model
    names, qadr, dadr = [], [], []
    for name, rec in world.objects.items():
        j = m.body_jntadr[m.body(rec.body).id]
        names.append(name)
        qadr.append(m.jnt_qposadr[j])
        dadr.append(m.jnt_dofadr[j])
    return names, np.array(qadr, dtype=int), np.array(dadr, dtype=int)


def object_speeds(world: World) -> tuple[np.ndarray, np.ndarray]:
    """(n,) linear [m/s] and (n,) angular [rad/s] speed of each object."""
    _, _, dadr = _object_dofs(world)
    if len(dadr) == 0:
        return np.zeros(0), np.zeros(0)
    v = world.data.qvel[dadr[:, None] + np.arange(6)]
    return np.linalg.norm(v[:, :3], axis=1), np.linalg.norm(v[:, 3:], axis=1)


def object_world_aabbs(world: World) -> dict[str, np.ndarray]:
    """(2, 3) world-axis bounds [m] of each object (over its geoms), at the current state."""
    m, d = world.model, world.data
    out = {}
    for name, rec in world.objects.items():
        bid = m.body(rec.body).id
        geoms = np.flatnonzero(m.geom_bodyid == bid)
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for g in geoms:
            R = d.geom_xmat[g].reshape(3, 3)
            c = d.geom_xpos[g] + R @ m.geom_aabb[g, :3]
            h = np.abs(R) @ m.geom_aabb[g, 3:]
            lo, hi = np.minimum(lo, c - h), np.maximum(hi, c + h)
        out[name] = np.array([lo, hi])
    return out


def off_table(world: World, table: TableConfig) -> list[str]:
    """Objects whose centre is outside the table's rectangle or below its top."""
    out = []
    for name, rec in world.objects.items():
        p = world.data.xpos[world.model.body(rec.body).id]
        if p[2] < -0.002 or not inside_table(p[:2], table, 0.0):
            out.append(name)
    return out


def _redrop(world: World, name: str, rng: np.random.Generator, table: TableConfig, scene_cfg: SceneConfig) -> None:
    m, d = world.model, world.data
    names, qadr, dadr = _object_dofs(world)
    i = names.index(name)
    boxes = object_world_aabbs(world)
    own = boxes[name] - d.xpos[m.body(world.objects[name].body).id]  # bounds relative to the centre
    xy = sample_free_xy(rng, table, scene_cfg)
    lo, hi = own[0][:2] + xy, own[1][:2] + xy
    base = max([b[1, 2] for n, b in boxes.items() if n != name and np.all(b[0, :2] <= hi) and np.all(lo <= b[1, :2])], default=0.0)
    d.qpos[qadr[i]:qadr[i] + 3] = [xy[0], xy[1], base + scene_cfg.drop_clearance - own[0][2]]
    d.qvel[dadr[i]:dadr[i] + 6] = 0.0
    mujoco.mj_forward(m, d)


def _run_round(world: World, cfg, dadr: np.ndarray) -> tuple[int, bool, float]:
    m, d = world.model, world.data
    dt = m.opt.timestep
    chunk = max(1, int(round(0.01 / dt)))
    t0, still, steps = d.time, 0.0, 0
    lin = np.zeros(0)
    while d.time - t0 < cfg.max_time:
        for _ in range(chunk):
            mujoco.mj_step(m, d)
        steps += chunk
        if d.time - t0 < cfg.min_time or len(dadr) == 0:
            continue
        v = d.qvel[dadr[:, None] + np.arange(6)]
        lin, ang = np.linalg.norm(v[:, :3], axis=1), np.linalg.norm(v[:, 3:], axis=1)
        if np.all(lin < cfg.rest_speed) and np.all(ang < cfg.rest_angular_speed):
            still += chunk * dt
            if still >= cfg.rest_time - 1e-12:
                return steps, True, float(lin.max())
        else:
            still = 0.0
    return steps, False, float(lin.max()) if len(lin) else 0.0


def _add_settling_damping(world: World, dadr: np.ndarray, tau: float) -> None:
    """Viscous damping of each object's free joint with time constant ``tau`` [s] (mass- and
    inertia-proportional), which stands in for rolling resistance and ends bouncing early."""
    m = world.model
    for rec, a in zip(world.objects.values(), dadr):
        bid = m.body(rec.body).id
        m.dof_damping[a:a + 3] = LINEAR_DAMPING_SCALE * m.body_mass[bid] / tau
        m.dof_damping[a + 3:a + 6] = m.body_inertia[bid] / tau


def settle(world: World, scene_cfg: SceneConfig, table: TableConfig, rng: np.random.Generator) -> SettleResult:
    """Drop and settle the objects of ``world`` in place (see the module docstring)."""
    cfg = scene_cfg.settle
    m, d = world.model, world.data
    names, qadr, dadr = _object_dofs(world)
    saved = (m.opt.timestep, m.opt.noslip_iterations, m.dof_damping.copy())
    m.opt.timestep, m.opt.noslip_iterations = cfg.timestep, 0
    _add_settling_damping(world, dadr, DAMPING_TIME)
    steps, rounds, redropped = 0, 0, []
    try:
        while True:
            n, at_rest, vmax = _run_round(world, cfg, dadr)
            steps += n
            rounds += 1
            fallen = off_table(world, table)
            if not fallen or rounds > cfg.redrop_rounds:
                break
            for name in fallen:
                _redrop(world, name, rng, table, scene_cfg)
                redropped.append(name)
        sim_time = float(d.time)
    finally:
        m.opt.timestep, m.opt.noslip_iterations = saved[:2]
        m.dof_damping[:] = saved[2]
    _commit_state(world, qadr)
    return SettleResult(sim_time, steps, at_rest, tuple(redropped), rounds, vmax)


def _commit_state(world: World, qadr: np.ndarray) -> None:
    """Arms back at home, everything at rest, time 0; the settled object poses become the initial state."""
    m, d = world.model, world.data
    key = m.key("home").id
    obj_q = np.concatenate([np.arange(a, a + 7) for a in qadr]) if len(qadr) else np.zeros(0, int)
    qpos = m.key_qpos[key].copy()
    qpos[obj_q] = d.qpos[obj_q]
    for a in qadr:  # unit quaternions, exactly
        qpos[a + 3:a + 7] /= np.linalg.norm(qpos[a + 3:a + 7])
    m.key_qpos[key] = qpos
    m.qpos0[obj_q] = qpos[obj_q]
    spec_key = world.spec.key("home")
    spec_key.qpos = qpos
    for name, a in zip(world.objects, qadr):
        rec = world.objects[name]
        bid = m.body(rec.body).id
        m.body_pos[bid], m.body_quat[bid] = qpos[a:a + 3], qpos[a + 3:a + 7]
        sb = world.spec.body(rec.body)
        sb.pos, sb.quat = qpos[a:a + 3].copy(), qpos[a + 3:a + 7].copy()
    mujoco.mj_resetDataKeyframe(m, d, key)
    mujoco.mj_forward(m, d)
