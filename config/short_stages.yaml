# Overlay: the default before 300 iterations a stage, 150 (every table of the README marked "150 iterations"):
#   snakemake --profile profiles/default results/synth/paper/index.md --configfile config/short_stages.yaml
# N_1 (800 iterations) and the baselines (1500) are the same in both; only the chains' stages N_2 … N_n differ.
train:
  iterations: 150
