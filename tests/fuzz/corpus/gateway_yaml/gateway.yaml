# sai-host gateway defaults (issue 4 §3, docs/protocol.md). Command-line flags override
# listen / rt. Workspace boxes are in the world frame of the robot YAML (m); a teleop sample or
# goal outside its robot's box is refused with OUT_OF_RANGE.
listen: tcp://127.0.0.1:7500        # ROUTER for requests; PUB telemetry on port + 1
rt: tcp://127.0.0.1:7600            # sai-rt: commands on 7600, state on 7601
lease_timeout_s: 1.0                # lease holder silent this long -> lease expires, robot holds
max_frame_bytes: 65536              # size cap of any received frame
requests_per_s: 5000                # per-client token bucket (rate), all requests
request_burst: 500                  # per-client token bucket (depth)
teleop_max_rate_hz: 2000            # per client and arm: teleop / jog samples faster -> RATE_LIMITED
heartbeat_hz: 50                    # host -> rt liveness (sai-rt holds on silence)
rt_timeout_ms: 500                  # no state from sai-rt this long -> rt_link_ok = false
max_sessions: 64
workspace:
  jaco2: {min: [-0.9, -0.9, -0.3], max: [0.9, 0.9, 1.1]}
  panda: {min: [-0.9, -0.9, -0.2], max: [0.9, 0.9, 1.2]}
  movo:  {min: [-0.3, -1.1, 0.3], max: [1.2, 1.1, 1.6]}
shared:                             # MODE_SHARED (sai-host --skills DIR; docs/skills.md)
  plane: yz                         # world axes of 2D skills (3D skills use xyz)
  scale: 0.01                       # m per skill unit (letters: 1 unit = 1 cm)
  max_autonomy_s: 10                # a skill drives through a dropout this long, then the lease expires
  status_hz: 10                     # SkillStatus telemetry
