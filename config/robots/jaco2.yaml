# Kinova Jaco2 7-DoF (spherical wrist) with Botasys SensONE F/T sensor, RealSense D435i and
# Robotiq Hand-e gripper, as on the LMT Movo. Format: docs/robots.md.
#
# Kinematics: Table 4.1 of the dissertation (standard / distal DH, Kinova's parameters):
#   d1 = -D1, d3 = -(D2 + D3), d4 = -e2, d5 = -(D4 + D5), d7 = -(D6 + D7) with D7 = 0.16 m the
#   hand length. Frame 7 therefore already lies 0.16 m beyond the wrist flange (actuator 7's
#   output face), on the joint-7 axis, z pointing out of the hand: that is where the tool centre
#   point of FT sensor + camera + Hand-e (total length 16 cm, Table 3.2) is, so the tool
#   transform is the identity and the F/T sensor sits at the flange, 0.16 m back along z7.
# The base frame of Table 4.1 has z pointing down (d1 < 0); the base pose turns it so that the
# arm stands up along +z of the mounting frame.
name: jaco2
arms:
  - name: arm
    base: {xyz: [0, 0, 0], rpy: [pi, 0, 0]}
    tool: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
    urdf: urdf/jaco2.urdf
    kinematics:
      convention: dh
      joints:
        - {name: joint_1, theta_offset: pi,   d: -0.2755, a: 0, alpha: pi/2}
        - {name: joint_2, theta_offset: 0,    d: 0,       a: 0, alpha: pi/2}
        - {name: joint_3, theta_offset: 0,    d: -0.41,   a: 0, alpha: pi/2}
        - {name: joint_4, theta_offset: 0,    d: -0.0098, a: 0, alpha: pi/2}
        - {name: joint_5, theta_offset: 0,    d: -0.3111, a: 0, alpha: pi/2}
        - {name: joint_6, theta_offset: pi,   d: 0,       a: 0, alpha: -pi/2}
        - {name: joint_7, theta_offset: pi/2, d: -0.2638, a: 0, alpha: pi}
    # All Jaco2 joints are continuous. Velocity: Kinova's limits, 36 deg/s for the large
    # actuators (joints 1-4) and 48 deg/s for the small ones (5-7). Kinova publishes no
    # acceleration or jerk limits; 2 rad/s^2 reaches full speed in ~0.3-0.4 s (like the
    # controller's own ramp) and 10 rad/s^3 reaches full acceleration in 0.2 s.
    limits:
      - {continuous: true, vel: pi/5,    acc: 2.0, jerk: 10.0}
      - {continuous: true, vel: pi/5,    acc: 2.0, jerk: 10.0}
      - {continuous: true, vel: pi/5,    acc: 2.0, jerk: 10.0}
      - {continuous: true, vel: pi/5,    acc: 2.0, jerk: 10.0}
      - {continuous: true, vel: 4*pi/15, acc: 2.0, jerk: 10.0}
      - {continuous: true, vel: 4*pi/15, acc: 2.0, jerk: 10.0}
      - {continuous: true, vel: 4*pi/15, acc: 2.0, jerk: 10.0}
    home: [pi, 2.9, 0, 1.3, 0, 3.4, 0]   # ready pose: hand in front, pointing forward-down
    # Three capsules (Fig. 4.16): upper arm, forearm, wrist + hand. Endpoints are the joint
    # centres on the link's own axis, so they follow the link exactly (checked by FK in
    # tests/unit/test_robot_model.cpp). Radii cover the KA-75+ / KA-58 actuator housings and the
    # Hand-e with the camera; the hand capsule ends 0.04 m short of the TCP so that its cap
    # reaches just past the fingertips.
    capsules:
      - {name: upper_arm,  link: 2, p0: [0, 0, 0],       p1: [0, 0, -0.41],   radius: 0.06}
      - {name: forearm,    link: 4, p0: [0, 0, 0],       p1: [0, 0, -0.3111], radius: 0.05}
      - {name: wrist_hand, link: 7, p0: [0, 0, -0.2638], p1: [0, 0, -0.04],   radius: 0.07}
    # Self-collision (docs/robots.md): bodies on non-adjacent links keep margin_m apart. Skipped:
    # link pairs whose bodies overlap in every configuration (in all of 2000 random ones: they
    # meet at a joint housing): upper arm / forearm at the elbow (2-4), forearm / hand at the
    # wrist (4-7). Checked: the hand against the upper arm (2-7).
    self_collision: {margin_m: 0.01, skip: [[2, 4], [4, 7]]}
# NMPC-MP (docs/nmpc.md "Weights"): Table 4.2's Q_quat 0.1 / P_f quat 10 against R 2 turn the
# hand with a ~6 s time constant; orientation x20 and R / 10 converge a 1.5 rad turn within one
# horizon (tests/unit/test_nmpc_orientation.cpp). Table 4.2 otherwise.
nmpc: {q_quat: 2, pf_quat: 20, r: 0.2}
ft_sensor: {arm: arm, link: 7, xyz: [0, 0, -0.16], rpy: [0, 0, 0]}
servo:
  rate_hz: 1000
  staleness_ms: 100
  stop_decel_scale: 1.0
  flight_recorder_len: 2000
  ft_filter_order: 2      # Butterworth low-pass of the F/T signal (Section 3.2)
  ft_cutoff_hz: 1.0
  ft_sample_hz: 100       # SensONE serial rate
  # ft_calibration: jaco2_ft_calibration.yaml   # written by sai-rt --calibrate-ft
# The box (m, world frame) every end-effector goal and teleop sample must lie in: sai-rt refuses
# commands outside it (sai-host's config/host/gateway.yaml may set a tighter one).
workspace: {min: [-0.9, -0.9, -0.3], max: [0.9, 0.9, 1.1]}
