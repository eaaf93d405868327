# Overlay: N_1 (Ground-only) at 4,800 iterations, twice the default's 2,400; every later stage and the baselines as
# in config.yaml. A longer N_1 lifted the chain before (800 -> 2,400: docs/measurements.md, "Claim 2's cause"); this asks whether
# twice as long lifts it again. N_1 is shared by every chain and baseline of a seed, so run it in a checkout (or
# --directory) of its own:
#   snakemake --profile profiles/default results/synth/eval_N1.csv results/synth/eval_N10.csv --configfile config/ground_4800.yaml
stages:
  "1": {iterations: 4800}
