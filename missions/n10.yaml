# Ten Skywalker X8 carriers hold a 4 kg load on a 1.2 m attachment ring (the paper's n = 10
# case: cables attached uniformly around the centre of mass, in its horizontal plane), 40 m
# above the ground. Cables have a compliant section (5 N/m; missions/n5.yaml flies 10 N/m).
name: n10
seed: 10
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488.0}
load:
  mass_kg: 4.0
  inertia_kgm2: [1.5, 1.5, 2.9]
  position_ned_m: [0, 0, -40]
  attitude_rpy_deg: [0, 0, 0]
  drag_area_m2: 0.08                # C_D A: a 30 x 30 x 20 cm payload broadside (C_D 1.05) and its thin 2.4 m ring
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
  # The line itself (the realistic world; `world: ideal` flies straight massless lines): these
  # are the defaults, written out. 0.3 mm UHMWPE braid with a shock-cord elastic at the load,
  # cut per cable to give stiffness_n_per_m (mission.DEFAULT_LINE says why this line).
  line: {diameter_m: 0.0003, mass_kg_per_m: 5.5e-5, axial_stiffness_n: 2900, axial_damping_ns: 1.8,
         cd_normal: 1.1, cd_tangential: 0.01}
  elastic: {stiffness_length_n: 25, damping_length_ns: 7, mass_kg_per_m: 0.007, diameter_m: 0.003}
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
# The day: a light breeze, 3 m/s from the west at the team's height (about 2 m/s at 10 m:
# Beaufort 2, leaves rustle), and the turbulence that breeze brings over open grass (MIL-F-8785C's
# profile from the mean wind, physics.air: sigma_u 0.27, sigma_w 0.19 m/s at 90 m). A light
# severity in calm air is not a day that happens: light is the turbulence of a 15 kt wind at 20 ft.
wind: {ned_mps: [0, 3, 0]}
design: {method: fixed-wing, tilt_sensitivity_max_deg_per_m: 20}
flight: {duration_s: 120, setpoint_rate_hz: 50}
# The simulated world (the defaults, written out): RTK GNSS, IMU, baro, pitot, magnetometer and a
# tow-hook load cell through each autopilot's estimator; each autopilot's airframe model off the
# plant by a seeded few percent; Dryden turbulence of the day's breeze in one frozen field for the
# whole team. `world: ideal` (or `fly --world ideal`) gives the laboratory world for comparison.
world: realistic
sensors: rtk
model_error: {mass_sigma_frac: 0.02, lift_slope_sigma_frac: 0.04, drag_sigma_frac: 0.08, thrust_sigma_frac: 0.05}
air: {turbulence: {model: dryden, severity: wind, field: one}}
# The closed-loop load controller (control/load.py; `fly --load-control off` for comparison): the
# team corrects its hooks along the cables from the load's own GNSS/INS pose, sent at 10 Hz on its
# own link (load_sensors: RTK position, 0.2 deg attitude, 0.1 s latency by default), learning what
# repeats every orbit.
load_control: on
