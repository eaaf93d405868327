# Overlay: the `zoom_out_mild` variant, `zoom_out` (config/variant_zoom_out.yaml) at a milder range: in the stages
# N_2 ... N_n every labelled sample of Ψ_i is shrunk by a factor f uniform in [0.8, 1] (on average 1 - E[f^2], about
# 19 % of a frame, is padding, against 42 % at [0.5, 1]). Ran once on seed 0 and fell below the method (docs/runs.md), so
# config.yaml leaves it out.
#   snakemake --profile profiles/default results/synth/variants/zoom_out_mild/eval_N10.csv --configfile config/variant_zoom_out_mild.yaml
# Snakemake merges it into config.yaml's `variants:`; several overlays give one row each when they follow one
# --configfile, all files after it (of repeated --configfile options Snakemake keeps only the last).
variants:
  zoom_out_mild: {train: {scale: [0.8, 1.0]}}
