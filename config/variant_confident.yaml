# Overlay: the `confident` variant as a row of the main table (pseudo-label pixels below 0.9 softmax confidence
# are ignored). It fell below Ground-only on the default street (docs/measurements.md), so config.yaml leaves it out.
#   snakemake --profile profiles/default results/synth/paper/main_table.csv --configfile config/variant_confident.yaml
# Snakemake merges it into config.yaml's `variants:`; several overlays give one row each when they follow one
# --configfile, all files after it (of repeated --configfile options Snakemake keeps only the last).
variants:
  confident: {pseudolabel: {confidence: 0.9}}
