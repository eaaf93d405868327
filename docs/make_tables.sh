#!/usr/bin/env bash
# The README's measured tables, from the runs in results/ of the checkout it runs in (until the whole paper
# target has been rerun at the current default, when the README can include results/synth/paper/ instead):
#   bash docs/make_tables.sh               # the current default (N_1 2,400 iterations, 300 a stage): the
#     three-seed main table, test sequence and claims, each seed's main table, `make run`'s table and plot, the
#     paper target's per-class, progression, pseudo-label quality, adaptability and qualitative files, claim 4's ablations
#     (seed 0, those that ran), the job times -> docs/default/
#   bash docs/make_tables.sh ablations_seed S [OUT]   # claim 4's ablations that ran on seed S beside S's
#     Ground-only and Ours, their claims and job times -> OUT (default docs/default)/
#     {ablations,ablations_per_height,claims}_seedS.md, ablation_job_times_seedS.md
#   bash docs/make_tables.sh adaptability [OUT]   # the paper target's Fig. 8 (train.seed) and its jobs' times
#     -> OUT (default docs/default)/adaptability.{md,png}, adaptability_job_times.md
#   bash docs/make_tables.sh main_seeds OUT SEED [SEED ...]   # each seed's main table (the methods that ran),
#     the main table, test sequence and claims over those seeds, their jobs' times -> OUT/main_table_seed<s>.md,
#     main_table_seeds_<s1>_<s2>.md (+ plot), generalisation_seeds_…, claims_seeds_…, main_job_times_seeds_…
#   bash docs/make_tables.sh shards CHAIN_FOLDER OUT.md   # how right each label shard of one chain is (its
#     folder in results/, e.g. results/synth/ablations/no_nearest_neighbour/seeds/1; the shards are not archived)
#   bash docs/make_tables.sh two_machines S A=ARCHIVE B=ARCHIVE OUT.md   # seed S's Ground-only, Ours and
#     ablations from two archives (`g2a archive --to`, e.g. of two CPUs), side by side per height, each row named
#     "<method> (<A or B>)": the same seed and code on two machines; RAI against A's Ground-only
#   bash docs/make_tables.sh default_300   # the same with N_1 at 800 (the default before; results made with
#     --configfile config/short_ground.yaml), seed 0 with ema_teacher -> docs/default_300/
#   bash docs/make_tables.sh ablations     # claim 4's ablations, seed 0, N_1 at 800 -> docs/default_300/
#   bash docs/make_tables.sh diagnosis [NAME=CHECKOUT[:SEED] …]   # claim 2's cause -> docs/default_300/: seed
#     0's chain here (N_1 at 800), its claims, pseudo-label quality and job times; each NAME=CHECKOUT (e.g.
#     long_ground=../run3, run at the current default) adds the same for another checkout where
#     `snakemake results/synth/eval_N1.csv results/synth/eval_N10.csv [--configfile config/NAME.yaml]` ran
#     (with :SEED, results/synth/seeds/SEED/eval_N{1,10}.csv). A run stopped before its chain finished: N_1's table.
#
# G2A_RUNS=FOLDER reads FOLDER/results/ instead of ./results/: an archive written by `g2a archive --to FOLDER`,
# which merges the scores and job times of runs made on different days or machines.
set -euo pipefail
case ${1:-default} in   # a mistyped mode must not fall through to the default_300 tables below
  default|ablations_seed|adaptability|shards|main_seeds|two_machines|default_300|ablations|diagnosis) ;;
  *) echo "docs/make_tables.sh: unknown mode '$1' (see the list at the top of this file)" >&2; exit 2 ;;
