# The paper's AirSim-Drone setting, for GPU users: snakemake results/airsim/eval_N10.csv --configfile config/paper.yaml
# (extends config/config.yaml; needs the real data, see README "Data"). The authors trained AIRs-Street with
# batch 4 + 4 and 500 x 100 iterations a stage: train:, stages: and baselines.train: apply to every data set
# of a run, so put those in an overlay of your own, given after this file, for a run of results/airs/ alone.
# As the authors' code: DeepLabV3+ ResNet-101, output stride 16, SGD 0.01 / 0.9 / 1e-4, poly 0.9,
# batch 8 + 8 (AirSim-Drone), colour jitter 0.5 and flips, 500 "epochs" x 150 iterations a stage, every
# stage from scratch (an ImageNet backbone), λ ramping 0 -> 1 over the stage. The paper starts from a
# DeepLabV3+ pretrained on Cityscapes (its code never loads those weights): with such a file in this network's
# layout, set model.weights_file to it (its head of another class count is skipped).
default_datasets: [airsim]
device: auto
model:
  encoder: resnet101
  encoder_weights: imagenet   # needs the network once; offline, set null or a local weights_file
  weights_file: null
  output_stride: 16
train:
  iterations: 75000
  lr: 0.01
  batch_labelled: 8
  batch_unlabelled: 8
  init: scratch
  checkpoint_every: 1000
  amp: null               # fp32 as the paper; bf16 (Ampere or newer) trains about 2x faster, not the paper's numbers
stages:
  "1": {iterations: 75000}
baselines:
  train: {iterations: 75000}
pseudolabel: {batch_size: 16, confidence: null}
eval: {batch_size: 16}
paper:
  seeds: [0, 1, 2]
  adaptability_stages: [2, 3, 4, 5, 6, 7, 8, 9, 10]   # every maximum height, as the paper's Fig. 8
  # Fig. 10's ablations; not config.yaml's scratch and scratch_no_nearest_neighbour, which with init: scratch
  # above are Ours and no_nearest_neighbour again (two more chains of 75,000 iterations a stage)
  ablations: [interval_2, interval_3, no_mixview, no_nearest_neighbour, mixview_public]
