# Overlay: N_1 (Ground-only) at 800 iterations, the default before 2,400; every later stage and the baselines as
# in config.yaml. The tables of docs/measurements.md marked "N_1 800" come from it. N_1 is shared by every chain and baseline of
# a seed, so run it in a checkout (or --directory) of its own:
#   snakemake --profile profiles/default results/synth/eval_N1.csv results/synth/eval_N10.csv --configfile config/short_ground.yaml
# N_1 took 192 s on 2 cores against 650 s at 2,400 (docs/measurements.md, "Claim 2's cause").
stages:
  "1": {iterations: 800}
