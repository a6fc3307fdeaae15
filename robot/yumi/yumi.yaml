# ABB YuMi (IRB 14000-0.5/0.5) -- the one description of our robot model.
#
# Every number here is a published fact or a value we derived from one; sources in README.md beside
# this file. Nothing else in the project holds a kinematic or physical number of the robot: the URDF
# (Pinocchio, PlaCo) and the MJCF (MuJoCo) are both emitted from this file by description.py.
#
# Units: m, rad, kg, N, s. Origins are URDF style: xyz + rpy with R = Rz(yaw) Ry(pitch) Rx(roll).
# Joint order per arm is the physical (kinematic) order 1, 2, 7, 3, 4, 5, 6.

base:
  # yumi_body is ABB's robot base frame; it stands 0.100 m above its bottom plate (the table top).
  body_height_above_table: 0.100
  # Collision boxes of the body in yumi_body: centre + half sizes (our fit to the published 497 x 399 x 571 mm body).
  collision_boxes:
    - {name: controller_base, center: [-0.180, 0.0, -0.010], half_size: [0.180, 0.200, 0.090]}
    - {name: toe_plate,       center: [0.0675, 0.0, -0.020], half_size: [0.0675, 0.200, 0.080]}   # fit [-0.02, 0.06] in z, extended down to the table
    - {name: torso_column,    center: [-0.240, 0.0, 0.185], half_size: [0.120, 0.111, 0.105]}
    - {name: shoulder_block,  center: [-0.135, 0.0, 0.3755], half_size: [0.225, 0.130, 0.0955]}
  # ABB: 38 kg for the whole robot including the integrated controller. The body takes what the arms
  # and tools (estimated from their volumes) leave.
  robot_total_mass: 38.0

arm:
  # Effective density of an arm link [kg/m^3]: the enclosing capsules are larger than the cast shells
  # with motors inside them; 600 kg/m^3 over the capsules gives about 7 kg per arm, and the body (with
  # the integrated controller) takes the remaining ~23 kg of the 38 kg total.
  link_density: 600.0
  # Joint acceleration and jerk limits (ABB publishes none per joint; chosen from the TCP figures):
  # ABB's 11 m/s^2 TCP acceleration at the ~0.55 m lever of axes 1/2/7/3 is 20 rad/s^2; the wrist axes
  # (4/5/6) swing the tool on a ~0.15-0.25 m lever and are twice as fast (the datasheet speed ratio
  # 400/180 deg/s), so 40 rad/s^2. ABB's 0 -> 1 m/s in 0.12 s with an 11 m/s^2 peak implies an
  # acceleration ramp of ~30 ms, i.e. ~700 rad/s^3 at 0.55 m: we take 500 rad/s^3 (big axes) and
  # 1000 rad/s^3 (wrist), a margin below that.
  acceleration_limit: {1: 20.0, 2: 20.0, 7: 20.0, 3: 20.0, 4: 40.0, 5: 40.0, 6: 40.0}
  jerk_limit: {1: 500.0, 2: 500.0, 7: 500.0, 3: 500.0, 4: 1000.0, 5: 1000.0, 6: 1000.0}
  # Published: 1.5 m/s TCP speed and 11 m/s^2 TCP acceleration (ABB datasheet).
  max_tcp_speed: 1.5
  max_tcp_acceleration: 11.0
  payload: 0.5
  # Tool flange (ABB tool0) relative to yumi_link_7: 7 mm out, turned 180 deg about z.
  flange_from_link_7: {xyz: [0.0, 0.0, 0.007], rpy: [0.0, 0.0, 3.1415926536]}

# Joint chains. axis is z of the child frame for every joint. Limits and speeds: ABB datasheet.
# yumi_joint_3_* uses ABB's elbow offset of 40.5 mm ([-0.0405, 0, 0.07867]) where the Orebro URDF has 41.88 mm.
chains:
  right:
    - {abb_axis: 1, parent: yumi_body,     xyz: [0.05355, -0.0725, 0.41492], rpy: [-0.9795, -0.5682, -2.3155], limit: [-2.9408797896, 2.9408797896], velocity: 3.1415926536}
    - {abb_axis: 2, parent: yumi_link_1_r, xyz: [0.03, 0.0, 0.1],            rpy: [1.5707963268, 0.0, 0.0],   limit: [-2.5045474766, 0.7592182246], velocity: 3.1415926536}
    - {abb_axis: 7, parent: yumi_link_2_r, xyz: [-0.03, 0.17283, 0.0],       rpy: [-1.5707963268, 0.0, 0.0],  limit: [-2.9408797896, 2.9408797896], velocity: 3.1415926536}
    - {abb_axis: 3, parent: yumi_link_3_r, xyz: [-0.0405, 0.0, 0.07867],     rpy: [1.5707963268, -1.5707963268, 0.0], limit: [-2.1554816262, 1.3962634016], velocity: 3.1415926536}
    - {abb_axis: 4, parent: yumi_link_4_r, xyz: [0.0405, 0.16461, 0.0],      rpy: [-1.5707963268, 0.0, 0.0],  limit: [-5.0614548308, 5.0614548308], velocity: 6.981317008}
    - {abb_axis: 5, parent: yumi_link_5_r, xyz: [-0.027, 0.0, 0.10039],      rpy: [1.5707963268, 0.0, 0.0],   limit: [-1.5358897418, 2.4085543678], velocity: 6.981317008}
    - {abb_axis: 6, parent: yumi_link_6_r, xyz: [0.027, 0.029, 0.0],         rpy: [-1.5707963268, 0.0, 0.0],  limit: [-3.9968039871, 3.9968039871], velocity: 6.981317008}
  left:
    - {abb_axis: 1, parent: yumi_body,     xyz: [0.05355, 0.0725, 0.41492],  rpy: [0.9781, -0.5716, 2.318],   limit: [-2.9408797896, 2.9408797896], velocity: 3.1415926536}
    - {abb_axis: 2, parent: yumi_link_1_l, xyz: [0.03, 0.0, 0.1],            rpy: [1.5707963268, 0.0, 0.0],   limit: [-2.5045474766, 0.7592182246], velocity: 3.1415926536}
    - {abb_axis: 7, parent: yumi_link_2_l, xyz: [-0.03, 0.17283, 0.0],       rpy: [-1.5707963268, 0.0, 0.0],  limit: [-2.9408797896, 2.9408797896], velocity: 3.1415926536}
    - {abb_axis: 3, parent: yumi_link_3_l, xyz: [-0.0405, 0.0, 0.07867],     rpy: [1.5707963268, -1.5707963268, 0.0], limit: [-2.1554816262, 1.3962634016], velocity: 3.1415926536}
    - {abb_axis: 4, parent: yumi_link_4_l, xyz: [0.0405, 0.16461, 0.0],      rpy: [-1.5707963268, 0.0, 0.0],  limit: [-5.0614548308, 5.0614548308], velocity: 6.981317008}
    - {abb_axis: 5, parent: yumi_link_5_l, xyz: [-0.027, 0.0, 0.10039],      rpy: [1.5707963268, 0.0, 0.0],   limit: [-1.5358897418, 2.4085543678], velocity: 6.981317008}
    - {abb_axis: 6, parent: yumi_link_6_l, xyz: [0.027, 0.029, 0.0],         rpy: [-1.5707963268, 0.0, 0.0],  limit: [-3.9968039871, 3.9968039871], velocity: 6.981317008}

