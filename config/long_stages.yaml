# Overlay: is 300 iterations a stage too little? The chain once more with every stage N_2 … N_n twice as long
# (N_1 is shared with the method's chain), as an ablation beside it:
#   snakemake --profile profiles/default results/synth/ablations/stages_600/eval_N10.csv --configfile config/long_stages.yaml
# About twice the method's chain on 2 cores (300 against 150 iterations measured 1,334 s against 708 s of training).
ablations:
  stages_600: {train: {iterations: 600}}
