# Sensor error models and estimator tuning of the SITL plant (crosswind_sitl.sensors / .estimator).
# Sensor classes are typical small-UAV parts; the paper gives none (paper-notes section 6). The
# aim is the paper's estimation errors (section 5): altitude 0.4-1.8 m, airspeed 0.5-1.2 m/s,
# lateral 2.1-3.5 m, attitude 0.5-2 deg. Units are in the key names; angles in radians.
sensors:
  gps:                          # u-blox M8/M9 class, no RTK
    rate_hz: 5.0                # ArduPilot GPS_RATE_MS 200
    latency_s: 0.15             # 0.1-0.2 s receiver + link latency (EK3_GPS_DELAY default 220 ms)
    horizontal_sigma_m: 0.6     # white part, per fix
    vertical_sigma_m: 1.2
    horizontal_drift_sigma_m: 2.2   # Gauss-Markov part (multipath, ionosphere): CEP ~2.7 m
    vertical_drift_sigma_m: 3.0
    drift_tau_s: 120.0
    velocity_sigma_mps: 0.12    # Doppler velocity, per axis (down x1.5)
    num_sats: 14
    enabled: true               # the loss switch (Simulator.set_gps_enabled changes it live)
  baro:                         # MS5611 class
    rate_hz: 10.0
    sigma_m: 0.25
    drift_sigma_m: 0.8          # thermal drift, bounded (Gauss-Markov)
    drift_tau_s: 300.0
  airspeed:                     # MS4525 differential pressure, sqrt law
    rate_hz: 10.0
    pressure_sigma_pa: 1.5      # ~0.1 m/s at 13 m/s
    pressure_offset_pa: 0.3     # residual zero offset after the pre-flight calibration
    scale: 1.08                 # true/assumed pressure ratio (ARSPD_RATIO 8 % off, pitot position
                                #   error): +3.9 % in V, ~0.5 m/s at 13 m/s
  imu:                          # MEMS, per sample at the physics rate
    gyro_sigma_rps: 0.003
    gyro_bias_sigma_rps: 0.002  # turn-on bias ~0.1 deg/s, drawn from the seed
    accel_sigma_mps2: 0.05
    accel_bias_sigma_mps2: 0.03
  mag:
    rate_hz: 10.0
    sigma_rad: 0.01             # 0.6 deg
    bias_rad: 0.01              # uncompensated soft iron / declination error, 0.6 deg
  rangefinder:                  # downward lidar at the CG (TF02 / Lightware SF class), slant range
    enabled: true               # only a companion reads it (DISTANCE_SENSOR); the plant does not
    rate_hz: 20.0
    sigma_m: 0.05
    min_m: 0.1
    max_m: 20.0
    max_tilt_deg: 40.0          # no return beyond this bank/pitch (off-axis reflection)

estimator:
  gps_delay_s: 0.15             # matches the receiver latency above
  gps_timeout_s: 1.0            # no fix for this long: gps_ok false, dead-reckoning
  accel_psd: 0.25               # (m/s^2)^2/Hz process noise: accel noise + tilt error x g + bias
  gps_pos_sigma_h_m: 2.0        # what the filter assumes per fix (white + correlated)
  gps_vel_sigma_mps: 0.25
  gps_vel_sigma_v_mps: 0.4
  baro_sigma_m: 0.5
  deadreckon_sigma_mps: 1.0     # airspeed along heading + frozen wind, during GPS loss
  att_kp: 0.15                  # complementary filter crossover, rad/s
  att_ki: 0.005                 # gyro bias learning (time constant ~kp/ki = 30 s)
  yaw_kp: 0.15
  accel_gate_g: 0.3             # skip the tilt correction when |f| is off g by more than this
  airspeed_tau_s: 0.3
  wind_tau_s: 8.0
  wind_min_airspeed_mps: 5.0
