# Franka Emika Panda with the Franka Hand. Format: docs/robots.md.
# Kinematics: Table 4.6 of the dissertation (modified / proximal DH, Craig; a and alpha are the
# previous link's, a_{i-1} and alpha_{i-1}). Frame 7 is the flange (d7 = 0.107 folds Franka's
# flange offset into joint 7's row). The tool is the Franka Hand TCP: 0.1034 m along z, turned
# -45 deg about z (Franka's F_T_EE default).
# Limits: Table 4.7 (position, velocity, acceleration); jerk 7500 rad/s^3 and torque 87/12 Nm from
# the Franka datasheet.
name: panda
arms:
  - name: arm
    base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
    tool: {xyz: [0, 0, 0.1034], rpy: [0, 0, -pi/4]}
    urdf: urdf/panda.urdf
    kinematics:
      convention: modified_dh
      joints:
        - {name: joint_1, theta_offset: 0, d: 0.333, a: 0,       alpha: 0}
        - {name: joint_2, theta_offset: 0, d: 0,     a: 0,       alpha: -pi/2}
        - {name: joint_3, theta_offset: 0, d: 0.316, a: 0,       alpha: pi/2}
        - {name: joint_4, theta_offset: 0, d: 0,     a: 0.0825,  alpha: pi/2}
        - {name: joint_5, theta_offset: 0, d: 0.384, a: -0.0825, alpha: -pi/2}
        - {name: joint_6, theta_offset: 0, d: 0,     a: 0,       alpha: pi/2}
        - {name: joint_7, theta_offset: 0, d: 0.107, a: 0.088,   alpha: pi/2}
    limits:
      - {pos_min: -2.8973, pos_max: 2.8973,  vel: 2.1750, acc: 15,   jerk: 7500, effort: 87}
      - {pos_min: -1.7628, pos_max: 1.7628,  vel: 2.1750, acc: 7.5,  jerk: 7500, effort: 87}
      - {pos_min: -2.8973, pos_max: 2.8973,  vel: 2.1750, acc: 10,   jerk: 7500, effort: 87}
      - {pos_min: -3.0718, pos_max: -0.0698, vel: 2.1750, acc: 12.5, jerk: 7500, effort: 87}
      - {pos_min: -2.8973, pos_max: 2.8973,  vel: 2.6100, acc: 15,   jerk: 7500, effort: 12}
      - {pos_min: -0.0175, pos_max: 3.7525,  vel: 2.6100, acc: 20,   jerk: 7500, effort: 12}
      - {pos_min: -2.8973, pos_max: 2.8973,  vel: 2.6100, acc: 20,   jerk: 7500, effort: 12}
    home: [0, -0.785, 0, -2.356, 0, 1.571, 0.785]
    # Five capsules (Fig. 4.16, right): column + shoulder, upper arm, elbow, forearm, wrist + hand.
    # Endpoints are joint centres or points on the joint axes (checked by FK in
    # tests/unit/test_robot_model.cpp): link1 ends at the shoulder, upper_arm runs shoulder ->
    # frame 3, elbow runs from the elbow centre to the joint-5 axis 0.1 m above it, forearm up
    # that axis to the wrist centre, wrist_hand along the joint-7 axis from the top of the wrist
    # housing (level with joint 6) through the flange into the hand (0.2 m wide: radius 0.09).
    capsules:
      - {name: link1,      link: 1, p0: [0, 0, -0.193],     p1: [0, 0, 0],   radius: 0.09}
      - {name: upper_arm,  link: 3, p0: [0, 0, -0.316],     p1: [0, 0, 0],   radius: 0.08}
      - {name: elbow,      link: 4, p0: [0, 0, 0],          p1: [-0.0825, 0.1, 0], radius: 0.075}
      - {name: forearm,    link: 5, p0: [0, 0, -0.284],     p1: [0, 0, 0],   radius: 0.07}
      - {name: wrist_hand, link: 7, p0: [0, 0, -0.107],     p1: [0, 0, 0.06], radius: 0.09, model: capsules}
      # Fine geometry only (URDF, sphere set): the wrist housing up to the flange; the hand below.
      - {name: wrist,      link: 7, p0: [0, 0, -0.107],     p1: [0, 0, 0],    radius: 0.07, model: spheres}
    # Franka Hand in the flange frame (turned -45 deg about z like the TCP), fingers fully open
    # (0.08 m between the pads): palm 0.065 x 0.204 x 0.0584, fingers 0.02 x 0.02 x 0.054 from
    # the palm's top. The goal check and the sphere set use it; a grasp between the fingers is free.
    hand:
      - {name: palm,         link: 7, xyz: [0, 0, 0.0292],                 rpy: [0, 0, -pi/4], size: [0.065, 0.204, 0.0584]}
      - {name: left_finger,  link: 7, xyz: [0.035355, 0.035355, 0.0854],   rpy: [0, 0, -pi/4], size: [0.02, 0.02, 0.054]}
      - {name: right_finger, link: 7, xyz: [-0.035355, -0.035355, 0.0854], rpy: [0, 0, -pi/4], size: [0.02, 0.02, 0.054]}
    # collision_model: capsules (the 5 capsules above, the fast default) or spheres (the sphere
    # set generated from urdf/panda.urdf by scripts/gen-spheres.py; hand and fingers included).
    collision_model: capsules
    spheres: panda-spheres.yaml
    # Self-collision (docs/robots.md): bodies on non-adjacent links keep margin_m apart, in
    # either collision model. Skipped: link pairs whose bodies overlap in every configuration (in
    # all of 2000 random ones): the column and the upper arm at the shoulder (1-3), the forearm and
    # the wrist at joint 6 (5-7). Checked: 1-4, 1-5, 1-7, 3-5 (the elbow folded shut), 3-7, 4-7.
    self_collision: {margin_m: 0.01, skip: [[1, 3], [5, 7]]}
# NMPC-MP (docs/nmpc.md "Weights"): Table 4.2's Q_quat 0.1 / P_f quat 10 against R 2 turn the
# hand with a ~6 s time constant; orientation x20 and R / 10 converge a 1.2 rad turn within one
# horizon (tests/unit/test_nmpc_orientation.cpp). Table 4.2 otherwise.
# guidance: sai-rt attaches NMPC-MP's global guidance (RRT-Connect when the local planner stalls,
# docs/nmpc.md "Global guidance"); off by default (sai-rt --guidance on|off overrides it).
nmpc: {q_quat: 2, pf_quat: 20, r: 0.2, guidance: false}
servo:
  rate_hz: 1000
  staleness_ms: 100
  stop_decel_scale: 1.0
  flight_recorder_len: 2000
# The box (m, world frame) every end-effector goal and teleop sample must lie in: sai-rt refuses
# commands outside it (sai-host's config/host/gateway.yaml may set a tighter one).
workspace: {min: [-0.9, -0.9, -0.2], max: [0.9, 0.9, 1.2]}
