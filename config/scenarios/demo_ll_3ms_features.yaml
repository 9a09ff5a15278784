# The demo scenario with the tuned beyond-the-paper set (issue #7); otherwise the paper's landing
# simulation (section 5, Table 6): L-L pattern (CASE 2), eastward crosswind
# 3 m/s (blowing FROM 270 deg, across the runway heading 0), start at A on course to B at the
# landing airspeed 13 m/s, 165 s. `crosswind sim config/scenarios/demo_ll_3ms.yaml`; the demo
# (`crosswind demo`) flies the same file over MAVLink.
name: demo-ll-3ms-wind-features
description: "the demo (paper Table 6, L-L, 3 m/s crosswind) with the tuned beyond-the-paper set: line gain, altitude lead, feasibility, balked landing, unstable-approach go-around, glide and crab limits (not acting at 3 m/s), rangefinder height, air-mass entry and go-around"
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
parameters:                             # beyond the paper: the tuned set (docs/campaigns.md, issue #7)
  CW_VF_KLINE: 0.5                      # line gain 5x the paper's 0.1: the soft line field left
                                        # metres of offset at G behind the slow course loop
  CW_WIND_SRC: 1                        # autopilot WIND message, else the own estimate
  CW_FEAS_ENABLE: 1                     # bearing feasibility (acts only when wind >= airspeed)
  CW_ALT_LEAD: 2                        # glide height command 2 s ahead (the height loop's lag)
  CW_BALK_ROLL: 4                       # balked landing beyond 4 deg of roll near the runway
  CW_BALK_SLOPE: 0.5                    # ... growing 0.5 deg per metre of height ...
  CW_BALK_SLP_XW: 1.5                   # ... only below 1.5 m/s of crosswind (flat at 3 m/s)
  CW_UNSTAB_ROLL: 15                    # unstable approach: beyond 15 deg after G, above the flare
  CW_GLIDE_MAX: 4                       # a final no steeper than 4 deg (the idle glide is ~3 deg) ...
  CW_GLIDE_XW: 4.5                      # ... only from 4.5 m/s of crosswind: not at 3 m/s (the
                                        # longer pattern gave mixed window rates at 3-4 m/s)
  CW_CRAB_MAX: 40                       # approach airspeed >= crosswind / sin 40: from 7.1 m/s on
  CW_RNG_LAND: 1                        # from G, the height by the plant's lidar (DISTANCE_SENSOR)
  CW_TROCHOID: 1                        # entry / go-around paths in the air mass (not flown here:
                                        # the demo starts at A and lands on the first approach)
  # Off on purpose: CW_FF_ENABLE and CW_WIND_PLACE add nothing on top of the line gain in the
  # campaigns (7 m/s L-L 43 -> 35 of 60 with them); CW_WIND_RMIN shrinks the L-L radius from
  # 124 to 72 m and this very run then misses G laterally.
