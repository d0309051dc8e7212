# As breezy.yaml with the guidance before docs/guidance.md's design, in the one field.
seed: 33
periods: 10
guidance: legacy
factors: {}
