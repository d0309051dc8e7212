# Stated performance of the skywalker_x8 model (ISA, 500 m above sea level, 3.364 kg).
# Placeholder: replaced by the point-performance analysis below.
stall_speed_mps: {value: 9.3}
max_level_speed_mps: {value: 27.0}
cruise_speed_mps: {value: 16.0}
climb_rate_quarter_weight_pull_mps: {value: 3.0}
bank_max_deg: {value: 45}
