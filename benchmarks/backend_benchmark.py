"""Arm backends: TCP tracking over random planned motions, speed, and MuJoCo/kinematic agreement.

    python benchmarks/backend_benchmark.py [--motions 20] [--out benchmarks/results/backend.json]

1. Tracking: for random reachable top-down poses over the table (per arm), a full-speed Ruckig motion
   from home (both arms at once) and then a straight 8 cm descent, on the MuJoCo backend; the largest
   TCP error of each motion, and simulated vs wall time.
2. Agreement: grasp and suction cases (tests/test_backends.py's Pick) on both backends; whether the
   tool's sensors report a hold after lifting, and whether the object really rose 10 cm.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from executive.config import load_config  # noqa: E402
from motions import line, ptp, solve, top_down  # noqa: E402
from planning.ik import PinocchioIK  # noqa: E402
from robot.backends.registry import make_backend  # noqa: E402
from robot.model import RobotModel  # noqa: E402
from robot.objects import SceneObject  # noqa: E402
from robot.transforms import make_T, rpy_to_matrix  # noqa: E402
from robot.world import World  # noqa: E402
from test_backends import GRIP_XY, SUCK_XY, Pick, _box  # noqa: E402


def tracking(cfg, robot, home, n: int, rng: np.random.Generator) -> dict:
    """Tracking errors of the motions that ran to their goal; blocked ones (the arm met the robot's
    own base or the other arm on a joint-space path) are counted apart."""
    dt = 1.0 / cfg.sim.control_rate_hz
    errors_ptp, errors_line, blocked, sim, wall = [], [], [], 0.0, 0.0
    for _ in range(n):
        targets = {}
        while len(targets) < 2:
            targets.clear()
            for arm, ys in (("left", (0.05, 0.35)), ("right", (-0.35, -0.05))):
                x, y = rng.uniform(0.25, 0.50), rng.uniform(*ys)
                res = PinocchioIK(robot, arm, time_budget_s=0.2).solve(top_down(x, y, 0.12, rng.uniform(-1, 1)), home, rng=rng)
                if res.success:
                    targets[arm] = (res.q, (x, y))
        be = make_backend("mujoco", World.build(cfg), cfg)
        t0 = time.perf_counter()
        for arm, (q, _) in targets.items():
            be.start(ptp(robot, arm, be.q(arm), q, dt))
        be.run_until_idle(10.0)
        for arm in targets:
            st = be.motion(arm)
            (errors_ptp.append(st.max_tcp_error_m) if st.succeeded else blocked.append(f"{arm} from home: {st.reason}"))
        for arm, (_, (x, y)) in targets.items():
            if not be.motion(arm).succeeded:
                continue
            try:
                be.start(line(robot, arm, be.q(arm), home, [x, y, 0.04], dt))
            except AssertionError:  # IK left the branch along the line: skip this descent
                continue
            be.run_until_idle(10.0)
            st = be.motion(arm)
            (errors_line.append(st.max_tcp_error_m) if st.succeeded else blocked.append(f"{arm} descent: {st.reason}"))
        wall += time.perf_counter() - t0
        sim += be.time_s
    e1, e2 = np.array(errors_ptp) * 1000, np.array(errors_line) * 1000
    return {"motions_from_home": len(e1), "descents": len(e2), "blocked": blocked,
            "ptp_tcp_error_mm": {"median": float(np.median(e1)), "p95": float(np.percentile(e1, 95)), "max": float(e1.max())},
            "line_tcp_error_mm": {"median": float(np.median(e2)), "p95": float(np.percentile(e2, 95)), "max": float(e2.max())},
            "sim_time_s": sim, "wall_time_s": wall, "real_time_factor": sim / wall}


def cases():
    gx, gy = GRIP_XY
    sx, sy = SUCK_XY
    grip = {
        "cube 30 mm": [_box("o", (0.03, 0.03, 0.03), GRIP_XY)],
        "cube 30 mm, yawed 30 deg": [SceneObject("o", "box", (0.03,) * 3, make_T(rpy_to_matrix([0, 0, 0.52]), [gx, gy, 0.015]))],
        "cube 30 mm, 8 mm off-centre": [_box("o", (0.03, 0.03, 0.03), (gx, gy + 0.008))],
        "box 45 mm": [_box("o", (0.045, 0.045, 0.04), GRIP_XY)],
        "box 80 mm": [_box("o", (0.08, 0.08, 0.03), GRIP_XY)],
        "pen 8 mm": [SceneObject("o", "cylinder", (0.004, 0.14), make_T(rpy_to_matrix([0, np.pi / 2, 0]), [gx, gy, 0.004]))],
        "can 40 mm upright": [SceneObject("o", "cylinder", (0.02, 0.08), make_T(None, [gx, gy, 0.04]))],
        "sphere 40 mm": [SceneObject("o", "sphere", (0.02,), make_T(None, [gx, gy, 0.02]))],
        "cube 30 mm, 5 kg": [_box("o", (0.03, 0.03, 0.03), GRIP_XY, mass=5.0)],
    }
    grip_z = {"box 45 mm": 0.03, "pen 8 mm": 0.024, "can 40 mm upright": 0.06}
    suck = {
        "box top": ([_box("o", (0.06, 0.04, 0.03), SUCK_XY)], 0.03),
        "porous box": ([_box("o", (0.06, 0.04, 0.03), SUCK_XY, porous=True)], 0.03),
        "pen 8 mm": ([SceneObject("o", "cylinder", (0.004, 0.14), make_T(rpy_to_matrix([0, np.pi / 2, 0.3]), [sx, sy, 0.004]))], 0.008),
        "across a box edge": ([_box("o", (0.06, 0.04, 0.03), (sx + 0.03, sy))], 0.03),
        "box 15 mm (narrower than the cup)": ([_box("o", (0.015, 0.015, 0.03), SUCK_XY)], 0.03),
        "can top 60 mm": ([SceneObject("o", "cylinder", (0.03, 0.06), make_T(None, [sx, sy, 0.03]))], 0.06),
        "can lying 60 mm": ([SceneObject("o", "cylinder", (0.03, 0.1), make_T(rpy_to_matrix([np.pi / 2, 0, 0]), [sx, sy, 0.03]))], 0.06),
        "sphere 60 mm": ([SceneObject("o", "sphere", (0.03,), make_T(None, [sx, sy, 0.03]))], 0.06),
        "box 0.5 kg": ([_box("o", (0.06, 0.04, 0.03), SUCK_XY, mass=0.5)], 0.03),
        "box 1.2 kg (over the hold force)": ([_box("o", (0.06, 0.04, 0.03), SUCK_XY, mass=1.2)], 0.03),
    }
    for name, objs in grip.items():
        yield "grasp", name, objs, "right", (gx, gy, grip_z.get(name, 0.025))
    for name, (objs, z) in suck.items():
        yield "suction", name, objs, "left", (sx, sy, z)


def agreement(cfg, robot, home) -> list[dict]:
    rows = []
    for mode, name, objs, arm, xyz in cases():
        row = {"mode": mode, "case": name}
        for backend in ("mujoco", "kinematic"):
            p = Pick(backend, cfg, robot, home, objs, arm, xyz)
            reading = p.grip() if mode == "grasp" else p.suck()
            row[backend] = {"sensed_hold": reading.held, "rose_m": round(float(p.rise("o")), 4), "reason": reading.reason}
        row["agree"] = row["mujoco"]["sensed_hold"] == row["kinematic"]["sensed_hold"]
        rows.append(row)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--motions", type=int, default=20, help="random motion pairs (both arms) to track")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "backend.json")
    args = ap.parse_args()
    cfg = load_config()
    robot = RobotModel(World.build(cfg).desc)
    home = robot.compose({"left": cfg.robot.home.left, "right": cfg.robot.home.right})
    t = tracking(cfg, robot, home, args.motions, np.random.default_rng(args.seed))
    print(f"tracking: {t['motions_from_home']} motions from home, max TCP error {t['ptp_tcp_error_mm']['max']:.3f} mm "
          f"(median {t['ptp_tcp_error_mm']['median']:.3f}); {t['descents']} descents, max {t['line_tcp_error_mm']['max']:.3f} mm; "
          f"{t['real_time_factor']:.1f}x real time; {len(t['blocked'])} blocked by collisions")
    rows = agreement(cfg, robot, home)
    for r in rows:
        print(f"{r['mode']:8s} {r['case']:34s} mujoco {'held' if r['mujoco']['sensed_hold'] else '-':5s} "
              f"kinematic {'held' if r['kinematic']['sensed_hold'] else '-':5s} {'agree' if r['agree'] else 'DISAGREE'}")
    result = {"note": "wall times on a shared 2-core machine (other developers' load inflates them)",
              "tracking": t, "agreement": rows, "agreed": sum(r["agree"] for r in rows), "cases": len(rows)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(f"{result['agreed']}/{result['cases']} cases agree; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
