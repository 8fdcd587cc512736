# Fig. 4.15: both Movo arms move toward each other in front of the torso while a sphere crosses
# between them; each arm's planner sees the torso boxes and the other arm's predicted capsules.
name: movo-dual
task: dual
robot: ../robots/movo.yaml
duration_s: 16
planner_rate_hz: 100
# Weights as far-goals.yaml (docs/nmpc.md, "Weights"): Table 4.2's leave the pose 3-7 cm / 0.2 off.
nmpc: {q_quat: 2, pf_quat: 20, r: 0.2}
obstacles:
  - {id: 1, shape: sphere, radius: 0.06, xyz: [0.75, 0.9, 0.75], velocity: [0.0, -0.1, 0.0]}
goals:
  - {arm: left, t: 0, offset: [-0.10, -0.30, 0.15]}
  - {arm: right, t: 0, offset: [-0.10, 0.30, 0.15]}
  - {arm: left, t: 8, offset: [0.0, 0.0, 0.0]}
  - {arm: right, t: 8, offset: [0.0, 0.0, 0.0]}
success: {pos_tol: 0.05, ori_tol: 0.05}
