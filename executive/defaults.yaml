# PGS shipped defaults. Override any subset with `pgs ... --config FILE`; `pgs config show` prints the
# effective settings. Units: m, rad, s, kg, N (deg only where a key says so).

robot:
  backend: mujoco                  # mujoco | kinematic
  tools: {left: suction, right: gripper}   # gripper | suction per arm
  suction_cup_radius: 0.010        # [m]
  suction_hold_force: 8.0          # [N] vacuum hold force at a perfect seal
  gripper_force: 20.0              # [N] finger force limit (ABB maximum 20 N)
  # Arms folded beside the body, out of the overhead camera's view and clear of each other
  # (found by benchmarks/reach_analysis.py). Kinematic order 1, 2, 7, 3, 4, 5, 6 [rad].
  home:
    left:  [0.209, -2.016, 1.791, 1.04, -4.017, 0.952, 2.332]
    right: [-0.209, -2.016, -1.791, 1.04, 4.017, 0.952, -2.332]

world:
  # The wide table: sized from the reach analysis (benchmarks/reach_analysis.py, picture in the
  # README): a centre band both arms reach top-down, a band on each side only that side's arm
  # reaches, and outer strips that only a tilted push stroke reaches.
  table: {size: [0.42, 1.36], center: [0.36, 0.0], thickness: 0.04, friction: 0.8}
  camera:
    position: [0.60, 0.0, 1.30]    # [m] above the table top, looking straight down
    resolution: [1032, 772]        # [px] PhoXi M native
    fovy_deg: 45.0                 # [deg] across the 772 rows
    near: 0.3
    far: 2.0
    noise: {enabled: true, depth_std: 0.0005, edge_dropout: 0.3, edge_threshold: 0.01, quantization: 0.0001}
  dropoff:
    left: [0.04, 0.40]             # [m] bin centre, beside the table near the robot
    right: [0.04, -0.40]
    release_height: 0.20
    bin_size: [0.16, 0.16, 0.05]

sim:
  timestep: 0.002                  # [s]
  control_rate_hz: 250.0           # [Hz]

planning:
  ik:
    solver: placo                  # placo | pinocchio
    time_budget_ms: 5.0            # [ms] per pose: all starts and tool alternatives together
    tol_position: 0.0001           # [m]
    tol_rotation: 0.001            # [rad]
    max_iterations: 60             # per start
    damping: 0.0001                # Levenberg-Marquardt damping (pinocchio)
    max_step: 0.5                  # [rad] per iteration
    library_seeds: 4               # nearest seed-library configurations tried after the caller's seed
    self_collision_margin: 0.005   # [m] placo self-collision constraint
    min_conditioning: 0.02         # prefer solutions whose smallest Jacobian singular value is above this (not at a wrist singularity)
  planner:
    name: RRTConnect
    time_budget_s: 1.0             # [s] to find a path
    simplify_time_s: 0.02          # [s] to shorten it
    resolution: 0.02               # [rad] motion-validation step (max over joints)
    range: 0.0                     # [rad] extension length (0: OMPL's default)
    direct_first: true             # try the straight joint-space segment before OMPL
  collision:
    octree_resolution: 0.01        # [m] scene octree leaf size
    table_clearance: 0.004         # [m] cloud points lower than this are table, covered by the table box
    padding: 0.005                 # [m] margin to the table, bins and scene
    robot_filter_margin: 0.01      # [m] cloud points this close to the robot are the robot itself
    allow_radius: 0.05             # [m] target neighbourhood (horizontal radius) the tool may touch ...
    allow_distance: 0.06           # [m] ... during the last centimetres of an approach (fingers reach 22 mm past the TCP)
    sample_pairs: 4000             # random configurations per arm to find never-colliding link pairs
  reachability:
    library_size: 100000           # random valid configurations per arm (IK seeds, map seeds)
    step: 0.04                     # [m] map grid step in x and y
    margin: 0.08                   # [m] map extends this far beyond the table edges
    z_levels: [0.02, 0.06, 0.10, 0.15, 0.20]   # [m] TCP heights
    tilts_deg: [0.0, 30.0, 60.0]   # [deg] approach tilt from straight down
    azimuths: 8                    # per non-zero tilt
    yaw_bins: 4                    # gripper yaws over 180 deg
    iterations: 40                 # batched IK iterations per seed round
    seed_rounds: 3                 # seed rounds per cell
  cartesian:
    step: 0.005                    # [m] waypoint spacing along a tool line
    max_joint_step: 0.3            # [rad] continuity: largest joint change between waypoints (5 mm apart)
    approach_distance: 0.08        # [m] pre-pose offset back along the tool z for picks
    lift_distance: 0.10            # [m]
  timing:
    retimer: toppra                # toppra (time-optimal) | ruckig (jerk-limited, stops at waypoints)
    gridpoints: 60                 # TOPPRA grid points (at least; corners add more)
    limit_margin: 0.975            # TOPPRA plans with this fraction of each limit (grid discretization overshoots ~2 %)
    max_deviation: 0.01            # [rad] smoothed path vs planned polyline

limits: {velocity_scale: 1.0, acceleration_scale: 1.0, jerk_scale: 1.0, tolerance: 0.001}
