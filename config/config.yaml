# g2a configuration. The embedded default is the synthetic AirSim-like street (`synth`);
# `airsim` and `airs` describe the real data sets for users who bring them (see README, "Data").
results: results          # every output goes under results/<dataset>/ (the workflow refuses another value:
                          # snakemake --directory DIR moves it; of the `g2a` commands run alone, only
                          # `g2a inspect` reads it, for its montage's default path)
device: auto              # auto (CUDA when present), cpu, cuda or cuda:N (the N-th GPU)

datasets:
  synth:
    layout: airsim        # written in exactly the AirSim-Drone layout, read by the same reader
    root: data/synth
    resolution: [96, 160] # training resolution (H, W)
    classes: &airsim_classes [Plant, Building, Road, Sky, Car, Ground, Fence, Pole, Others]
    ignore_index: 9
    palette: &airsim_palette   # the public code's display colours, by class id
      - [0, 255, 0]       # Plant: lime
      - [128, 128, 128]   # Building: gray
      - [255, 228, 196]   # Road: bisque
      - [0, 0, 255]       # Sky: blue
      - [255, 255, 0]     # Car: yellow
      - [255, 192, 203]   # Ground: pink
      - [255, 255, 255]   # Fence: white
      - [165, 42, 42]     # Pole: brown
      - [0, 255, 255]     # Others: cyan
    heights: &airsim_heights
      - {height: 1, sequence: car00}
      - {height: 2, sequence: uav02}
      - {height: 3, sequence: uav03}
      - {height: 4, sequence: uav04}
      - {height: 5, sequence: uav05}
      - {height: 6, sequence: uav06}
      - {height: 7, sequence: uav07}
      - {height: 8, sequence: uav08}
      - {height: 9, sequence: uav09}
      - {height: 10, sequence: uav10}
    # the paper's uav_random: another area, random heights 2-10 m; its rows are relative to test/ (the layout's
    # default base; the public code reads the list as uav_test2.csv at the root: g2a looks there too)
    test: &airsim_test {csv: test/uav_test2.csv}
    synth:                # options of `g2a synth` (the generator)
      seed: 0
      frames_per_height: 200
      test_frames: 200
      resolution: [96, 160]   # rendered size (H, W)
      # view_distance: 90   # metres: objects farther are not drawn, the ground or sky behind shows (README, "Data")
      workers: 2          # processes of a standalone `g2a synth`; in the workflow `threads.synth` decides (any count
                          # writes the same bytes)

  airsim:                 # AirSim-Drone (Hu et al.): put it at data/airsim (README, "Data")
    layout: airsim
    root: data/airsim
    resolution: [216, 384]
    classes: *airsim_classes
    ignore_index: 9
    palette: *airsim_palette
    heights: *airsim_heights
    test: *airsim_test

  airs:                   # AIRs-Street (Hu et al.): put it at data/airs
    layout: airs
    root: data/airs
    resolution: [270, 480]
    # Class ids as the public code's AIRs display palette (test_airs.py) implies: its colours by id are those
    # of Cityscapes' road, sidewalk, person, motorcycle, bicycle, building, wall, fence, traffic sign, traffic
    # light, vegetation, sky, black; the code never names them, so ids 3 and 4 (Car, Motorcycle: blue and the
    # two-wheeler colour) are the least sure. `g2a inspect airs` shows each class's pixel share and where it
    # lies; correct the order here if yours differs. mIoU does not depend on the names.
    classes: [Road, Sidewalk, Pedestrian, Car, Motorcycle, Building, Wall, Fence, Traffic Sign, Traffic Light,
              Plant, Sky, Others]
    ignore_index: 255
    palette:              # the public code's display colours, by id
      - [128, 64, 128]
      - [244, 35, 232]
      - [220, 20, 60]
      - [0, 0, 232]
      - [119, 11, 32]
      - [70, 70, 70]
      - [102, 102, 156]
      - [190, 153, 153]
      - [220, 220, 0]
      - [250, 170, 30]
      - [107, 142, 35]
      - [70, 130, 180]
      - [0, 0, 0]
    claims: {ground_only_drop: -0.392, rai_mean: 0.169, rai_top: 0.322, from_height: 2,   # the paper's (Table 4)
             pseudo_labeling_rai: 0.0, classmix_rai: -0.492}
    heights:
      - {height: 1, sequence: uav01}
      - {height: 2, sequence: uav02}
      - {height: 3, sequence: uav03}
      - {height: 4, sequence: uav04}
      - {height: 5, sequence: uav05}
      - {height: 6, sequence: uav06}
      - {height: 7, sequence: uav07}
      - {height: 8, sequence: uav08}
      - {height: 9, sequence: uav09}

model:                    # DeepLabV3+ (segmentation_models_pytorch)
  encoder: tu-mobilenetv3_small_100   # CPU default; config/paper.yaml uses resnet101
  encoder_weights: null   # works offline; `imagenet` needs the network
  weights_file: null      # or a local state dict / safetensors (whole model or encoder only)
  output_stride: 16

