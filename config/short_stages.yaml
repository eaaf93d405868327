# Overlay: the default before 300 iterations a stage, 150 (every table of docs/measurements.md marked "150 iterations"):
#   snakemake --profile profiles/default results/synth/paper/index.md --configfile config/short_stages.yaml
# N_1 at 800 iterations, as then (the default now: 2,400); the baselines (1500) are the same in both.
train:
  iterations: 150
stages:
  "1": {iterations: 800}
