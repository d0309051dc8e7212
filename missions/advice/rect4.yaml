# Four carriers on the corners of a 1.6 m x 0.8 m rectangle (a stretcher or a pallet), 2 kg,
# soft lines, calm air.
# In the style of missions/set/ (the laboratory world, straight massless lines: `--world
# realistic` plans it with the real lines). Refused as a new user first tried it (issue 13);
# kept for the designer's advice (planner/advice.py, tests/test_advice.py).
name: rect4
world: ideal
seed: 4
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488.0}
load:
  mass_kg: 2.0
  inertia_kgm2: [0.12, 0.45, 0.55]
  position_ned_m: [0, 0, -40]
  attitude_rpy_deg: [0, 0, 0]
  attachments_frd_m:
    - [0.8, 0.4, 0]
    - [-0.8, 0.4, 0]
    - [-0.8, -0.4, 0]
    - [0.8, -0.4, 0]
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
wind: {ned_mps: [0, 0, 0]}
design: {method: fixed-wing}
flight: {duration_s: 120, setpoint_rate_hz: 50}
