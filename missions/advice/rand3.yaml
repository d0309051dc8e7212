# Three carriers on a random set of attachments (numpy default_rng(3): on a 1.2 m circle at
# 2 pi i / 3 + U(-0.3, 0.3) rad, U(0, 0.6) m above the centre of mass), 2 kg, soft lines, calm air.
# In the style of missions/set/ (the laboratory world, straight massless lines: `--world
# realistic` plans it with the real lines). Refused as a new user first tried it (issue 13);
# kept for the designer's advice (planner/advice.py, tests/test_advice.py).
name: rand3
world: ideal
seed: 3
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488.0}
load:
  mass_kg: 2.0
  inertia_kgm2: [0.2, 0.2, 0.35]
  position_ned_m: [0, 0, -40]
  attitude_rpy_deg: [0, 0, 0]
  attachments_frd_m:
    - [1.163, -0.295, -0.142]
    - [-0.777, 0.914, -0.349]
    - [-0.833, -0.864, -0.26]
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
