# Fig. 4.8b / 4.9b: a small sphere comes down through the goal while the arm holds it; the arm
# gives way and returns. TH = 0.05 m as in Fig. 4.9b.
name: dynamic-obstacle
task: dynamic
robot: ../robots/jaco2.yaml
duration_s: 20
planner_rate_hz: 100
# Weights as far-goals.yaml / static-obstacle.yaml (docs/nmpc.md, "Weights").
nmpc: {th: 0.05, q_quat: 2, pf_quat: 20, r: 0.2}
obstacles:
  - {id: 1, shape: sphere, radius: 0.05, xyz: [0.466, -0.29, 1.0], velocity: [0.0, 0.0, -0.05]}
goals:
  - {t: 0, offset: [0.0, -0.30, 0.0]}
success: {pos_tol: 0.05, ori_tol: 0.05}
