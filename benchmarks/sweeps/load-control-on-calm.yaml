# The load controller's 20-seed Monte Carlo (docs/history-load-control.md, measured before 2026-12-25): every
# run its own turbulence, sensor noise and model error (its own seed), calm air, the loop on.
#   nonstop-mav sweep missions/n5.yaml --spec benchmarks/sweeps/load-control-on-calm.yaml --runs 20
seed: 11
periods: 6
load_control: on
factors:
  model_error_scale: 1.0
  turbulence_wind_at_20ft_mps: 0
