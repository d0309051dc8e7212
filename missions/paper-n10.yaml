# The paper's own simulation, n = 10 (section V), written out as a mission: ten attachments on a
# 1.2 m ring around the centre of mass (nonstop_mav.paper.linear.ring_attachments, written to
# full precision: the null-space basis N, and so what A means, shifts with the digits), the
# paper's 0.5 kg load with J = 0.01 I, 0.8 m cables of 700 N/m and 1 N s/m, the paper's A from
# default_rng(10). Method paper: lambda(s) = A (cos s, sin s), t = s (a 2 pi s period), cables
# planned without stretch, flown at their literal rest length.
# This A plans a minimum tension of only 0.30 N (the best of the 20 baseline seeds), and flown
# the lines do go slack now and then: 41 slack events in ten periods with setpoints at every 4 ms
# step (19 with cables: {rest_length: pretensioned}), 63 over MAVLink at 50 Hz, where the ideal
# carriers extrapolate each setpoint along its velocity; the load still holds within 9 mm and
# 0.3 deg. The paper's n = 5 draw (paper-n5.yaml) keeps every cable taut.
#
#     nonstop-mav fly missions/paper-n10.yaml --carriers ideal --lockstep
name: paper-n10
world: ideal                      # the paper's own setup: ideal point-mass sensing, straight massless lines, calm air
seed: 10
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488.0}
load:
  mass_kg: 0.5
  inertia_kgm2: [0.01, 0.01, 0.01]
  position_ned_m: [0, 0, -40]
  attitude_rpy_deg: [0, 0, 0]
  drag_area_m2: 0                 # the paper's load feels no air
  attachments_frd_m:
    - [1.2, 0.0, 0.0]
    - [0.9708203932499369, 0.7053423027509678, 0.0]
    - [0.37082039324993693, 1.141267819554184, 0.0]
    - [-0.3708203932499368, 1.1412678195541843, 0.0]
    - [-0.9708203932499367, 0.7053423027509679, 0.0]
    - [-1.2, 1.4695761589768238e-16, 0.0]
    - [-0.9708203932499371, -0.7053423027509677, 0.0]
    - [-0.37082039324993704, -1.141267819554184, 0.0]
    - [0.37082039324993665, -1.1412678195541843, 0.0]
    - [0.9708203932499367, -0.705342302750968, 0.0]
cables:
  length_m: 0.8
  stiffness_n_per_m: 700
  damping_ns_per_m: 1.0
aircraft:                           # the paper's carriers are point masses, flown with --carriers ideal;
  model: skywalker_x8               # these fixed-wing limits only let `plan` say what an X8 makes of
  airspeed_min_mps: 14              # the paper's orbit (it cannot fly it: the carriers crawl at under
  airspeed_max_mps: 25              # 1 m/s on 0.8 m cables with a 2 pi s period)
  bank_max_deg: 35
  flight_path_angle_max_deg: 10
  tension_max_n: 14
  separation_min_m: 0.1
  altitude_min_agl_m: 30
design: {method: paper}
flight: {duration_s: 62.83}
