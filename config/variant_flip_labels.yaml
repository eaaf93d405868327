# Overlay: the `flip_labels` variant as a row of the main table (beyond the paper: test-time augmentation of the
# labeller by mirroring alone). Every pseudo-label shard is the argmax of the softmax averaged over the frame and
# its mirror image; unlike the zoomed views of `tta_labels` (config/variant_tta_labels.yaml), the mirror helps a
# little, the ground teacher and the first adapted one (+0.005 and +0.003 mIoU; N_5 level: docs/runs.md). Training and evaluation are unchanged; N_1 is shared.
#   snakemake --profile profiles/default results/synth/variants/flip_labels/eval_N10.csv --configfile config/variant_flip_labels.yaml
# Snakemake merges it into config.yaml's `variants:`; several overlays give one row each when they follow one
# --configfile, all files after it (of repeated --configfile options Snakemake keeps only the last).
variants:
  flip_labels: {pseudolabel: {hflip: true}}
