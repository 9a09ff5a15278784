# The demo scenario with the beyond-the-paper features on (issue #7); otherwise the paper's landing
# simulation (section 5, Table 6): L-L pattern (CASE 2), eastward crosswind
# 3 m/s (blowing FROM 270 deg, across the runway heading 0), start at A on course to B at the
# landing airspeed 13 m/s, 165 s. `crosswind sim config/scenarios/demo_ll_3ms.yaml`; the demo
# (`crosswind demo`) flies the same file over MAVLink.
name: demo-ll-3ms-wind-features
description: "the demo (paper Table 6, L-L, 3 m/s crosswind) with the helpful wind-aware features and the balked landing on"
landing: ../landing/paper_table6.yaml   # paths are relative to this file
aircraft: ../aircraft.yaml
plant: ../sitl                          # crosswind_sitl configuration directory
mode: ll                                # straight | helix | ll | auto (CW_PAT_MODE)
seed: 1
duration_s: 165.0
telemetry_rate_hz: 20.0                 # guidance updates per simulated second (the daemon's)
wind:
  speed_mps: 3.0
  direction_from_deg: 270.0
  turbulence_w20_mps: off               # Dryden W20 in m/s, or off
sensor_noise: true
initial:                                # airborne, trimmed; local NED about the pattern origin
  north_m: 0.0                          # A
  east_m: 0.0
  altitude_m: 30.0                      # above the runway: A is 580 m AMSL, runway 550 m
  course_deg: 0.0
  airspeed_mps: 13.0
parameters:                             # beyond the paper (docs/campaigns.md, issue #7)
  CW_WIND_SRC: 1                        # autopilot WIND message, else the own estimate
  CW_FF_ENABLE: 1                       # curvature feed-forward on arcs and helices
  # CW_WIND_RMIN stays 0: with the 3 m/s estimate instead of CW_WIND_MAX it shrinks the L-L
  # radius from 124 to 72 m, the tighter arcs saturate the differential throttle and this very
  # run then misses G laterally (8.1 m estimated, in process)
  CW_WIND_PLACE: 1                      # circuit side and final length for the wind
  CW_FEAS_ENABLE: 1                     # bearing feasibility
  CW_BALK_ROLL: 4                       # balked landing beyond 4 deg of roll near the runway
