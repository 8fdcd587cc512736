# sai-host's pour task (host/pour/pour_task.hpp, docs/pouring.md "The pour task"). Every field is
# optional (defaults shown). Lengths in m, angles in rad, times in s.
control_period_s: 0.05       # one controller step and one pose goal to sai-rt (PourEnv's period)
tolerance_g: 5.0             # the stop rule: tilt back at target - tolerance
max_rotation_speed: 1.5      # rad/s, the action handler's clamp
max_translation_speed: 0.2   # m/s
max_tilt_rad: 2.4
max_tilt_lead_rad: 0.35      # the commanded tilt runs at most this far ahead of the measured one
grasp_height: 0.055          # pivot (cup axis point at the tool point) above the inner bottom
grasp_offset_m: 0.0          # cup axis ahead of the tool point; 0: the container's outer radius
                             # (the twin's grasp, sim/backend/liquid_twin.hpp)
receiver_ahead_m: 0.10       # default receiver: this far ahead of the cup axis (the twin's bowl)
pour_height_m: 0.17          # pivot above the receiver's base while pouring (PourEnv's); 0: keep
                             # the start height
lip_over_receiver: true      # past 45 deg the pivot moves forward: the lip stays over the
                             # receiver's centre (the lip swings back as the cup tilts on)
onset_tilt_rate_radps: 0.15  # > 0: past the weighed liquid's geometric onset tilt less
onset_margin_rad: 0.1        # onset_margin_rad, tilt forward at most this fast (rad/s); 0: off
reach_min_singular_value: 0.03 # never tilt past where the arm's Jacobian (IK along the pour's goals
                             # from the joints at its start) falls below this: the pivot is lost
                             # near a singularity (Jaco2: joint 4 straight, ~1.78 rad); 0: off
stop_lead_s: 0.225           # predictive stop: weight + outflow * this reaches target - tolerance
                             # the wrist estimate's lag (order-2 1 Hz Butterworth: sqrt(2)/(2 pi) s)
flow_window_s: 0.2           # outflow = slope of the held mass over this window
reversal_decel_radps2: 0.5   # the predictive stop adds outflow * (measured tilt rate) / this:
                             # a cup still tilting forward tilts on while the arm decelerates
                             # (Jaco2 on the twin, traced); 0: off
table_z: 0.0
receiver_container: bowl     # config/containers/bowl.yaml: obstacle and geometry
approach_tolerance_m: 0.008
approach_timeout_s: 25.0
weigh_s: 0.6                 # held still before the pour: the held mass at the start
max_pour_s: 25.0             # then the stop rule is forced
settle_s: 1.5                # upright again: the last liquid lands, the weight filter settles
upright_tol_rad: 0.03
tilt_back_timeout_s: 10.0
retreat_timeout_s: 20.0
state_timeout_s: 0.5         # no arm state from sai-rt for this long: abort
max_target_g: 1000.0
# PD baseline on the stack (docs/pouring.md "The pour task"): lower than PourEnv's 0.012 / 0.03, for
# a loop through the wrist's ~0.45 s lag (estimate + rate filter) and the twin's ~225 g/s per rad.
pd_kp: 0.004                 # rad/s per g
pd_kd: 0.006                 # rad/s per g/s
