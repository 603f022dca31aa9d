# The campaign sample: five runs of one configuration at theta 2-10 deg. The chain runs
# per run, then campaign_fit fits one model over them in (alpha, beta, p_hat), where
# alpha and beta separate (a single run fixes only the totals along its motion).
#   rollpipe run configs/campaign.yaml
runs:
  - ../sample_runs/campaign/*
out: ../out/campaign
pipeline:
  free_to_roll: [ingest, friction, filter, fuzzy_fit, derivatives, classify, campaign_fit]
stages:
  campaign_fit:
    inputs: [alpha_rad, beta_rad, p_hat]   # phi and the rates never separate on the rig
    target: cl_balance
    max_rules: 64
    use_filter: true
