# A campaign for missions/n5.yaml in the realistic world: the plan is made for calm air and the
# mission's sensors; each run flies it in the wind, turbulence, line, load, sensors and model
# error it draws (and its own noise, model error and turbulence from its own seed in any case).
# Run k draws from numpy's generator seeded with (seed, k).
seed: 1
periods: 3                                 # each run flies 3 orbit periods (n5: 60 s, n10: 98 s)
factors:
  wind_speed_mps: {uniform: [0, 4]}         # the true mean wind, horizontal ...
  wind_from_deg: {uniform: [0, 360]}        # ... from this direction (deg from north)
  turbulence_wind_at_20ft_mps: {choice: [0, 3.86, 7.72]}  # Dryden: none, half of light, light (the mission's)
  stiffness_scale: {normal: [1.0, 0.1]}     # true line stiffness / the mission's
  load_mass_scale: {uniform: [0.9, 1.1]}    # true load mass / the mission's
  attachment_error_m: {uniform: [0, 0.03]}  # each attachment point off by this much, random direction
  sensor_noise_scale: {uniform: [0.5, 2]}   # every sensor's noise, bias and drift / the mission's
  model_error_scale: {uniform: [0, 2]}      # every autopilot model-error sigma / the mission's
  link_loss: {uniform: [0, 0.03]}           # share of each carrier's incoming packets lost
