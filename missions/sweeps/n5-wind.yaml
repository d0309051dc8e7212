# A campaign for missions/n5.yaml: the plan is made for calm air; each run flies it in the wind,
# line and load it draws. Run k draws from numpy's generator seeded with (seed, k).
seed: 1
periods: 3                                # each run flies 3 orbit periods (or duration_s: seconds)
factors:                                  # a number (fixed), {uniform: [lo, hi]}, {normal: [mean, sd]}, {choice: [...]}
  wind_speed_mps: {uniform: [0, 5]}       # the true mean wind, horizontal ...
  wind_from_deg: {uniform: [0, 360]}      # ... from this direction (deg from north)
  stiffness_scale: {normal: [1.0, 0.1]}   # true line stiffness / the mission's
  load_mass_scale: {uniform: [0.9, 1.1]}  # true load mass / the mission's
  attachment_error_m: {uniform: [0, 0.03]}  # each attachment point off by this much, random direction
  link_loss: {uniform: [0, 0.05]}         # share of each carrier's incoming packets lost
