# canopen HAL for a Jaco2-like arm on real CiA 402 drives on can0 (node ids 1..7). Bring the bus up
# first:  ip link set can0 up type can bitrate 1000000 restart-ms 100
# Seven drives with three PDOs each need ~2.6 kbit per cycle: 1 Mbit/s carries at most ~380 Hz,
# so run sai-rt with --rate 250 (docs/canopen.md, "Bus load").
canopen:
  interface: can0
  bitrate: 1000000
  mode: csv
  heartbeat_ms: 20
  heartbeat_timeout_ms: 100
  boot_timeout_ms: 3000
  sdo_timeout_ms: 200
  tpdo_miss_limit: 5
  enable_timeout_ms: 500
  quick_stop: estop
  quick_stop_decel: 4.0
  reset: communication
  pdo: {rpdo: 1, tpdo_state: 1, tpdo_velocity: 2}
  arms:
    - name: arm
      joints:
        - {node: 1, counts_per_rev: 16384, gear_ratio: 160, rated_torque: 30.5}
        - {node: 2, counts_per_rev: 16384, gear_ratio: 160, rated_torque: 30.5}
        - {node: 3, counts_per_rev: 16384, gear_ratio: 160, rated_torque: 30.5}
        - {node: 4, counts_per_rev: 16384, gear_ratio: 160, rated_torque: 30.5}
        - {node: 5, counts_per_rev: 16384, gear_ratio: 121, rated_torque: 6.8}
        - {node: 6, counts_per_rev: 16384, gear_ratio: 121, rated_torque: 6.8}
        - {node: 7, counts_per_rev: 16384, gear_ratio: 121, rated_torque: 6.8}
