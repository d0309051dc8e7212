# As breezy.yaml, the designed guidance in a turbulence generator per carrier (the model before the one field).
seed: 33
periods: 10
turbulence_field: independent
factors: {}