esac
RUNS=${G2A_RUNS:-.}
R=$RUNS/results/synth
# A result's path as a Snakemake target (relative to the folder holding results/).
target() { echo "${1#"$RUNS"/}"; }
# The eval CSVs $2 of the seeds $3… of the run in folder $1 ("" or "variants/<v>/") that exist, comma-joined.
seed_csvs() {
  local folder=$1 csv=$2 csvs="" seed path
  for seed in "${@:3}"; do
    path=$R/$folder$([[ $seed == 0 ]] || echo "seeds/$seed/")$csv
    if [[ -f $path ]]; then csvs+=",$path"; fi
  done
  echo "${csvs#,}"
}
# Each method's --run NAME=CSV,… for `g2a paper`, over the seeds $@. A method comes only with every one of
# them (its RAI and claims compare means over the same seeds); one that ran on some is left out with a note on
# stderr, and Ground-only or Ours short of a seed is an error (every RAI is against Ground-only).
seed_runs() {
  local method folder csv csvs count
  while IFS=: read -r method folder csv; do
    csvs=$(seed_csvs "$folder" "$csv" "$@")
    count=$(tr , '\n' <<< "$csvs" | grep -c . || true)
    if (( count == $# )); then printf '%s\n' --run "$method=$csvs"; continue; fi
    if [[ $method == Ground-only || $method == Ours ]]; then
      echo "make_tables.sh: $method ran on $count of the seeds $* in $R" >&2; exit 2
    fi
    if (( count > 0 )); then echo "make_tables.sh: $method left out: it ran on $count of the seeds $*" >&2; fi
  done <<'RUNS'
Ground-only::eval_N1.csv
Pseudo-Labeling::eval_pseudo_labeling.csv
ClassMix::eval_classmix.csv
Ours::eval_N10.csv
Ours + ema_teacher:variants/ema_teacher/:eval_N10.csv
Ours + zoom_out:variants/zoom_out/:eval_N10.csv
Ours + zoom_out_mild:variants/zoom_out_mild/:eval_N10.csv
Ours + tta_labels:variants/tta_labels/:eval_N10.csv
Ours + flip_labels:variants/flip_labels/:eval_N10.csv
Oracle::eval_oracle.csv
RUNS
}
# How right every label shard of the chain in folder $1 is (against the true labels) -> Markdown $2; the CSV
# beside the shards, $1/pseudolabel_quality.csv.
shard_quality() {
  local shards=() shard
  for shard in "${1%/}"/shards/X*_by_N*.h5; do shards+=(--shard "$shard"); done
  g2a eval-shards --dataset synth "${shards[@]}" --out "${1%/}/pseudolabel_quality.csv" --markdown "$2" > /dev/null
}
# The config overlays that add a run config.yaml lacks (an ablation or variant): job_times' dry run needs them
# to plan its jobs. `overlay_args NAME…` prints `-- --configfile FILE …` for those of NAME… that have one.
OVERLAYS=(stages_600=config/long_stages.yaml ema_teacher=config/variant_ema.yaml
          confident=config/variant_confident.yaml zoom_out=config/variant_zoom_out.yaml
          zoom_out_mild=config/variant_zoom_out_mild.yaml tta_labels=config/variant_tta_labels.yaml
          flip_labels=config/variant_flip_labels.yaml)
overlay_args() {
  local name entry files=()
  for name in "$@"; do
    for entry in "${OVERLAYS[@]}"; do
      if [[ ${entry%%=*} == "$name" && ! " ${files[*]} " =~ " ${entry#*=} " ]]; then files+=("${entry#*=}"); fi
    done
  done
  # one --configfile before all the files: Snakemake keeps only the last of repeated --configfile options
  if (( ${#files[@]} )); then printf -- '--\n--configfile\n'; printf -- '%s\n' "${files[@]}"; fi
}
# Claim 4's ablations, each NAME=its final eval CSV (an interval-K chain ends at the top height's stage).
ABLATIONS=(stages_600=eval_N10 interval_2=eval_N5 interval_3=eval_N4 no_mixview=eval_N10
           no_nearest_neighbour=eval_N10 mixview_public=eval_N10 scratch=eval_N10
           scratch_no_nearest_neighbour=eval_N10)
# --run NAME=CSV,… of Ground-only, Ours and each ablation that ran with every one of the seeds $@.
ablation_seed_runs() {
  local name_csv name csvs method_csv method csv
  for method_csv in Ground-only=eval_N1.csv Ours=eval_N10.csv; do   # with every seed, as in seed_runs
    method=${method_csv%%=*} csv=${method_csv#*=} csvs=$(seed_csvs "" "$csv" "$@")
    if (( $(tr , '\n' <<< "$csvs" | grep -c . || true) != $# )); then
      echo "make_tables.sh: $method ran on fewer than the seeds $* in $R" >&2; exit 2
    fi
    printf '%s\n' --run "$method=$csvs"
  done
  for name_csv in "${ABLATIONS[@]}"; do
    name=${name_csv%%=*} csvs=$(seed_csvs "ablations/$name/" "${name_csv#*=}.csv" "$@")
    if [[ -n $csvs ]] && (( $(tr , '\n' <<< "$csvs" | grep -c .) == $# )); then printf '%s\n' --run "$name=$csvs"; fi
  done
}

# The main table (+ plot), test sequence and claims over the seeds $3… into $1, each file named <kind>_$2
# (e.g. main_table_three_seeds.md); claim 4's parts whose ablations ran on every one of those seeds are among
# the claims, beside their table ablations_$2.
seeds_tables() {
  local out=$1 name=$2 seeds ablations claim4=(); shift 2; mapfile -t seeds < <(seed_runs "$@")
  g2a paper main "${seeds[@]}" --markdown "$out/main_table_$name.md" --plot "$out/miou_vs_height_$name.png" > /dev/null
  g2a paper generalisation "${seeds[@]}" --markdown "$out/generalisation_$name.md" > /dev/null
  mapfile -t ablations < <(ablation_seed_runs "$@")
  rm -f "$out/ablations_$name.md"
  if (( ${#ablations[@]} > 4 )); then   # an ablation beside Ground-only and Ours
    g2a paper main "${ablations[@]}" --markdown "$out/ablations_$name.md" > /dev/null
    claim4=("${ablations[@]/--run/--ablation}" --parts-from-config)
  fi
  g2a paper claims "${seeds[@]}" "${claim4[@]}" --markdown "$out/claims_$name.md" > /dev/null
}

# Each seed $2…'s main table (the methods that ran) into $1/main_table_seed<s>.md; the eval CSVs of its
# main-table runs (and of the variants that ran) are appended to the caller's array `targets`, those variants'
# names to its array `variants` (job times, with their overlays: overlay_args).
seed_tables() {
  local out=$1 seed replica method csv runs; shift
  for seed in "$@"; do
    replica=$([[ $seed == 0 ]] && echo "" || echo "seeds/$seed/")
    mapfile -t runs < <(seed_runs "$seed")
    g2a paper main "${runs[@]}" --markdown "$out/main_table_seed$seed.md" > /dev/null
    for method in N1 N10 pseudo_labeling classmix oracle; do
      targets+=("$(target "$R/${replica}eval_$method.csv")")
    done
    for csv in "$R"/variants/*/"${replica}"eval_N10.csv; do   # those that ran
      if [[ -f $csv ]]; then csv=${csv#"$R"/variants/} && targets+=("results/synth/variants/$csv") variants+=("${csv%%/*}"); fi
    done
  done
}

# Claim 4's ablations finished so far (name=final eval CSV) on the seed $2 (default 0), beside that seed's
# Ground-only and Ours, into $1: ablations_seed<s> (+ plot), ablations_per_height_seed<s>, claims_seed<s> (the
# seed's claims, every method's that ran and claim 4's) and ablation_job_times (seed 0) or
# ablation_job_times_seed<s>.
ablation_tables() {
  local out=$1 seed=${2:-0} ablations targets=() names=() overlay run
  mapfile -t ablations < <(ablation_seed_runs "$seed")
  for run in "${ablations[@]}"; do
    [[ $run == --run ]] && continue
    targets+=("$(target "${run#*=}")") names+=("${run%%=*}")
  done
  # Claim 4 compares each ablation with the same seed's Ours: the seed's claims, beside the ablation table (which
  # part of claim 4 each ablation is, from config.yaml's `ablations:`, as the paper target's claims rule has it).
  g2a paper ablations "${ablations[@]}" --markdown "$out/ablations_seed$seed.md" \
    --plot "$out/ablations_seed$seed.png" > /dev/null
  g2a paper main "${ablations[@]}" --markdown "$out/ablations_per_height_seed$seed.md" > /dev/null
  local methods; mapfile -t methods < <(seed_runs "$seed")   # every method of the seed, a variant's claim with them
  g2a paper claims "${methods[@]}" "${ablations[@]/--run/--ablation}" --parts-from-config \
    --markdown "$out/claims_seed$seed.md" > /dev/null
  local times=ablation_job_times; (( seed == 0 )) || times+=_seed$seed
  mapfile -t overlay < <(overlay_args "${names[@]}")
  python benchmarks/job_times.py "${targets[@]}" --results-in "$RUNS" --markdown "$out/$times.md" \
    "${overlay[@]}" > /dev/null
}

if [[ ${1:-default} == default ]]; then
  out=docs/default targets=()
  mkdir -p "$out"
  cp "$R/report/miou_table.md" "$R/report/miou_vs_height.png" "$out/"   # `make run`'s table and plot
  # the paper target's one-seed tables and figures (snakemake results/synth/paper/<file>)
  cp "$R"/paper/{per_class.md,progression.md,progression.png,pseudolabel_quality.md,qualitative.png,adaptability.md,adaptability.png} "$out/"
  seeds_tables "$out" three_seeds 0 1 2
  ablation_tables "$out"
  variants=()
  seed_tables "$out" 0 1 2
  targets+=(results/synth/paper/{per_class.md,progression.md,pseudolabel_quality.md,qualitative.png,adaptability.md})
  mapfile -t overlay < <(overlay_args "${variants[@]}")
  python benchmarks/job_times.py "${targets[@]}" --results-in "$RUNS" --markdown "$out/job_times.md" \
    "${overlay[@]}" > /dev/null
  python benchmarks/job_times.py results/synth/eval_N10.csv results/synth/report/miou_table.md \
    results/synth/inspect/montage.png --results-in "$RUNS" --markdown "$out/make_run_job_times.md" > /dev/null
  echo "wrote $out: miou_table, miou_vs_height, per_class, progression (+ plot), pseudolabel_quality, qualitative,"\
       "adaptability (+ plot),"\
       "main_table_three_seeds (+ plot), generalisation_three_seeds, claims_three_seeds, main_table_seed{0,1,2},"\
       "ablations_seed0 (+ plot), ablations_per_height_seed0, claims_seed0, ablation_job_times,"\
       "job_times (all but the ablations), make_run_job_times"
  exit 0
fi

if [[ $1 == ablations_seed ]]; then
  seed=${2:?"ablations_seed needs the seed, e.g. bash docs/make_tables.sh ablations_seed 1"}
  out=${3:-docs/default}
  mkdir -p "$out"
  ablation_tables "$out" "$seed"
  echo "wrote $out: ablations_seed$seed (+ plot), ablations_per_height_seed$seed, claims_seed$seed,"\
       "ablation_job_times$( (( seed == 0 )) || echo "_seed$seed")"
  exit 0
fi

if [[ $1 == adaptability ]]; then
  out=${2:-docs/default}
  mkdir -p "$out"
  cp "$R"/paper/adaptability.{md,png} "$out/"
  python benchmarks/job_times.py results/synth/paper/adaptability.md --results-in "$RUNS" \
    --markdown "$out/adaptability_job_times.md" > /dev/null
  echo "wrote $out: adaptability (+ plot), adaptability_job_times"
  exit 0
fi

if [[ $1 == shards ]]; then
  chain=${2:?"shards needs: CHAIN_FOLDER OUT.md (e.g. results/synth/ablations/no_nearest_neighbour/seeds/1)"}
  out=${3:?"shards needs: CHAIN_FOLDER OUT.md"}
  shard_quality "$chain" "$out"
  echo "wrote $out"
  exit 0
fi

if [[ $1 == main_seeds ]]; then
  out=${2:?"main_seeds needs: OUT SEED [SEED ...]"} && shift 2
  (( $# > 0 )) || { echo "main_seeds needs the seeds, e.g. bash docs/make_tables.sh main_seeds docs/default/xeon 0 1" >&2; exit 2; }
  mkdir -p "$out"
  seeds=$(IFS=_; echo "$*") targets=() variants=()
  seed_tables "$out" "$@"
  seeds_tables "$out" "seeds_$seeds" "$@"
  mapfile -t overlay < <(overlay_args "${variants[@]}")
  python benchmarks/job_times.py "${targets[@]}" --results-in "$RUNS" --markdown "$out/main_job_times_seeds_$seeds.md" \
    "${overlay[@]}" > /dev/null
  echo "wrote $out: main_table_seed{$(IFS=,; echo "$*")}, main_table_seeds_$seeds (+ plot), generalisation_seeds_$seeds,"\
       "claims_seeds_$seeds, main_job_times_seeds_$seeds"
  exit 0
fi

if [[ $1 == two_machines ]]; then
  seed=${2:?"two_machines needs: S A=ARCHIVE B=ARCHIVE OUT.md"} out=${5:?"two_machines needs: S A=ARCHIVE B=ARCHIVE OUT.md"}
  declare -A csvs_of=() && names=() runs=()
  for machine in "$3" "$4"; do
    RUNS=${machine#*=} R=${machine#*=}/results/synth
    mapfile -t part < <(ablation_seed_runs "$seed")
    for arg in "${part[@]}"; do
      [[ $arg == --run ]] && continue
      method=${arg%%=*}
      [[ -v "csvs_of[$method]" ]] || names+=("$method")
      csvs_of[$method]+=" ${machine%%=*}=${arg#*=}"
    done
  done
  for method in "${names[@]}"; do   # A's and B's row of each method next to each other
    for pair in ${csvs_of[$method]}; do runs+=(--run "$method (${pair%%=*})=${pair#*=}"); done
  done
  g2a paper main "${runs[@]}" --reference "Ground-only (${3%%=*})" --markdown "$out" > /dev/null
  echo "wrote $out"
  exit 0
fi

out=docs/default_300
mkdir -p "$out"
# A seed's Ground-only and Ours, their claims, the chain's pseudo-label quality and job times, from the
# checkout $1 (train seed $3, default 0): $out/<name>_seed<s>.md, <name>_claims_seed<s>.md,
# <name>_pseudolabel_quality_seed<s>.md and <name>_job_times[_seed<s>].md.
diagnose() {
  local name=$2 seed=${3:-0} replica=""
  if (( seed != 0 )); then replica="seeds/$seed/"; fi
  local r=$1/results/synth/$replica chain=$1/results/synth/${replica:-ours/}
  if [[ ! -f ${r}eval_N10.csv ]]; then   # a run stopped before its chain finished: N_1 alone
    g2a paper main --run "Ground-only=${r}eval_N1.csv" --markdown "$out/${name}_seed$seed.md" > /dev/null
    written+=", ${name}_seed$seed"
    return
  fi
  local runs=(--run "Ground-only=${r}eval_N1.csv" --run "Ours=${r}eval_N10.csv")
  g2a paper main "${runs[@]}" --markdown "$out/${name}_seed$seed.md" > /dev/null
  g2a paper claims "${runs[@]}" --markdown "$out/${name}_claims_seed$seed.md" > /dev/null
  shard_quality "$chain" "$out/${name}_pseudolabel_quality_seed$seed.md"
  local overlay=() times=${name}_job_times dest
  # the overlay only shapes the job list here (N_1's length does not): config/NAME.yaml where there is one
  if [[ -f config/$name.yaml ]]; then overlay=(-- --configfile "config/$name.yaml"); fi
  if (( seed != 0 )); then times+=_seed$seed; fi
  dest=$(realpath "$out")/$times.md
  (cd "$1" && python benchmarks/job_times.py "results/synth/${replica}eval_N1.csv" \
     "results/synth/${replica}eval_N10.csv" --markdown "$dest" "${overlay[@]}" > /dev/null)
  written+=", ${name}_seed$seed, ${name}_claims_seed$seed, ${name}_pseudolabel_quality_seed$seed, $times"
}
if [[ $1 == diagnosis ]]; then
  written=""
  diagnose . chain
  for run in "${@:2}"; do   # NAME=CHECKOUT[:SEED]
    name=${run%%=*} where=${run#*=}
    diagnose "${where%%:*}" "$name" "$([[ $where == *:* ]] && echo "${where##*:}" || echo 0)"
  done
  echo "wrote $out: ${written#, }"
  exit 0
fi
ablation_tables "$out"
if [[ $1 == ablations ]]; then
  echo "wrote $out: ablations_seed0 (+ plot), ablations_per_height_seed0, claims_seed0, ablation_job_times"
  exit 0
fi
cp "$R/report/miou_table.md" "$R/report/miou_vs_height.png" "$out/"   # `make run`'s table and plot
mapfile -t seed0 < <(seed_runs 0)
g2a paper main "${seed0[@]}" --markdown "$out/main_table_seed0.md" > /dev/null
g2a paper generalisation "${seed0[@]}" --markdown "$out/generalisation_seed0.md" > /dev/null
seeds_tables "$out" three_seeds 0 1 2
python benchmarks/job_times.py results/synth/paper/main_table.csv --results-in "$RUNS" \
  --markdown "$out/one_seed_job_times.md" -- --configfile config/one_seed.yaml > /dev/null
echo "wrote $out: miou_table, miou_vs_height, main_table_seed0, generalisation_seed0, main_table_three_seeds (+ plot),"\
     "generalisation_three_seeds, ablations_seed0 (+ plot), ablations_per_height_seed0, claims_seed0,"\
     "ablation_job_times, claims_three_seeds, one_seed_job_times"
