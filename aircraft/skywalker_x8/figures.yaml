# Stated performance of the skywalker_x8 model: 3.364 kg, ISA, 500 m above sea level, no wind.
# Computed from the published data alone by derive_figures.py (point performance, no JSBSim);
# tests/test_aircraft_model.py flies the JSBSim model and checks each figure within 10 %.
stall_speed_mps:
  value: 9.31
  how: >-
    lowest steady level-flight speed; full trailing-edge-up elevon (25 deg) trims alpha to
    15.2 deg, just below C_L,max (17 deg), so elevon travel sets it
max_level_speed_mps:
  value: 27.12
  how: full-throttle thrust of the AXi 2826/12 on 4S with the 13 in propeller equals drag
cruise_speed_mps:
  value: 18.0
  how: >-
    the X8 trim speed of its model's authors (krisgry/x8 trims at 18 m/s); best L/D
    (11.0) is at 13.0 m/s, minimum level speed 9.31 m/s
climb_rate_quarter_weight_pull_mps:
  value: 5.35
  how: steady climb at 16 m/s airspeed, full throttle, with a force of W/4 pulling straight down
bank_max_deg:
  value: 45
  how: autopilot bank limit (load factor 1.41); planned orbits use up to about 35 deg
