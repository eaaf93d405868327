#!/usr/bin/env bash
# The README's tables at 300 iterations a stage (the current default) from the runs finished so far, until
# the whole paper target has been rerun at it. Run in the checkout that holds results/:
#   bash docs/default_300/make_tables.sh             # every table below
#   bash docs/default_300/make_tables.sh ablations   # only the ablation tables, plot, claims_seed0 and job times
#   bash docs/default_300/make_tables.sh diagnosis [OVERLAY=CHECKOUT[:SEED] …]   # claim 2's cause: seed 0's
#     chain, its claims, pseudo-label quality and job times; each OVERLAY=CHECKOUT (e.g. long_ground=../run3)
#     adds the same for another checkout where `snakemake results/synth/eval_N1.csv results/synth/eval_N10.csv
#     --configfile config/OVERLAY.yaml` ran (with :SEED, results/synth/seeds/SEED/eval_N{1,10}.csv); N_1,
#     the chain and the data there are that overlay's. A run stopped before its chain finished: N_1's table.
set -euo pipefail
out=docs/default_300
R=results/synth
three() { echo "$R/$1,$R/seeds/1/$1,$R/seeds/2/$1"; }
ema="$R/variants/ema_teacher"
seed0=(--run "Ground-only=$R/eval_N1.csv" --run "Pseudo-Labeling=$R/eval_pseudo_labeling.csv"
       --run "ClassMix=$R/eval_classmix.csv" --run "Ours=$R/eval_N10.csv"
       --run "Ours + ema_teacher=$ema/eval_N10.csv" --run "Oracle=$R/eval_oracle.csv")
seeds=(--run "Ground-only=$(three eval_N1.csv)" --run "Pseudo-Labeling=$(three eval_pseudo_labeling.csv)"
       --run "ClassMix=$(three eval_classmix.csv)" --run "Ours=$(three eval_N10.csv)")
if [[ -f $ema/seeds/1/eval_N10.csv && -f $ema/seeds/2/eval_N10.csv ]]; then
  seeds+=(--run "Ours + ema_teacher=$ema/eval_N10.csv,$ema/seeds/1/eval_N10.csv,$ema/seeds/2/eval_N10.csv")
fi
seeds+=(--run "Oracle=$(three eval_oracle.csv)")
# The ablations finished so far (name=final eval CSV), one seed, beside seed 0's Ground-only and Ours.
seed0_chain=(--run "Ground-only=$R/eval_N1.csv" --run "Ours=$R/eval_N10.csv")
ablations=("${seed0_chain[@]}")
targets=("$R/eval_N1.csv" "$R/eval_N10.csv")
parts=()
for name_csv in stages_600=eval_N10 interval_2=eval_N5 interval_3=eval_N4 no_mixview=eval_N10 \
                no_nearest_neighbour=eval_N10 mixview_public=eval_N10 scratch=eval_N10; do
  name=${name_csv%%=*} csv="$R/ablations/${name}/${name_csv#*=}.csv"
  [[ -f $csv ]] || continue
  ablations+=(--run "$name=$csv")
  targets+=("$csv")
  case $name in
    interval_2) parts+=(--interval 1=Ours --interval 2=interval_2) ;;
    interval_3) parts+=(--interval 3=interval_3) ;;
    no_mixview) parts+=(--without MixView=no_mixview) ;;
    no_nearest_neighbour) parts+=(--without "nearest-neighbour pseudo-labelling=no_nearest_neighbour") ;;
  esac
