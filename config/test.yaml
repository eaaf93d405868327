# Tiny config for the test suite: 4 heights, few small frames, a few iterations a stage.
results: results
device: cpu
default_datasets: [synth]
datasets:
  synth:
    layout: airsim
    root: data/synth
    resolution: [32, 48]
    classes: [Plant, Building, Road, Sky, Car, Ground, Fence, Pole, Others]
    ignore_index: 9
    palette: [[0, 255, 0], [128, 128, 128], [255, 228, 196], [0, 0, 255], [255, 255, 0], [255, 192, 203],
              [255, 255, 255], [165, 42, 42], [0, 255, 255]]
    heights:
      - {height: 1, sequence: car00}
      - {height: 2, sequence: uav02}
      - {height: 3, sequence: uav03}
      - {height: 4, sequence: uav04}
    test: {csv: test/uav_test2.csv}
    synth: {seed: 0, frames_per_height: 6, test_frames: 4, resolution: [32, 48], workers: 1}
model:
  encoder: tu-mobilenetv3_small_100
  encoder_weights: null
  weights_file: null
  output_stride: 16
train:
  iterations: 4
  batch_labelled: 2
  batch_unlabelled: 2
  checkpoint_every: 2
  seed: 0
stages: {"1": {iterations: 4}}   # replaces config.yaml's 2,400-iteration N_1 (Snakemake merges the two files)
pseudolabel: {batch_size: 8, confidence: null}
eval: {batch_size: 8}
baselines:
  train: {iterations: 4}
variants:                 # config.yaml has none: the test's row beyond the paper
  ema_teacher: {train: {mixview_teacher: ema}}
ablations:
  no_mixview: {train: {unlabelled_loss: none}}
  no_nearest_neighbour: {nearest_neighbour: false}
  interval_2: {interval: 2}
paper:
  seeds: [0]             # the suite's paper target: one seed (tests/test_paper_target.py plans two)
  adaptability_stages: [2, 3, 4]
  ablations: [no_mixview, no_nearest_neighbour, interval_2]   # config.yaml's other ablations are merged in too
  qualitative: {frames: 1}
