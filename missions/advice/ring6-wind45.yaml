# missions/set/ring6-soft-wind.yaml in a 4.5 m/s wind instead of 3 m/s (six carriers on a 1.2 m ring,
# 2.5 kg, soft lines, wind from the west): refused as a new user first tried it (issue 13); kept
# for the designer's advice (planner/advice.py, tests/test_advice.py).
name: ring6-soft-wind45
# The set checks the planner's verdict against flight in the laboratory world (straight massless
# lines; stiff ones would need a stronger line than the realistic default): --world realistic flies it for real.
world: ideal
seed: 6
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488.0}
load:
  mass_kg: 2.5
  inertia_kgm2: [0.2, 0.2, 0.35]
  position_ned_m: [0, 0, -40]
  attitude_rpy_deg: [0, 0, 0]
  attachments_frd_m:
    - [1.2, 0.0, 0.0]
    - [0.6, 1.03923, 0.0]
    - [-0.6, 1.03923, 0.0]
    - [-1.2, 0.0, 0.0]
    - [-0.6, -1.03923, 0.0]
    - [0.6, -1.03923, 0.0]
cables:
  length_m: {min: 60, max: 120}
  stiffness_n_per_m: 5
  damping_ns_per_m: 1.5
aircraft:
  model: skywalker_x8
  airspeed_min_mps: 14
  airspeed_max_mps: 25
  bank_max_deg: 35
  flight_path_angle_max_deg: 10
  tension_max_n: 14
  tension_min_n: 2
  separation_min_m: 10
  altitude_min_agl_m: 30
wind: {ned_mps: [0, 4.5, 0]}
design: {method: fixed-wing}
flight: {duration_s: 120, setpoint_rate_hz: 50}
