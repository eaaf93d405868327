# Overlay: the `ema_teacher` variant as a row of the main table (MixView's ỹ_i predicted by a mean teacher, an
# EMA of N_i's weights, instead of N_i itself). It beat the paper's method on seed 0 by less than the seeds'
# spread and fell 1.0 % below it on seed 1 (docs/runs.md, docs/default/xeon/), and its chain would take one seed's
# main table over its budget, so config.yaml leaves it out.
#   snakemake --profile profiles/default results/synth/paper/main_table.csv --configfile config/variant_ema.yaml
# Snakemake merges it into config.yaml's `variants:`.
variants:
  ema_teacher: {train: {mixview_teacher: ema}}
