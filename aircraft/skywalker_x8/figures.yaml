# Stated performance of the skywalker_x8 model: 3.364 kg, ISA, 500 m above sea level, no wind.
# Computed from the published data alone by derive_figures.py (point performance, no JSBSim);
# tests/test_aircraft_model.py flies the JSBSim model and checks each figure (within 0.5 to 5 %); the
# along-track limits (excess thrust, braking) are checked against JSBSim's own steady thrust in
# tests/test_x8_stock_jsbsim.py.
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
excess_thrust_cruise_mps2:
  value: 3.55
  how: >-
    along-track specific force left for speeding up or climbing at the cruise speed (18 m/s):
    (full-throttle thrust 15.6 N - level-flight drag 3.7 N) / 3.364 kg
braking_cruise_mps2:
  value: 1.75
  how: >-
    along-track deceleration available at 18 m/s: (level-flight drag 3.7 N - the lowest steady
    thrust, -2.2 N: the propeller windmilling at throttle 0.34 while the motor brakes it
    regeneratively) / 3.364 kg; at throttle 0 the nearly stopped propeller gives only -1.3 N
    (1.48 m/s^2)
excess_thrust_by_airspeed_mps2:
  value: {14: 4.79, 18: 3.55, 22: 2.09, 25: 0.88}
  how: >-
    (full-throttle thrust - level-flight drag) / m at 14, 18, 22, 25 m/s; at sea level 4.98,
    3.67, 2.15, 0.89; 2.5 m/s^2 is left only below about 21 m/s
braking_by_airspeed_mps2:
  value: {14: 1.31, 18: 1.75, 22: 2.42, 25: 3.05}
  how: >-
    (level-flight drag - lowest steady thrust over throttle 0..1) / m at 14, 18, 22, 25 m/s, the
    lowest thrust at throttle 0.27 to 0.46 (-1.3 to -4.3 N); at sea level 1.33, 1.82, 2.53, 3.19
