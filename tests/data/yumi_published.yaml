# Published YuMi numbers the tests check our model against (copied here so tests never read ../shared).
# Sources: ABB datasheet ROB0317EN (limits, speeds), ABB presentation "IRB 14000" 2015 (arm dimensions),
# Orebro/KTH yumi_description (joint origins; elbow offset corrected to ABB's 40.5 mm). See robot/yumi/README.md.

datasheet_axes:   # ABB axis: working range [deg], max speed [deg/s]
  1: {range_deg: [-168.5, 168.5], speed_deg_s: 180}
  2: {range_deg: [-143.5, 43.5], speed_deg_s: 180}
  7: {range_deg: [-168.5, 168.5], speed_deg_s: 180}
  3: {range_deg: [-123.5, 80.0], speed_deg_s: 180}
  4: {range_deg: [-290.0, 290.0], speed_deg_s: 400}
  5: {range_deg: [-88.0, 138.0], speed_deg_s: 400}
  6: {range_deg: [-229.0, 229.0], speed_deg_s: 400}

# Joint origins (parent -> child, URDF xyz + rpy) in physical order; identical structure for both arms
# except joint 1.
joint_1_origin:
  right: {xyz: [0.05355, -0.0725, 0.41492], rpy: [-0.9795, -0.5682, -2.3155]}
  left:  {xyz: [0.05355, 0.0725, 0.41492], rpy: [0.9781, -0.5716, 2.318]}
chain_origins:   # joints 2, 7, 3, 4, 5, 6
  - {xyz: [0.03, 0.0, 0.1], rpy: [1.5707963268, 0.0, 0.0]}
  - {xyz: [-0.03, 0.17283, 0.0], rpy: [-1.5707963268, 0.0, 0.0]}
  - {xyz: [-0.0405, 0.0, 0.07867], rpy: [1.5707963268, -1.5707963268, 0.0]}
  - {xyz: [0.0405, 0.16461, 0.0], rpy: [-1.5707963268, 0.0, 0.0]}
  - {xyz: [-0.027, 0.0, 0.10039], rpy: [1.5707963268, 0.0, 0.0]}
  - {xyz: [0.027, 0.029, 0.0], rpy: [-1.5707963268, 0.0, 0.0]}
body_height: 0.1      # yumi_body above the table top (world)

# ABB's own arm kinematics (product of exponentials in each arm's ABB base frame), from the published
# main dimensions: axes at zero and offsets between axis reference points, tool0 = Ry(+90 deg) at zero.
abb_poe:
  axes: [[0, 0, 1], [0, 1, 0], [0, 0, 1], [0, 1, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0]]
  offsets: [[0, 0, 0], [-0.030, 0, 0.166], [0.030, 0, 0], [0.0405, 0, 0.2515], [0, 0, 0.0405], [0.265, 0, -0.027], [0, 0, 0.027], [0.036, 0, 0]]
  arm_base_in_yumi_body:
    right: {origin: [-0.00016, -0.04992, 0.38391], rotation_cols: [[0.57126, 0.61975, -0.53812], [-0.10709, 0.70630, 0.69977], [0.81375, -0.34212, 0.46985]]}
    left:  {origin: [-0.00016, 0.04993, 0.38391], rotation_cols: [[0.57156, -0.61698, -0.54098], [0.10485, 0.70879, -0.69759], [0.81383, 0.34199, 0.46980]]}

# Tool0 (flange) positions in yumi_body at given ABB joint angles [deg] (ax1..ax6, ax7).
reference_flange:
  - {arm: right, abb_deg: [0, 0, 0, 0, 0, 0, 0], xyz: [0.56763, 0.00503, 0.41533]}
  - {arm: left,  abb_deg: [0, 0, 0, 0, 0, 0, 0], xyz: [0.56776, -0.00414, 0.41434]}
  - {arm: right, abb_deg: [0, -130, 30, 0, 40, 0, -135], xyz: [-0.00960, -0.18235, 0.19840]}
  - {arm: left,  abb_deg: [0, -130, 30, 0, 40, 0, 135], xyz: [-0.01010, 0.18295, 0.19886]}
