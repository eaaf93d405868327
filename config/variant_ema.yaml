# Overlay: the `ema_teacher` variant as a row of the main table (MixView's ỹ_i predicted by a mean teacher, an
# EMA of N_i's weights, instead of N_i itself). Over three seeds it scored level with the paper's method, 0.422
# against 0.423 (README), so config.yaml leaves it out and the one-seed main table keeps within its budget.
#   snakemake --profile profiles/default results/synth/paper/main_table.csv --configfile config/variant_ema.yaml
# Snakemake merges it into config.yaml's `variants:`.
variants:
  ema_teacher: {train: {mixview_teacher: ema}}
