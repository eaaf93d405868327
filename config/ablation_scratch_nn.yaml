# Overlay: claim 4's nearest-neighbour ablation under the paper's own schedule, every stage from scratch
# (`train.init: scratch`), beside config.yaml's `scratch` ablation (the method, from scratch). With N_i warm-started
# from N_(i-1) (the CPU default) the chain without nearest-neighbour pseudo-labels scored as high as the method on
# seeds 0 and 1 (README, claim 4); from scratch, N_i's only view of x_i without them is MixView, labelled by N_i
# itself while it is still untrained: the case the paper's ablation measured.
#   snakemake --profile profiles/default results/synth/ablations/scratch_no_nearest_neighbour/seeds/1/eval_N10.csv \
#       --configfile config/ablation_scratch_nn.yaml
# Snakemake merges it into config.yaml's `ablations:`.
ablations:
  scratch_no_nearest_neighbour: {nearest_neighbour: false, train: {init: scratch}}