# Collision capsules enclosing each link, in the link's own frame (the same for both arms; our fits
# to the coarse published meshes). p0, p1: segment end points; radius.
link_collision:
  1: [{p0: [0.0005, 0.0002, 0.0237], p1: [0.0193, -0.0361, 0.0928], radius: 0.0665}]
  2: [{p0: [0.0033, -0.0145, -0.0329], p1: [-0.0150, 0.0683, -0.0173], radius: 0.0625},
      {p0: [-0.0371, 0.1100, -0.0029], p1: [-0.0300, 0.1468, 0.0017], radius: 0.0563}]
  3: [{p0: [-0.0409, -0.0336, 0.0790], p1: [0.0017, 0.0011, 0.0244], radius: 0.0527}]
  4: [{p0: [-0.0120, -0.0137, -0.0424], p1: [0.0380, 0.0393, 0.0042], radius: 0.0559},
      {p0: [0.0385, 0.0871, -0.0121], p1: [0.0338, 0.1311, -0.0021], radius: 0.0566}]
  5: [{p0: [0.0013, -0.0025, 0.0137], p1: [-0.0153, -0.0436, 0.0960], radius: 0.0454}]
  6: [{p0: [0.0136, -0.0076, -0.0039], p1: [0.0165, 0.0023, -0.0160], radius: 0.0604}]
  # link 7 is the flange disc: a cylinder along z, 63 mm diameter, z from -0.011 to 0.0125.
  7: [{cylinder: {radius: 0.0315, z_range: [-0.011, 0.0125]}}]

tools:
  gripper:
    # ABB SmartGripper servo module with the default fingers, on tool0 (the flange).
    mass: 0.215              # servo module without fingers [kg] (ABB load data)
    # Housing box in the flange frame (centre, half sizes): our fit to the published gripper extents.
    housing: {center: [0.0, 0.0, 0.0466], half_size: [0.0416, 0.0345, 0.0466]}
    finger_mass: 0.0075      # ABB: default fingers 15 g per set
    # Two prismatic fingers moving along x of the flange frame, 0 (closed) to 0.025 m each: 50 mm gap.
    # finger_a at y = -0.0065 opens toward -x; finger_b at y = +0.0065 is turned 180 deg and opens toward +x.
    finger_joint_z: 0.0837
    finger_joint_y: 0.0065
    finger_stroke: [0.0, 0.025]
    finger_velocity: 0.025   # ABB: 25 mm/s maximum finger speed
    max_force: 20.0          # ABB: 20 N maximum grip force
    # Finger box in the finger's own frame: x from -0.0109 (outer face) to 0 (inner pad face), y, z.
    finger_box: {min: [-0.0109, -0.0045, 0.0], max: [0.0, 0.0167, 0.0522]}
    # ABB "fingers" tooldata: the TCP is 114.2 mm out along the flange z. The TCP frame turns the
    # flange frame by +90 deg about z, so its y axis is the closing direction (x of the flange).
    tcp: {xyz: [0.0, 0.0, 0.1142], rpy: [0.0, 0.0, 1.5707963268]}
  suction:
    # A SmartGripper-sized housing carrying a vacuum tube and a silicone cup on the tool axis.
    mass: 0.250              # ABB load data of the servo + vacuum module [kg]
    housing: {center: [0.0, 0.0, 0.0466], half_size: [0.0416, 0.0345, 0.0466]}
    tube_radius: 0.006
    cup_radius: 0.010        # default; configurable (robot.tools.suction_cup_radius)
    cup_height: 0.008
    # TCP at the centre of the cup face, along the flange z.
    length: 0.130
    max_hold_force: 8.0      # default vacuum hold force [N] at a perfect seal (configurable)
