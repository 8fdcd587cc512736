# Kinova Movo (LMT version): two Jaco2 arms (jaco2.yaml: Table 4.1 kinematics, limits, capsules,
# Hand-e + F/T sensor) on the torso. Format: docs/robots.md.
# World frame: Movo base_link on the floor, x forward, z up. The arms' mounting plates sit on the
# sides of the upper torso (torso lift at its lowest position), joint 1 pointing sideways and
# outwards: the Jaco2 base pose turns Table 4.1's base z (which points into the mount) to -y for
# the left arm and +y for the right arm. Mounting offsets are approximate (Movo CAD); measure and
# update them for a calibrated robot.
name: movo
arms:
  - model: jaco2.yaml
    name: left
    base: {xyz: [0.0, 0.135, 1.0], rpy: [pi/2, 0, 0]}
    home: [2.64, -1.77, 0, 2.94, 0, -3.14, 0]
  - model: jaco2.yaml
    name: right
    base: {xyz: [0.0, -0.135, 1.0], rpy: [-pi/2, 0, 0]}
    home: [0.5, 1.77, 0, -2.94, 0, -3.15, 0]
# NMPC-MP weights as jaco2.yaml's (docs/nmpc.md "Weights"); the arms' self_collision comes with
# the jaco2.yaml model.
nmpc: {q_quat: 2, pf_quat: 20, r: 0.2}
# Static obstacles of the platform itself (world frame, centre + full edge lengths).
static_boxes:
  - {name: mobile_base, xyz: [0.0, 0.0, 0.19],  rpy: [0, 0, 0], size: [0.66, 0.56, 0.38]}
  - {name: torso,       xyz: [-0.05, 0.0, 0.75], rpy: [0, 0, 0], size: [0.22, 0.26, 0.74]}
  - {name: head,        xyz: [-0.02, 0.0, 1.42], rpy: [0, 0, 0], size: [0.18, 0.30, 0.20]}
# The pouring experiments use the right arm's wrist F/T sensor (Section 6.6).
ft_sensor: {arm: right, link: 7, xyz: [0, 0, -0.16], rpy: [0, 0, 0]}
servo:
  rate_hz: 1000
  staleness_ms: 100
  stop_decel_scale: 1.0
  flight_recorder_len: 2000
  ft_filter_order: 2
  ft_cutoff_hz: 1.0
  ft_sample_hz: 100
# The box (m, world frame) every end-effector goal and teleop sample must lie in: sai-rt refuses
# commands outside it (sai-host's config/host/gateway.yaml may set a tighter one).
workspace: {min: [-0.3, -1.1, 0.3], max: [1.2, 1.1, 1.6]}
