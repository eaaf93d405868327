# Overlay: the `zoom_out` variant as a row of the main table (beyond the paper: multi-scale training, as in
# DeepLab, one-sided). In the stages N_2 ... N_n every labelled sample of Ψ_i is shrunk by a factor uniform in
# [0.5, 1] and pasted at a random place into a frame of the mean colour and the ignore label, so each stage also
# sees its heights' objects smaller, as from higher up (near objects shrink as the drone climbs: their distance
# grows from d to sqrt(d^2 + h^2)). N_1 (Ground-only) is unchanged: the variant shares it.
#   snakemake --profile profiles/default results/synth/variants/zoom_out/eval_N10.csv --configfile config/variant_zoom_out.yaml
# Snakemake merges it into config.yaml's `variants:`; several overlays give one row each when they follow one
# --configfile, all files after it (of repeated --configfile options Snakemake keeps only the last).
variants:
  zoom_out: {train: {scale: [0.5, 1.0]}}
