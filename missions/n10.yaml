# Ten Skywalker X8 carriers hold a 4 kg load on a 1.2 m attachment ring (the paper's n = 10
# case: cables attached uniformly around the centre of mass, in its horizontal plane), 40 m
# above the ground. Cables have a compliant section (5 N/m) like missions/n5.yaml.
name: n10
seed: 10
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488.0}
load:
  mass_kg: 4.0
  inertia_kgm2: [1.5, 1.5, 2.9]
  position_ned_m: [0, 0, -40]
  attitude_rpy_deg: [0, 0, 0]
  attachments_frd_m:
    - [1.2, 0.0, 0.0]
    - [0.970820, 0.705342, 0.0]
    - [0.370820, 1.141268, 0.0]
    - [-0.370820, 1.141268, 0.0]
    - [-0.970820, 0.705342, 0.0]
    - [-1.2, 0.0, 0.0]
    - [-0.970820, -0.705342, 0.0]
    - [-0.370820, -1.141268, 0.0]
    - [0.370820, -1.141268, 0.0]
    - [0.970820, -0.705342, 0.0]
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
design: {method: fixed-wing, tilt_sensitivity_max_deg_per_m: 20}
flight: {duration_s: 120, setpoint_rate_hz: 50}