done
mkdir -p "$out"
# A seed's Ground-only and Ours, their claims, the chain's pseudo-label quality and job times, from the
# checkout $1 (run with the config overlay $3, if any; train seed $4, default 0): $out/<name>_seed<s>.md,
# <name>_claims_seed<s>.md, <name>_pseudolabel_quality_seed<s>.md and <name>_job_times[_seed<s>].md.
diagnose() {
  local name=$2 seed=${4:-0} replica="" shards=() shard
  if (( seed != 0 )); then replica="seeds/$seed/"; fi
  local r=$1/results/synth/$replica chain=$1/results/synth/${replica:-ours/}
  if [[ ! -f ${r}eval_N10.csv ]]; then   # a run stopped before its chain finished: N_1 alone
    g2a paper main --run "Ground-only=${r}eval_N1.csv" --markdown "$out/${name}_seed$seed.md" > /dev/null
    written+=", ${name}_seed$seed"
    return
  fi
  for shard in "${chain}"shards/X*_by_N*.h5; do shards+=(--shard "$shard"); done   # every shard of the chain
  local runs=(--run "Ground-only=${r}eval_N1.csv" --run "Ours=${r}eval_N10.csv")
  g2a paper main "${runs[@]}" --markdown "$out/${name}_seed$seed.md" > /dev/null
  g2a paper claims "${runs[@]}" --markdown "$out/${name}_claims_seed$seed.md" > /dev/null
  g2a eval-shards --dataset synth "${shards[@]}" --out "${chain}pseudolabel_quality.csv" \
    --markdown "$out/${name}_pseudolabel_quality_seed$seed.md" > /dev/null
  local overlay=() times=${name}_job_times dest
  if [[ -n ${3:-} ]]; then overlay=(-- --configfile "$3"); fi
  if (( seed != 0 )); then times+=_seed$seed; fi
  dest=$(realpath "$out")/$times.md
  (cd "$1" && python benchmarks/job_times.py "results/synth/${replica}eval_N1.csv" \
     "results/synth/${replica}eval_N10.csv" --markdown "$dest" "${overlay[@]}" > /dev/null)
  written+=", ${name}_seed$seed, ${name}_claims_seed$seed, ${name}_pseudolabel_quality_seed$seed, $times"
}
if [[ ${1:-} == diagnosis ]]; then
  written=""
  diagnose . chain
  for run in "${@:2}"; do   # OVERLAY=CHECKOUT[:SEED]
    name=${run%%=*} where=${run#*=}
    diagnose "${where%%:*}" "$name" "config/$name.yaml" "$([[ $where == *:* ]] && echo "${where##*:}" || echo 0)"
  done
  echo "wrote $out: ${written#, }"
  exit 0
fi
# Claim 4 compares each ablation with the same seed's Ours: seed 0's claims, beside the ablation table.
g2a paper ablations "${ablations[@]}" --markdown "$out/ablations_seed0.md" --plot "$out/ablations_seed0.png" > /dev/null
g2a paper main "${ablations[@]}" --markdown "$out/ablations_per_height_seed0.md" > /dev/null
g2a paper claims "${seed0_chain[@]}" "${ablations[@]/--run/--ablation}" "${parts[@]}" \
  --markdown "$out/claims_seed0.md" > /dev/null
python benchmarks/job_times.py "${targets[@]}" --markdown "$out/ablation_job_times.md" \
  -- --configfile config/long_stages.yaml > /dev/null   # the overlay adds stages_600 and changes nothing else
if [[ ${1:-} == ablations ]]; then
  echo "wrote $out: ablations_seed0 (+ plot), ablations_per_height_seed0, claims_seed0, ablation_job_times"
  exit 0
fi
cp "$R/report/miou_table.md" "$R/report/miou_vs_height.png" "$out/"   # `make run`'s table and plot
g2a paper main "${seed0[@]}" --markdown "$out/main_table_seed0.md" > /dev/null
g2a paper generalisation "${seed0[@]}" --markdown "$out/generalisation_seed0.md" > /dev/null
g2a paper main "${seeds[@]}" --markdown "$out/main_table_three_seeds.md" --plot "$out/miou_vs_height_three_seeds.png" > /dev/null
g2a paper generalisation "${seeds[@]}" --markdown "$out/generalisation_three_seeds.md" > /dev/null
g2a paper claims "${seeds[@]}" --markdown "$out/claims_three_seeds.md" > /dev/null
python benchmarks/job_times.py results/synth/paper/main_table.csv --markdown "$out/one_seed_job_times.md" \
  -- --configfile config/one_seed.yaml > /dev/null
echo "wrote $out: miou_table, miou_vs_height, main_table_seed0, generalisation_seed0, main_table_three_seeds (+ plot),"\
     "generalisation_three_seeds, ablations_seed0 (+ plot), ablations_per_height_seed0, claims_seed0,"\
     "ablation_job_times, claims_three_seeds, one_seed_job_times"
