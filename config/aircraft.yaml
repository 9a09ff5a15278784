# Aircraft limits used for planning and guidance (the 7 m flying wing of the paper).
name: flying-wing-7m
airspeed_min_mps: 9.0           # = AIRSPEED_MIN on the autopilot (it DENIES CHANGE_SPEED below it)
airspeed_max_mps: 18.0          # AIRSPEED_MAX
cruise_airspeed_mps: 13.0       # informational only (checked to be a number): the airspeeds
approach_airspeed_mps: 11.0     #   flown are the landing file's waypoint airspeeds
max_bank_deg: 20.0              # differential-throttle roll authority is small
min_turn_radius_m: 40.0         # floor on top of eq. (12) R_min = V_g^2 / (g tan(phi_max))
max_wind_mps: 8.0               # worst wind the planner sizes turns for
