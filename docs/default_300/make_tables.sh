#!/usr/bin/env bash
# The README's tables at 300 iterations a stage (the current default) from the runs finished so far, until
# the whole paper target has been rerun at it. Run in the checkout that holds results/:
#   bash docs/default_300/make_tables.sh
# It needs seed 0's one-seed main table (snakemake results/synth/paper/main_table.csv --configfile
# config/one_seed.yaml) and the method's chain of seeds 1 and 2 (snakemake results/synth/seeds/{1,2}/eval_N10.csv).
set -euo pipefail
out=docs/default_300
R=results/synth
three() { echo "$R/$1,$R/seeds/1/$1,$R/seeds/2/$1"; }
seed0=(--run "Ground-only=$R/eval_N1.csv" --run "Pseudo-Labeling=$R/eval_pseudo_labeling.csv"
       --run "ClassMix=$R/eval_classmix.csv" --run "Ours=$R/eval_N10.csv"
       --run "Ours + ema_teacher=$R/variants/ema_teacher/eval_N10.csv" --run "Oracle=$R/eval_oracle.csv")
seeds=(--run "Ground-only=$(three eval_N1.csv)" --run "Pseudo-Labeling=$(three eval_pseudo_labeling.csv)"
       --run "ClassMix=$(three eval_classmix.csv)" --run "Ours=$(three eval_N10.csv)"
       --run "Oracle=$(three eval_oracle.csv)")
mkdir -p "$out"
cp "$R/report/miou_table.md" "$R/report/miou_vs_height.png" "$out/"   # `make run`'s table and plot
g2a paper main "${seed0[@]}" --markdown "$out/main_table_seed0.md" > /dev/null
g2a paper generalisation "${seed0[@]}" --markdown "$out/generalisation_seed0.md" > /dev/null
g2a paper main "${seeds[@]}" --markdown "$out/main_table_three_seeds.md" --plot "$out/miou_vs_height_three_seeds.png" > /dev/null
g2a paper generalisation "${seeds[@]}" --markdown "$out/generalisation_three_seeds.md" > /dev/null
g2a paper claims "${seeds[@]}" --markdown "$out/claims_three_seeds.md" > /dev/null
python benchmarks/job_times.py results/synth/paper/main_table.csv --markdown "$out/one_seed_job_times.md" \
  -- --configfile config/one_seed.yaml > /dev/null
echo "wrote $out: miou_table, miou_vs_height, main_table_seed0, generalisation_seed0, main_table_three_seeds (+ plot), generalisation_three_seeds, claims_three_seeds, one_seed_job_times"
