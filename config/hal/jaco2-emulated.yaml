# canopen HAL for the Kinova Jaco2 (7 joints), with the drives emulated in-process
# (interface: emulator): the whole CANopen path (NMT, SDO configuration, SYNC, PDOs, the CiA 402
# state machine, heartbeats) runs over a socket pair, so it works on any machine:
#   sai-rt --robot config/robots/jaco2.yaml --hal canopen --hal-config config/hal/jaco2-emulated.yaml
# For real drives copy this file, set interface: can0 and the joints' units. Format: docs/canopen.md.
canopen:
  interface: emulator
  bitrate: 1000000
  mode: csv                  # csv: cyclic synchronous velocity (9); csp: position (8)
  heartbeat_ms: 50           # producer time written to each drive's 0x1017
  heartbeat_timeout_ms: 400  # consumer: no heartbeat for this long -> Fault naming the node
  boot_timeout_ms: 3000
  sdo_timeout_ms: 500
  # consecutive cycles without a node's TPDOs -> Fault. 250 (250 ms at 1 kHz) because this file
  # is for trying the backend on a development machine, whose non-RT scheduler stalls the servo
  # thread for tens of ms at random (a 57 ms stall faulted the arm at 50); real drives on an RT
  # kernel: jaco2-can0.yaml keeps a tight limit.
  tpdo_miss_limit: 250
  enable_timeout_ms: 1000
  quick_stop: estop          # drive quick stop on: estop | hold | never
  quick_stop_decel: 4.0      # rad/s^2 at the joint (0x6085)
  reset: communication       # NMT reset at bring-up: communication | node | none
  pdo: {rpdo: 1, tpdo_state: 1, tpdo_velocity: 2}
  emulator: {motor_tau_s: 0.005}
  arms:
    - name: arm
      joints:   # Kinova KA-75+ (1-4) and KA-58 (5-7) actuators: 160:1 harmonic gear, 14-bit motor encoder
        - {node: 1, counts_per_rev: 16384, gear_ratio: 160, direction: 1, offset: 0.0, rated_torque: 30.5}
        - {node: 2, counts_per_rev: 16384, gear_ratio: 160, direction: 1, offset: 0.0, rated_torque: 30.5}
        - {node: 3, counts_per_rev: 16384, gear_ratio: 160, direction: 1, offset: 0.0, rated_torque: 30.5}
        - {node: 4, counts_per_rev: 16384, gear_ratio: 160, direction: -1, offset: 0.0, rated_torque: 30.5}
        - {node: 5, counts_per_rev: 16384, gear_ratio: 121, direction: 1, offset: 0.0, rated_torque: 6.8}
        - {node: 6, counts_per_rev: 16384, gear_ratio: 121, direction: 1, offset: 0.0, rated_torque: 6.8}
        - {node: 7, counts_per_rev: 16384, gear_ratio: 121, direction: 1, offset: 0.0, rated_torque: 6.8}
