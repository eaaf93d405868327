# Overlay: is 150 iterations a stage too little? The chain once more with every stage N_2 … N_n twice as long
# (N_1 is shared with the method's chain), as an ablation beside it:
#   snakemake --profile profiles/default --configfile config/long_stages.yaml results/synth/ablations/stages_300/eval_N10.csv
# About twice the method's chain on 2 cores (measured: 1,334 s of training against 708 s).
ablations:
  stages_300: {train: {iterations: 300}}
