# n5 on a windy day with MIL-F-8785C light turbulence (the sigma of a 15 kt wind at 20 ft,
# named, not the mean wind's own), a 5 m/s mean wind from the west: the hard day of the breezy-day
# acceptance (docs/air.md). Everything else is missions/n5.yaml. `plan` calls it NOT FLYABLE (best
# margin -0.170 with the budget of light turbulence's gusts; the load predicted to 6.0 deg RMS):
# n5 cannot be promised this day. `fly` flies it anyway, and says so (degraded at best).
# Five Skywalker X8 carriers hold a 2 kg load still at 40 m above the ground.
#
# The attachments are the paper's n = 5 geometry (section V), sampled once with seed 5 and
# written out: b_i = [Rz(2 pi i / 5 + 0.2 r) [1.2, 0], r'] with r in [-0.2, 0] rad and r' in
# [0, 1] m above the centre of mass (FRD z = -r'). Everything else is scaled to small electric
# fixed-wing carriers: 50 to 80 m cables with a compliant (bungee) section, so that a metre
# of carrier error changes the tension by 5 N instead of yanking the aircraft.
name: n5-light-w5
seed: 5
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488.0}
load:
  mass_kg: 2.0
  inertia_kgm2: [0.06, 0.06, 0.10]
  position_ned_m: [0, 0, -40]
  attitude_rpy_deg: [0, 0, 0]
  drag_area_m2: 0.05                # C_D A: a 25 x 25 x 15 cm payload broadside (C_D 1.05) and its thin spreader frame
  attachments_frd_m:
    - [1.2, -0.009, -0.383]
    - [0.38, 1.138, -0.408]
    - [-0.957, 0.724, -0.045]
    - [-0.991, -0.677, -0.049]
    - [0.327, -1.154, -0.999]
cables:
  # unstretched; the designer picks one per carrier. Why no longer: the line's drag in a gust turns
  # the pull at the load by about rho d C_D V L / 6 per m/s (0.12 N at 100 m), and n5's load, on
  # five soft lines, answers that. In the day's breeze (4 seeds, 6 periods, open loop) 60-120 m
  # lines held it to 2.96 deg RMS (12 deg at worst), 50-80 m to 1.59 deg (5.7 deg).
  length_m: {min: 50, max: 80}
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
  airspeed_min_mps: 14              # stall 9.3 m/s (aircraft/skywalker_x8/figures.yaml) plus margin
  airspeed_max_mps: 25
  bank_max_deg: 35
  flight_path_angle_max_deg: 10
  tension_max_n: 14                 # about 40 % of the carrier's weight
  tension_min_n: 2                  # keeps the cable taut
  separation_min_m: 10
  altitude_min_agl_m: 30
  # excess_thrust_max_mps2 and braking_max_mps2 are not given: the planner takes the model's own
  # figures over airspeed (figures.yaml: excess 4.79 to 0.88 m/s^2 and braking 1.31 to 3.05 m/s^2
  # from 14 to 25 m/s, from its propeller data and drag) less the default propulsion_reserve of
  # 45 %, kept for the autopilot's corrections
# The day: 5 m/s from the west at the team's height, and turbulence named light (air.turbulence
# below): MIL-F-8785C's light, the turbulence of a 15 kt wind at 20 ft, rougher than the
# turbulence this mean wind alone would bring over open grass.
wind: {ned_mps: [0, 5, 0]}
design: {method: fixed-wing, tilt_sensitivity_max_deg_per_m: 40}
flight: {duration_s: 120, setpoint_rate_hz: 50}
# The simulated world (the defaults, written out): RTK GNSS, IMU, baro, pitot, magnetometer and a
# tow-hook load cell through each autopilot's estimator; each autopilot's airframe model off the
# plant by a seeded few percent; Dryden turbulence of the day in one frozen field for the
# whole team. `world: ideal` (or `fly --world ideal`) gives the laboratory world for comparison.
world: realistic
sensors: rtk
model_error: {mass_sigma_frac: 0.02, lift_slope_sigma_frac: 0.04, drag_sigma_frac: 0.08, thrust_sigma_frac: 0.05}
air: {turbulence: {model: dryden, severity: light, field: one}}
# The closed-loop load controller (control/load.py; `fly --load-control off` for comparison): the
# team corrects its hooks along the cables from the load's own GNSS/INS pose, sent at 10 Hz on its
# own link (load_sensors: RTK position, 0.2 deg attitude, 0.1 s latency by default), learning what
# repeats every orbit.
load_control: on
