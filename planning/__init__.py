"""Motion: inverse kinematics, reachability, the perceived collision world, path planning and timing.

One motion of one arm goes ``PlanRequest`` -> :func:`planning.motion.plan` -> ``PlanResult``
(status, stage ``ik`` | ``plan`` | ``timing``, reason, a :class:`~planning.trajectory.Trajectory`
sampled at the control rate). The modules, in pipeline order:

- ``ik/``: tool-aware IK per arm (PlaCo or Pinocchio behind one interface, seeded restarts, budget).
- ``collision_world``: robot, table, bins and the scene octree from a world-frame point cloud.
- ``cartesian``: straight tool lines (approach, lift, push) by IK along the line.
- ``ompl_planner``: collision-free joint paths with OMPL (RRTConnect by default).
- ``retime/``: TOPPRA (time-optimal) and Ruckig (jerk-limited, on line) timing, limit checks.
- ``reachability`` (with ``arm_chain``, batched numpy kinematics): which tool poses an arm can
  reach, precomputed over the table and cached.
- ``synthetic_scene``: box clutter and its top-view cloud, for tests and benchmarks.

Expected failures (no IK, no path) are result values; nothing here reads the simulator's state.
"""
