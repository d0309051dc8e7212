# As breezy.yaml, in MIL-F-8785C's moderate turbulence (the sigma of a 30 kt wind at 20 ft), for
# the plans of missions/days/*-light-w5.yaml: the plan made for light air, flown in moderate.
seed: 33
periods: 10
factors:
  turbulence_wind_at_20ft_mps: 15.43
