# Overlay: the `tta_labels` variant as a row of the main table (beyond the paper: test-time augmentation of the
# labeller, as in DeepLab's multi-scale inference and the pseudo-labels of self-training work). Every pseudo-label
# shard X_i (N_{i-1} labels U_i, and N_i's re-label) is the argmax of the softmax averaged over the frame at 1,
# 1.25 and 1.5 times its size, each also mirrored: the zoomed views show the height's objects larger, as the
# teacher saw them one metre lower. Training and evaluation are unchanged; N_1 (Ground-only) is shared.
#   snakemake --profile profiles/default results/synth/variants/tta_labels/eval_N10.csv --configfile config/variant_tta_labels.yaml
# Snakemake merges it into config.yaml's `variants:`; several overlays give one row each when they follow one
# --configfile, all files after it (of repeated --configfile options Snakemake keeps only the last).
variants:
  tta_labels: {pseudolabel: {scales: [1.0, 1.25, 1.5], hflip: true}}
