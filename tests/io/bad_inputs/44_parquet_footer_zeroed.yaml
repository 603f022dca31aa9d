run_id: 44_parquet_footer_zeroed
test_type: free_to_roll
model: corpus fighter
mach: 0.8
qbar_pa: 30000.0
velocity_mps: 265.0
span_m: 0.6
area_m2: 0.12
ixx_kgm2: 0.05
theta_deg: 8.0
