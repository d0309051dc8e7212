# The breezy-day acceptance (docs/air.md): 20 runs of 10 periods, each its own turbulence, sensor
# noise and model error (its own seed), everything else the mission's; the same seeds in every
# breezy-*.yaml, so their rows compare run for run.
#   nonstop-mav sweep missions/n5.yaml --spec benchmarks/sweeps/breezy.yaml --runs 20
seed: 33
periods: 10
factors: {}
