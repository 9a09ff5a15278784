# crosswind daemon configuration (see docs/operations.md). Paths are relative to this file.
# Tunables (VF gains, radii, window limits, ...) are MAVLink parameters of component 191,
# persisted in state_dir; this file holds only what must be known before the link is up.
mavlink:
  connection: udpin:127.0.0.1:14551   # serial:/dev/ttyAMA0:921600 on the companion board
  component_id: 191
  system_id: 0                         # 0: adopt the autopilot's system id
  heartbeat_timeout_s: 3.0
  telemetry_rate_hz: 20.0
landing:
  pattern: landing/paper_table6.yaml
  aircraft: aircraft.yaml
policies:
  engage: on_guided                    # or request_guided
  final_phase: companion               # or autopilot (DO_LAND_START after LAND_NO_RETURN)
  hand_back: loiter                    # leave | loiter | rtl
  on_startup_in_guided: hand_back      # or replan
  telemetry_timeout_s: 2.0
  max_refusals: 5
altitude_frame: relative               # or amsl
state_dir: /var/lib/crosswind
logging:
  level: info
  tlog: true
  decisions: true
  min_free_mb: 500                     # at start, delete the oldest logs until this is free (0: keep all)
