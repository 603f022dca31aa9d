# rollpipe example configuration: runs the pipeline over the bundled sample runs.
#   rollpipe run configs/example.yaml            (what `make demo` does)
#   rollpipe validate configs/example.yaml       (check config and run files only)
# Paths in this file are relative to this file's folder; --runs/--out on the command
# line are relative to the current folder. A misspelt key is an error, not ignored.

# Run files to process: globs of data files and/or sidecars. A run is
# <run_id>.csv|.parquet|.mat plus <run_id>.yaml (docs/RUN_FORMAT.md), or a bare data file
# whose metadata the run log / meta_defaults supply; *.truth.yaml is ignored.
runs:
  - ../sample_runs/*

# A campaign's own files (docs/RUN_FORMAT.md, "A campaign's own files"); all optional:
# columns:          source column -> run-file column, or {column: ..., unit: <source unit>}
#   t: time_s       (units: deg/rad, deg/s / rad/s, s/ms, Pa/psf, m/s / ft/s, N/lbf,
#   Roll: {column: phi_deg, unit: rad}     and N m for cl and cn: divided by qbar S b)
# run_log: campaign_log.csv   one row per run: run_id + metadata keys
# meta_defaults: {bearing_radius_m: 0.02}   keys shared by every run
# Key by key: a run's sidecar > its run-log row > meta_defaults. `rollpipe inspect FILE
# --config CONFIG` shows what applied and suggests a columns: map.

# Output folder: <out>/<run_id>/NN_<stage>.parquet and <out>/verdicts.{parquet,csv}.
out: ../out

# Runs processed in parallel (processes). --jobs overrides.
jobs: 1

# A run's wall-clock limit [s] (null: none; --run-timeout overrides). Set, every run of
# `rollpipe run` goes to a worker process (even with jobs: 1); a run still going after
# this long is killed, retried once, then given an error row, and the batch goes on.
run_timeout_s: null

# Stage order per test type, checked against the registry when the config loads.
# Design card: free_to_roll: ingest -> friction -> filter -> fuzzy_fit -> derivatives
# -> classify; forced_oscillation: ingest -> frequency_response -> atf_fit -> compare.
# Forced-oscillation runs of one frequency series (series_id, or the default key of
# docs/RUN_FORMAT.md) are fitted together by the group stages atf_fit and compare, whose
# results go to <out>/series/<series_id>.parquet and onto every run of the series.
pipeline:
  free_to_roll: [ingest, friction, filter, fuzzy_fit, derivatives, classify, discrepancy]
  forced_oscillation: [ingest, frequency_response, atf_fit, compare]

# Per-stage settings; every key is optional (the values below are the defaults).
stages:
  ingest:
    # Differentiator for p and p': savgol (Savitzky-Golay, default), butter (zero-phase
    # Butterworth then central differences) or pchip (the paper's monotone cubic; it
    # interpolates encoder noise: rates 20 % wrong at 0.05 deg noise, clean data only).
    differentiator: savgol
    # Savitzky-Golay window in periods of the run's window frequency, and order.
    # 0.35 periods with order 5 passes harmonics to ~10x the roll frequency.
    diff_window_periods: 0.35
    diff_window_s: null          # a fixed window [s] instead, if set
    polyorder: 5
    cutoff_factor: 10.0          # butter only: cutoff = factor x window frequency
    # The window frequency (free-to-roll): the swings' median frequency where the run
    # has at least min_swings half-swings (extrema with swing_delta_deg of hysteresis),
    # else the peak of the roll spectrum (f_dominant_hz). On a run that drops between
    # wells the peak is the slow drift, the swings are the in-well oscillation whose
    # rate the window must pass. Scalars: diff_window_source (swings | spectrum),
    # swing_frequency_hz, window_frequency_hz. Forced oscillation: the motion's frequency.
    min_swings: 6                # three cycles
    swing_delta_deg: 0.5         # the discrepancy loop's hysteresis
    # Local frequency / amplitude: harmonic fits over sliding windows of this many
    # periods of the window frequency (>= 1 period), every stride, interpolated.
    harmonic_window_periods: 2.0
    harmonic_stride_s: null      # default: window / 8
    freq_min_hz: null            # search band; default: one period per window ...
    freq_max_hz: null            # ... to 8x the window frequency (<= 0.2 x sample rate)
    # Missing values in required columns: rows dropped and counted (then resampled
    # onto the uniform grid) if no gap is longer than this and in all no more than
    # this fraction is missing; otherwise the run is an error.
    max_gap_samples: 10
    max_missing_fraction: 0.02

  friction:
    # auto: the paper's method (bearing_mu x bearing_radius_m x radial load, as the
    # equivalent viscous torque of the local harmonic oscillation) where the metadata
    # has the bearing data, else the inertial one: Ixx phi'' - qbar S b cl regressed on
    # sign(p) N and p, every term through one zero-phase low-pass. The inertial
    # estimate is reported beside the paper's whenever it can be computed.
    method: auto
    stick_rate_deg_s: 1.0        # slower samples count as stuck: out of the regression
    stick_guard_periods: 0.0     # also drop samples this many filter periods around them
    robust: true                 # Huber weights against balance spikes
    significance_z: 2.0          # 'significant' when estimate > z x standard error
    filter_cutoff_factor: 6.0    # low-pass cutoff, multiples of the dominant roll frequency
    filter_cutoff_hz: null       # or a fixed cutoff [Hz]

  filter:
    # The paper's model-based filter: the structure is chosen on all points first, then
    # points far from the prediction are dropped in passes with a falling threshold,
    # refitting each time (pass log in the artifact; `kept`, `removed_in_pass`).
    mode: mad                    # mad: residual / robust SD (keeps the zero crossings);
                                 # percent: the paper's |residual / prediction| rule
    thresholds: []               # default: 6, 4, 3, 2.5 robust SD (or 1000..50 %)
    r2_target: null              # stop once R^2 on kept points reaches this (paper: 0.8)
    max_removed_fraction: 0.2    # never remove more than this
    target: cl_balance
    inputs: [alpha_rad, beta_rad, phi_rad, p_hat, alphadot_hat, betadot_hat]
    nodes: null                  # fixed structure {input: nodes}; null: searched
    cv_blocks: 5                 # contiguous time blocks for search and held-out R^2
    max_rules: 64

  fuzzy_fit:
    # Takagi-Sugeno fuzzy model (hat memberships, linear rules, damped least squares).
    # Default target is the aerodynamic balance moment (the bearing stays in the rig's
    # equation of motion); `cl_corr` reproduces the paper. The paper's eight inputs add
    # k_local and mach (constant inputs drop out): on a free decay k_local acted as an
    # amplitude proxy and spoilt the damping, so rollpipe's default is the state + rates.
    target: cl_balance
    inputs: [alpha_rad, beta_rad, phi_rad, p_hat, alphadot_hat, betadot_hat]
    nodes: null                  # e.g. {beta_rad: 3, p_hat: 2}; null: chosen by held-out blocks
    mode: lstsq                  # lms: the paper's iterative update (slow; for comparison)
    cv_blocks: 5
    max_rules: 64
    max_nodes: 8
    min_gain: 0.01               # the search stops below this relative held-out gain
    ridge: 1.0e-6
    use_filter: true             # fit on the filter's kept points
    estimator: auto              # auto (lstsq on a limit cycle, elsewhere ml where its
                                 #   correction is significant, else lstsq), lstsq, iv (instrumental variables), iv_auto
                                 #   (iv unless it fits much worse) or ml (the filter-error
                                 #   correction of stiffness and damping): ml removes the
                                 #   turbulence bias of least squares' damping on
                                 #   turbulence-driven runs (docs/IDENTIFICATION.md)
    iv_delay_s: 0.15             # iv: instruments = the inputs this much earlier
    iv_max_mse_increase: 0.25    # iv_auto: largest residual increase that keeps iv
    auto_alpha: 0.01             # auto: ml where the Wald test "the correction is at most
                                 #   a constant" has p below this
    auto_deterministic_alpha: 0.01  # auto: lstsq where the roll angle's envelope is
                                 #   steadier than all but this fraction of Gaussian surrogates
    auto_deterministic_max_cv: 0.25  # auto: and its coefficient of variation at most this
    ml_max_stuck: 0.5            # ml: bearing stuck more than this: not_identifiable
    ml_misfit_p: 0.001           # ml: innovations whiteness p below this: not used
    ml_correction: local         # ml: one dK, dD per knot at the equilibria (local) or one (uniform)
    ml_knot_gap_deg: 8.0         # ml, local: knots added into wider gaps between them [deg]

  derivatives:
    # Central differences of the fitted model at every kept point: the paper's partials
    # and combinations, the totals along the rig's path (dcl_dphi_total = -K,
    # damping_total) and an identifiability measure per partial (<name>_ident in [0, 1]).
    rel_step: 0.05               # step as a fraction of the local cell width
    ident_queries: 100
    ident_bandwidth: 0.5
    ident_max_width: 0.3
    ident_max_data: 3000
    structure_tolerance: 0.01    # structures within 1 % held-out RMS of the best are
    max_structures: 8            #   equally good; up to 8 refitted for the spread (0: off)
    bootstrap: 40                # moving-block bootstrap replicates: SEs of the totals
    seed: 0                      # (sampling errors at the fitted structure; 0 = off)

  classify:
    # The verdict (precedence divergent, wing_drop, wing_rock, roll_off, stable) from
    # the motion and the path stiffness K = -dcl_dphi_total; the paper's wing-drop
    # criterion on its partials is reported beside it (wing_drop_times_paper_s).
    swing_delta_deg: 0.5         # hysteresis of a swing reversal
    window_s: 1.0                # shortest averaging window for the roll wells
    dwell_s: 1.0                 # least time near a level for it to be a well
    well_bandwidth_deg: 1.0      # kernel width of the averaged roll angle's density
    drop_min_deg: 5.0            # least distance between two wells of a wing drop
    barrier_max_dip: 0.5         # an interior well whose barrier density exceeds this fraction of the lower peak is no well
    settle_s: 1.0                # a departure counts once the averaged roll stays this long in the new well [s]
    wing_rock_min_amp_deg: 2.0   # limit cycle: least amplitude (half peak-to-peak)
    wing_rock_max_cv: 0.35       #   and most spread of swing amplitudes and periods
    min_cycles: 5                #   over at least this many swings of the second half
    growth_factor: 2.0           # envelope growth over the second half: not sustained
    roll_off_min_deg: 3.0        # mean roll of the second half that is a roll-off
    stop_margin_deg: 2.0         # within this of roll_stop_deg counts as reaching it
    k_n_se: 2.0                  # K against the run beyond this many standard errors
    small_cl: 0.005              # paper's criterion: a "small" Cl contribution
    merge_s: 0.25                # flagged points closer than this are one instant
    # Stationary stable runs: aerodynamic damping and stiffness by maximum likelihood
    # (docs/CLASSIFY.md; scalars damping_ml, stiffness_ml and their _se, ml_status), the
    # friction stage's bearing kept in the rig's equation of motion (the filter-error
    # method); not_identifiable where the bearing is stuck more than ml_max_stuck.
    ml: true
    ml_max_stuck: 0.5
    ml_min_duration_s: 10.0      # shortest stationary stretch [s]
    ml_misfit_p: 0.001           # innovations whiteness p below this: estimates withheld
    ml_max_stiffness_se: 0.3     # stiffness SE (log scale) above this: not_identifiable

  discrepancy:
    # The loop (DOMAIN.md): replay the fuzzy model of cl_balance in an ideal rig over
    # windows restarted from the measured state and over the whole run; test the rig
    # candidates (bearing friction, inertia error, balance-encoder skew) on the
    # balance-vs-inertia identity; extend the rig (or refit on the shifted balance)
    # and keep the extension only if it scores better on held-out blocks: the window
    # replay's error on deterministic motion, the filter's innovations likelihood where
    # turbulence drives it.
    window_periods: 4.0          # replay window in dominant periods
    min_window_s: 1.0            #   but at least this long
    n_blocks: 5                  # held-out time blocks for the gain
    cutoff_factor: 3.0           # identity low-pass corner in dominant frequencies
    t_min: 2.0                   # identity t-statistic that makes a rig term a candidate
    score: auto                  # replay | innovations | auto (replay where the envelope
                                 #   test calls the motion deterministic, else innovations)
    min_gain_pct: 5.0            # least held-out replay gain that accepts an extension
    min_gain_nats: 10.0          # least held-out log-likelihood gain (innovations score)
    gain_alpha: 0.025            #   and beyond Student's t over the blocks at this
                                 #   one-sided level; two or more accepted: each must add
                                 #   to the others (drop-one), else confounded
    max_value_se: 0.3            # named cause's parameter SE above this (relative): not_identifiable
    adequacy_alpha: 0.01         # the accepted model's innovation whiteness below this:
    adequacy_lags: 20            #   unexplained (Ljung-Box lags), unless the extension
    adequacy_explained: 0.9      #   removes this much of the baseline's misfit
    iv_delay_s: 0.15             # the estimators' check (evidence, not a cause): IV refit's instrument delay

  frequency_response:
    se: spectral                 # sine SEs: spectral sandwich (coloured noise), hac, ols
    detrend: true                # sine: remove mean and linear trend
    sweep_detrend: mean          # sweeps: mean only (a fitted ramp leaks into every line)
    half_window: 3               # sweeps: lines each side for the noise variance
  atf_fit:
    n_lags: 0                    # 0: choose 1 or 2 lags (BIC; a 2nd only if significant)
    rate_term: auto              # C_xdot s term: true, false or auto
    selection: bic               # bic, aicc, cv (leave one frequency out)
  compare:
    n_blocks: 5                  # sweeps: contiguous held-out time blocks
    min_sine_runs: 4             # sine series: hold each run out, fit on the others
    smooth_motion: true          # simulate on the motion smoothed with the ingest window

# The readable report: <out>/report.md (verdict table, problems found, plots), the
# static HTML pages (<out>/index.html, <out>/<run_id>/index.html, series/ and campaigns/
# pages; `rollpipe report OUT` rewrites them) and PNGs per run and stage
# (<out>/<run_id>/ingest.png ...). dpi: of the PNGs (72: 576 px wide).
report:
  plots: true
  dpi: 72
