# Overlay: is the model too small for the chain to gain (claim 2)? Every model (N_1, the chain, the baselines)
# with smp's MobileNetV2 encoder, a larger one than tu-mobilenetv3_small_100 and slower to train on 2 cores; the
# rest as in config.yaml. It changes every model, so run it in a checkout (or --directory) of its own:
#   snakemake --profile profiles/default results/synth/eval_N1.csv results/synth/eval_N10.csv --configfile config/encoder_mobilenet_v2.yaml
model:
  encoder: mobilenet_v2
