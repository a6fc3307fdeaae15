"""Motion: inverse kinematics, reachability, the perceived collision world, path planning and timing.

``planning.ik`` solves tool poses for one arm (PlaCo or Pinocchio behind one interface);
the planners and retimers turn joint-space goals into collision-free, limit-respecting trajectories
sampled at the control rate. Expected failures (no IK, no path) are returned as result values.
"""
