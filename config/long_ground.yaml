# Overlay: is N_1 too weak a teacher for the chain (claim 2)? N_1 (Ground-only) trained three times as long,
# 2,400 iterations instead of 800; every later stage and the baselines as in config.yaml. N_1 is shared by every
# chain and baseline of a seed, so run it in a checkout (or --directory) of its own:
#   snakemake --profile profiles/default results/synth/eval_N1.csv results/synth/eval_N10.csv --configfile config/long_ground.yaml
# N_1 took 650 s on 2 cores against 192 s at 800 iterations (README, "Claim 2's cause"), then the chain as
# usual.
stages:
  "1": {iterations: 2400}
