truth_version: 1
run_id: fo_sway_a25_sweep
test_type: forced_oscillation
description: Schroeder multi-sine over 0.2-4 Hz, same transfer function
seed: 26
spec:
  run_id: fo_sway_a25_sweep
  test_type: forced_oscillation
  seed: 26
  duration_s: 60.0
  sample_rate_hz: 100.0
  internal_rate_hz: null
  format: csv
  verdict: null
  description: Schroeder multi-sine over 0.2-4 Hz, same transfer function
  meta:
    model: fighter_10pct
    le_flap_deg: 15.0
    te_flap_deg: 10.0
    aileron_deg: 5.0
    series_id: fighter_sway_cl_a25_sweep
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
    type: sweep
    frequency_hz: null
    amplitude_deg: 5.0
    band_hz:
    - 0.2
    - 4.0
    n_frequencies: 12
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
  - 0.2
  - 0.55
  - 0.883333
  - 1.23333
  - 1.58333
  - 1.93333
  - 2.26667
  - 2.61667
  - 2.96667
  - 3.31667
  - 3.65
  - 4.0
  amplitudes_deg:
  - 0.915373
  - 0.915373
  - 0.915373
  - 0.915373
  - 0.915373
  - 0.915373
  - 0.915373
  - 0.915373
  - 0.915373
  - 0.915373
  - 0.915373
  - 0.915373
  phases_rad:
  - -0.0
  - -0.523599
  - -1.5708
  - -3.14159
  - -5.23599
  - -7.85398
  - -10.9956
  - -14.6608
  - -18.8496
  - -23.5619
  - -28.7979
  - -34.5575
response_per_rad:
  reduced_frequency:
  - 0.0213628
  - 0.0587478
  - 0.0943525
  - 0.131737
  - 0.169122
  - 0.206507
  - 0.242112
  - 0.279497
  - 0.316882
  - 0.354267
  - 0.389872
  - 0.427257
  in_phase:
  - -0.147162
  - -0.131908
  - -0.113704
  - -0.0973775
  - -0.0853288
  - -0.0768147
  - -0.0710457
  - -0.0666678
  - -0.0634653
  - -0.0610713
  - -0.0593214
  - -0.0578845
  quadrature:
  - 0.0166053
  - 0.0384953
  - 0.0480853
  - 0.0499312
  - 0.0477991
  - 0.0442995
  - 0.0407633
  - 0.0372688
  - 0.0341352
  - 0.0313777
  - 0.0290732
  - 0.0269497
  static_derivative:
  - -0.147162
  - -0.131908
  - -0.113704
  - -0.0973775
  - -0.0853288
  - -0.0768147
  - -0.0710457
  - -0.0666678
  - -0.0634653
  - -0.0610713
  - -0.0593214
  - -0.0578845
  dynamic_derivative:
  - 0.777297
  - 0.655263
  - 0.509634
  - 0.37902
  - 0.28263
  - 0.214518
  - 0.168365
  - 0.133342
  - 0.107722
  - 0.0885708
  - 0.0745713
  - 0.0630761
integration:
  internal_step_s: 0.0025
  lead_in_s: 2.72