train:                    # every stage N_i (Algorithm 1); override one stage under `stages:`
  iterations: 300         # CPU default: 2 cores train N_2 … N_10 in about 22 min; 150 was too little a stage
                          # (README, claim 2); config/long_stages.yaml asks whether 300 is
  batch_labelled: 8       # (x, ŷ) from Ψ_i per iteration
  batch_unlabelled: 8     # x_i from U_i per iteration (MixView)
  lr: 0.05                # CPU default: from random init, 0.05 learns what 0.01 misses in these short stages
                          # (the street before 4715d75: at 0.01 Ground-only's Car IoU stayed <= 0.03); the paper: 0.01
  momentum: 0.9
  weight_decay: 1.0e-4
  poly_power: 0.9
  color_jitter: [0.5, 0.5, 0.5]
  hflip: true
  scale: [1.0, 1.0]       # labelled samples resized by a factor in [low, high], cropped/padded back: off at [1, 1]
                          # (the paper's code); config/variant_zoom_out.yaml, a row beyond the paper, zooms out
  unlabelled_loss: mixview   # mixview (paper eq.), mixview_public (public code's variant), classmix, none
  mixview_teacher: online    # who labels x_i for MixView: online (N_i itself, the paper) or ema (an EMA of N_i)
  init: warm              # warm: N_i starts from N_{i-1} (CPU default); scratch: the paper (config/paper.yaml)
  seed: 0
  checkpoint_every: 50    # iterations between resumable-state saves
  amp: null               # bf16 or fp16: mixed precision on CUDA (ignored on the CPU); null: fp32
  processes: 1            # >1: the stage runs under torchrun with DDP, one GPU each (README, "Cluster and GPU")

stages:                   # per-stage overrides of `train`, keyed by i
  "1": {iterations: 2400} # N_1 (Ground-only) trains from scratch on the labelled ground frames. 800 (the default
                          # before; config/short_ground.yaml) made a weaker first teacher: the chain gained less
                          # (docs/measurements.md, "Claim 2's cause"); 2,400 cost 650 s on 2 cores against 192 s

pseudolabel:
  batch_size: 32
  confidence: null        # e.g. 0.9: pixels below become ignore (beyond the paper; off by default)
  scales: [1.0]           # label with the softmax averaged over the frame rescaled by each factor, and
  hflip: false            # over its mirror image (test-time augmentation beyond the paper; off: [1.0], false)
  amp: null               # bf16 or fp16: autocast on CUDA (ignored on the CPU)

eval:
  batch_size: 32
  amp: null               # bf16 or fp16: autocast on CUDA (ignored on the CPU)

baselines:                # the comparison models, trained from scratch once each
  train: {iterations: 1500}

ablations:                # chains beside the method: results/<ds>/ablations/<name>/eval_N<i>.csv
  no_mixview: {train: {unlabelled_loss: none}}           # nearest-neighbour pseudo-labels alone
  no_nearest_neighbour: {nearest_neighbour: false}       # Ψ_i = heights 1..i-1 only, U_i for MixView
  interval_2: {interval: 2}                              # heights 1, 3, 5, 7, 9 (paper Table 7)
  interval_3: {interval: 3}                              # heights 1, 4, 7, 10
  mixview_public: {train: {unlabelled_loss: mixview_public}}  # the public code's MixView
  scratch: {train: {init: scratch}}                      # every stage from scratch, as the paper
  scratch_no_nearest_neighbour: {nearest_neighbour: false, train: {init: scratch}}  # the paper's own case of
                          # no_nearest_neighbour: from scratch, N_i sees x_i only through MixView (claims: vs scratch)

variants: {}              # improvements beyond the paper: rows of the main table (results/<ds>/variants/<name>/);
  # none beat the paper's method by more than the seeds' spread here (README, "Beyond the paper"); each is an overlay adding its row:
  # config/variant_ema.yaml (a mean teacher for MixView), variant_confident, variant_zoom_out(_mild), variant_tta_labels
  # and variant_flip_labels (config/variant_*.yaml), with --configfile

paper:                    # the paper's tables and figures: snakemake --cores 2 results/synth/paper/index.md
  seeds: [0, 1, 2]        # the main table's rows are means over these train seeds (adaptability: train.seed)
  ablation_seeds: [0]     # the ablation table's and claim 4's train seeds (cost a seed: docs/default/xeon/ablation_job_times_seed1.md)
  adaptability_stages: [4, 7, 10]   # maximum heights of Fig. 8 (each costs two baseline trainings on 2 cores;
                                    # stages past a data set's chain are left out: AIRs-Street has 9)
  qualitative: {frames: 1}   # frames per height; heights: lowest, middle, top flight height unless listed
  claims:                 # what results/<ds>/paper/claims.md compares against: the paper's AirSim-Drone numbers
                          # (a data set's own `claims:` overrides them: datasets.airs has AIRs-Street's)
    ground_only_drop: -0.457   # Ground-only, 2 m -> 10 m (Table 3)
    rai_mean: 0.208       # Ours against Ground-only, mean over heights
    rai_top: 0.477        # Ours against Ground-only at 10 m
    from_height: 3        # Ours beats Ground-only at every height from 3 m up
    pseudo_labeling_rai: -0.079   # Pseudo-Labeling against Ground-only, of the means (0.457 / 0.496)
    classmix_rai: -0.629  # ClassMix against Ground-only, of the means (0.184 / 0.496)
