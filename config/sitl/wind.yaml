# crosswind_sitl wind: steady vector + Dryden turbulence + optional 1-cosine gust.
# The endpoint's SIM_WIND_SPD / SIM_WIND_DIR / SIM_WIND_TURB change these live.
speed_mps: 3.0           # paper section 5: eastward crosswind 3 m/s in the landing runs
direction_from_deg: 270.0  # blowing FROM the west, i.e. towards the east (a crosswind on +X)
turbulence: false        # Dryden MIL-F-8785C (plant-reference section 4)
w20_mps: 3.0             # wind at 20 ft; sigma_w = 0.1 W20 (light 7.7, moderate 15.4 m/s)
gust: false              # one 1-cosine pulse
gust_start_s: 60.0
gust_duration_s: 3.0
gust_n_mps: 0.0
gust_e_mps: 3.0
gust_d_mps: 0.0
roll_gust_8785c: false   # p_g from MIL-F-8785C's own spectrum, not the JSBSim form (study only)
turbulence_scale:        # per-axis factors on the Dryden gusts, for sensitivity studies only
  u: 1.0                 # (e.g. crosswind campaign --plant wind.turbulence_scale.p=0: no roll
  v: 1.0                 # gust); 1 everywhere is MIL-F-8785C
  w: 1.0
  p: 1.0
  q: 1.0
  r: 1.0
