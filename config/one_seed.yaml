# Overlay for a quicker paper target: every method once (train.seed), not over three seeds.
#   snakemake --profile profiles/default results/synth/paper/main_table.csv --configfile config/one_seed.yaml
# (Snakemake merges it over config/config.yaml; `--config paper='{seeds: [0]}'` does not work: Snakemake 9
# reads the nested 0 as the string '0', which the schema rejects.)
paper:
  seeds: [0]
