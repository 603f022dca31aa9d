truth_version: 1
run_id: fo_sway_a25_f1.0hz
test_type: forced_oscillation
description: sway sine series, first-order ATF on beta
seed: 25
spec:
  run_id: fo_sway_a25_f1.0hz
  test_type: forced_oscillation
  seed: 25
  duration_s: 20.0
  sample_rate_hz: 100.0
  internal_rate_hz: null
  format: csv
  verdict: null
  description: sway sine series, first-order ATF on beta
  meta:
    model: fighter_10pct
    le_flap_deg: 15.0
    te_flap_deg: 10.0
    aileron_deg: 5.0
    series_id: fighter_sway_cl_a25
  flow:
    mach: 0.12
    qbar_pa: 980.0
    velocity_mps: 40.0
    reynolds: 2900000.0
  geometry:
    span_m: 1.36
    area_m2: 0.465
  rig: null
  initial:
    phi_deg: 0.0
    p_deg_s: 0.0
  aero: null
  normal_force:
    cn0: 0.0
    cn_alpha: 0.0
  effects:
    turbulence:
      rms_cl: 0.0
      bandwidth_hz: 5.0
      shape: first_order
      damping_ratio: 0.7
    balance_noise:
      rms_cl: 0.0
    vibration:
      rms_cl: 0.0
      frequency_hz: 40.0
      damping_ratio: 0.02
    spikes:
      rate_per_s: 0.0
      amplitude_cl: 0.0
    encoder:
      noise_deg: 0.0
      resolution_deg: 0.0
    normal_force_noise:
      rms_n: 0.0
    time_skew:
      balance_delay_s: 0.0
    inertia_error:
      fraction: 0.0
  motion:
    motion: sway
    variable: beta_deg
    alpha_deg: 25.0
    mean_deg: 0.0
  forcing:
    type: sine
    frequency_hz: 1.0
    amplitude_deg: 5.0
    band_hz: null
    n_frequencies: 8
    lead_in_s: null
  response:
    column: cl
    static0: 0.0
    c_att: -0.05
    c_xdot: 0.0
    lags:
    - c_sep: -0.1
      t: 8.0
    noise_rms: 0.0002
    motion_noise_deg: 0.01
transfer_function:
  form: G(s) = c_att + c_xdot s + sum c_sep_i/(1 + T_i s), s = omega l/2V
  reference_length_m: 1.36
  l_over_2v_s: 0.017
  c_att: -0.05
  c_xdot: 0.0
  lags:
  - c_sep: -0.1
    T: 8.0
    time_constant_s: 0.136
  static_gain: -0.15
motion:
  variable: beta_deg
  mean_deg: 0.0
  frequencies_hz:
  - 1.0
  amplitudes_deg:
  - 5.0
  phases_rad:
  - 0.0
response_per_rad:
  reduced_frequency:
  - 0.106814
  in_phase:
  - -0.107797
  quadrature:
  - 0.0493883
  static_derivative:
  - -0.107797
  dynamic_derivative:
  - 0.462376
integration:
  internal_step_s: 0.0025
  lead_in_s: 2.72
