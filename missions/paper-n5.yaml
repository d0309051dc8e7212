# The paper's own simulation, n = 5 (section V), written out as a mission: a 0.5 kg load with
# J = 0.01 I on 0.8 m cables of 700 N/m and 1 N s/m, attachments b_i = [Rz(2 pi i / 5 + 0.2 r)
# [1.2, 0], r'] with r in [-0.2, 0] rad and r' in [0, 1] m above the centre of mass (FRD z = -r'),
# sampled with numpy's default_rng(20) (nonstop_mav.paper.linear.paper_n5_attachments; written
# to full precision: the null-space basis N, and so the orbit A means, shifts with the digits). Of seeds
# 0-39 this one gives the paper's A (default_rng(seed), best conditioned of 1000) the largest
# minimum planned tension, 0.86 N. Method paper: lambda(s) = A (cos s, sin s), t = s (a 2 pi s
# period), cables planned without stretch and flown at their literal 0.8 m rest length.
#
#     nonstop-mav fly missions/paper-n5.yaml --carriers ideal --lockstep
name: paper-n5
world: ideal                      # the paper's own setup: ideal point-mass sensing, straight massless lines, calm air
seed: 20
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488.0}
load:
  mass_kg: 0.5
  inertia_kgm2: [0.01, 0.01, 0.01]
  position_ned_m: [0, 0, -40]
  attitude_rpy_deg: [0, 0, 0]
  drag_area_m2: 0                 # the paper's load feels no air
  attachments_frd_m:
    - [1.1995024753882713, -0.03455157792937463, -0.07163954720466492]
    - [0.3953313907272194, 1.1330106316825461, -0.0989666758185318]
    - [-0.9454469272547026, 0.7390061621831316, -0.9862883639667469]
    - [-0.9841115589212514, -0.686676371806679, -0.6940678823575867]
    - [0.3437474681284127, -1.1497119979174375, -0.4486884602631187]
cables:
  length_m: 0.8
  stiffness_n_per_m: 700
  damping_ns_per_m: 1.0
  rest_length: given                # the literal 0.8 m (pretensioned: shortened to carry T(0) at the start)
aircraft:                           # the paper's carriers are point masses, flown with --carriers ideal;
  model: skywalker_x8               # these fixed-wing limits only let `plan` say what an X8 makes of
  airspeed_min_mps: 14              # the paper's orbit (it cannot fly it: the carriers crawl at under
  airspeed_max_mps: 25              # 1 m/s on 0.8 m cables with a 2 pi s period)
  bank_max_deg: 35
  flight_path_angle_max_deg: 10
  tension_max_n: 14
  separation_min_m: 0.1
  altitude_min_agl_m: 30
design: {method: paper}             # period_s defaults to the paper's 2 pi s
flight: {duration_s: 62.83}          # ten periods
