# As breezy.yaml with the guidance before docs/guidance.md's design and a turbulence generator per
# carrier (the model before the one field): today's two changes undone, for comparison.
seed: 33
periods: 10
guidance: legacy
turbulence_field: independent
factors: {}
