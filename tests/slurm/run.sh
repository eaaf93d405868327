#!/usr/bin/env bash
# Run the tiny synthetic chain through profiles/slurm on a throw-away one-node Slurm cluster on localhost,
# then run it again locally (profiles/default) and check both gave the same results.
#
#   sudo bash tests/slurm/run.sh          (root: it installs Debian packages and starts daemons)
#
# What it does:
#   1. installs slurmctld, slurmd, slurm-client and munge with apt-get, only if one of their commands is missing;
#   2. writes slurm.conf, a munge key and all daemon state into one temporary folder (nothing under /etc);
#   3. starts munged, slurmctld and slurmd by hand (no systemd) on loopback, on two free ports;
#   4. waits (bounded) until `sinfo` shows the node idle;
#   5. runs `snakemake --profile profiles/slurm` on config/test.yaml (N_1 shortened to 8 iterations;
#      target results/synth/eval_N2.csv: every kind of job -- synth, prepare, train_1, pseudolabel_2, train_2,
#      eval_2 -- once; a longer chain only repeats them, at some 20 s of Slurm polling a job), overriding on
#      the command line only what this node cannot give (no GPU, 2 CPUs, its partition), and checks with
#      squeue that the jobs got the profile's resources;
#   6. runs the same target with profiles/default in a second folder, at the same time as step 5 (the Slurm
#      run waits on sbatch and squeue most of its time);
#   7. compares checkpoints and the eval CSV byte for byte (provenance line included), and the training
#      curves in every column but their timing (g2a.train.curve: they differ from run to run);
#   8. on any exit: cancels its jobs, stops the daemons it started (by their pids) and removes the folder.
#
# Exit codes: 0 PASS; 1 FAIL (the two runs differ); 2 the cluster did not come up; 3 a workflow run
# failed; 4 usage error or missing tool (snakemake/python not on PATH); 77 SKIP (not root, or the
# packages are missing and cannot be installed) -- the reason is printed on a line starting "SKIP:".
#
# Environment: G2A_SLURM_KEEP=1 keeps the temporary folder (its path is printed; kept anyway on FAIL);
#   G2A_SLURM_WAIT (seconds, default 60) bounds the wait for the node to become idle;
#   G2A_SLURM_N1_ITERATIONS (default 8) sets N_1's iterations in both runs (see prepare_workdir).
set -euo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
TARGET=results/synth/eval_N2.csv
LAST_STAGE=${TARGET##*eval_N}
LAST_STAGE=${LAST_STAGE%.csv}  # the chain's last stage: N_1 .. N_LAST_STAGE run
CONFIG=$REPO/config/test.yaml
PROFILE=$REPO/profiles/slurm
PARTITION=debug
NODE_CPUS=2            # = profiles/default's cores: train/pseudolabel/eval get 2 threads in both runs
WAIT_S=${G2A_SLURM_WAIT:-60}
N1_ITERATIONS=${G2A_SLURM_N1_ITERATIONS:-8}
PACKAGES=(slurmctld slurmd slurm-client munge)
COMMANDS=(slurmctld slurmd sinfo sbatch squeue scancel scontrol srun munged)

START=$(date +%s)
log() { printf '[slurm-test %4ds] %s\n' "$(($(date +%s) - START))" "$*"; }
skip() { echo "SKIP: $*"; exit 77; }
die() {  # code, message: once the temporary folder exists it is kept (and named in the last lines) to debug
    local code=$1
    shift
    if [[ -n ${TMP:-} ]]; then G2A_SLURM_KEEP=1; fi
    echo "ERROR: $*" >&2
    echo "FAIL"
    exit "$code"
}

# --- 1. prerequisites ----------------------------------------------------------------------------------
[[ $(id -u) -eq 0 ]] || skip "tests/slurm/run.sh must run as root (it installs Debian packages and starts" \
    "munged/slurmctld/slurmd); run: sudo bash tests/slurm/run.sh"
for tool in python snakemake g2a; do
    command -v "$tool" >/dev/null || die 4 "'$tool' is not on PATH; activate the environment first" \
        "(make env; export PATH=$REPO/.venv/bin:\$PATH)"
done

missing_commands() {
    local c out=()
    for c in "${COMMANDS[@]}"; do command -v "$c" >/dev/null || out+=("$c"); done
    echo "${out[*]}"
}

install_packages() {
    command -v apt-get >/dev/null || skip "Slurm commands missing ($1) and no apt-get to install" \
        "${PACKAGES[*]} (a Debian/Ubuntu machine is needed)"
    log "installing ${PACKAGES[*]} (missing: $1)"
    # keep the packages' maintainer scripts from starting system daemons: this script starts its own
    local policy=/usr/sbin/policy-rc.d made_policy=0
    if [[ ! -e $policy ]]; then
        printf '#!/bin/sh\nexit 101\n' >"$policy" && chmod 755 "$policy" && made_policy=1
    fi
    local apt_log rc=0
    apt_log=$(mktemp)
    if ! DEBIAN_FRONTEND=noninteractive timeout 300 apt-get install -y -q --no-install-recommends \
            "${PACKAGES[@]}" >"$apt_log" 2>&1; then
        log "apt-get install failed; updating the package lists once and retrying"
        DEBIAN_FRONTEND=noninteractive timeout 180 apt-get update -q >>"$apt_log" 2>&1 || true
        DEBIAN_FRONTEND=noninteractive timeout 300 apt-get install -y -q --no-install-recommends \
            "${PACKAGES[@]}" >>"$apt_log" 2>&1 || rc=$?
    fi
    if ((made_policy)); then rm -f "$policy"; fi
    if [[ $rc -ne 0 ]]; then
        tail -n 5 "$apt_log" | sed 's/^/  apt: /'
        rm -f "$apt_log"
        skip "could not install ${PACKAGES[*]} with apt-get (exit $rc; no network or no such packages)"
    fi
    rm -f "$apt_log"
}

missing=$(missing_commands)
[[ -z $missing ]] || install_packages "$missing"
missing=$(missing_commands)
[[ -z $missing ]] || skip "after installing ${PACKAGES[*]}, still missing: $missing"
log "using $(slurmctld -V) and $(munged --version 2>&1 | head -n 1 | awk '{print $1}')"

# --- 2. temporary state and config -----------------------------------------------------------------------
TMP=$(mktemp -d /tmp/g2a-slurm.XXXXXX)
chmod 755 "$TMP"
PIDS=()          # daemons started here, stopped in this order reversed
CHILD=""         # the running snakemake, in a session (process group) of its own
LOCAL_CHILD=""   # the local run's snakemake, beside it (same)
stop_group() {   # pid of a group leader: TERM its group, KILL it after 20 s
    local waited
    kill -TERM -- "-$1" 2>/dev/null || return 0
    for ((waited = 0; waited < 200; waited++)); do
        kill -0 -- "-$1" 2>/dev/null || break
        sleep 0.1
    done
    kill -KILL -- "-$1" 2>/dev/null || true
    wait "$1" 2>/dev/null || true
}
cleanup() {
    local rc=$?
    trap - EXIT INT TERM
    if [[ ${#PIDS[@]} -gt 0 ]]; then
        log "cleaning up: cancelling jobs, stopping daemons ${PIDS[*]}"
        # SLURM_CONF points at this script's cluster: this touches no other Slurm
        timeout 10 scancel --full --quiet --user="$(id -un)" >/dev/null 2>&1 || true
    fi
    local child
    for child in "$CHILD" "$LOCAL_CHILD"; do
        if [[ -n $child ]] && kill -0 "$child" 2>/dev/null; then
            log "stopping the running snakemake (pid $child) and its jobs"
            stop_group "$child"
        fi
    done
    if [[ ${#PIDS[@]} -gt 0 ]]; then
        local i pid waited
        for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
            pid=${PIDS[i]}
            kill -TERM "$pid" 2>/dev/null || continue
            for ((waited = 0; waited < 100; waited++)); do
                kill -0 "$pid" 2>/dev/null || break
                sleep 0.1
            done
            if kill -0 "$pid" 2>/dev/null; then
                log "daemon $pid did not stop in 10 s; killing it"
                kill -KILL "$pid" 2>/dev/null || true
            fi
            wait "$pid" 2>/dev/null || true
        done
    fi
    if [[ ${G2A_SLURM_KEEP:-0} == 1 ]]; then
        log "kept $TMP (G2A_SLURM_KEEP=1)"
    else
        rm -rf "$TMP"
    fi
    exit "$rc"
}
trap cleanup EXIT
trap 'log "interrupted"; exit 130' INT
trap 'log "terminated"; exit 143' TERM

free_port() {
    python -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}
NODE=$(hostname -s)
CTLD_PORT=$(free_port)
SLURMD_PORT=$(free_port)
while [[ $SLURMD_PORT == "$CTLD_PORT" ]]; do SLURMD_PORT=$(free_port); done
MEM_TOTAL_MB=$(awk '/^MemTotal:/ {print int($2 / 1024)}' /proc/meminfo)
REAL_MEM_MB=$((MEM_TOTAL_MB * 9 / 10))          # a bit under the machine's, as slurmd requires
mkdir -p "$TMP/etc" "$TMP/munge" "$TMP/state" "$TMP/spool" "$TMP/log" "$TMP/run"
chmod 700 "$TMP/munge"

export SLURM_CONF=$TMP/etc/slurm.conf
MUNGE_SOCKET=$TMP/munge/munge.socket
cat >"$SLURM_CONF" <<EOF
# written by $REPO/tests/slurm/run.sh: a one-node cluster on localhost, removed when the script exits
ClusterName=g2atest
SlurmctldHost=$NODE(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$MUNGE_SOCKET
StateSaveLocation=$TMP/state
SlurmdSpoolDir=$TMP/spool
SlurmctldPidFile=$TMP/run/slurmctld.pid
SlurmdPidFile=$TMP/run/slurmd.pid
SlurmctldLogFile=$TMP/log/slurmctld.log
SlurmdLogFile=$TMP/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
# no slurmdbd, no cgroups: finished jobs stay visible to squeue for MinJobAge seconds
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/backfill
ReturnToService=2
MinJobAge=600
InactiveLimit=0
KillWait=5
SlurmctldTimeout=30
SlurmdTimeout=60
# use the configured CPUs/memory whatever the hardware reports
SlurmdParameters=config_overrides
NodeName=$NODE NodeAddr=127.0.0.1 NodeHostname=$NODE CPUs=$NODE_CPUS RealMemory=$REAL_MEM_MB State=UNKNOWN
PartitionName=$PARTITION Nodes=$NODE Default=YES MaxTime=INFINITE State=UP
EOF
log "wrote $SLURM_CONF (node $NODE, $NODE_CPUS CPUs, ${REAL_MEM_MB} MB, ports $CTLD_PORT/$SLURMD_PORT)"

# --- 3. daemons ---------------------------------------------------------------------------------------------
# a private munge key: the machine's /etc/munge/munge.key is neither read nor created
if command -v mungekey >/dev/null; then
    mungekey --create --keyfile="$TMP/munge/munge.key" --force
else
    dd if=/dev/urandom of="$TMP/munge/munge.key" bs=1024 count=1 status=none
fi
chmod 400 "$TMP/munge/munge.key"

start_daemon() {  # name, log file, command...: start in the foreground mode, in the background
    local name=$1 logfile=$2
    shift 2
    "$@" >>"$logfile" 2>&1 &
    PIDS+=($!)
    log "started $name (pid $!)"
}
start_daemon munged "$TMP/log/munged.out" munged --foreground --force \
    --key-file="$TMP/munge/munge.key" --socket="$MUNGE_SOCKET" --pid-file="$TMP/run/munged.pid" \
    --log-file="$TMP/log/munged.log" --seed-file="$TMP/munge/munge.seed"
for ((i = 0; i < 50; i++)); do [[ -S $MUNGE_SOCKET ]] && break; sleep 0.1; done
munge --socket="$MUNGE_SOCKET" -n </dev/null | unmunge --socket="$MUNGE_SOCKET" >/dev/null 2>&1 ||
    die 2 "munged did not answer on $MUNGE_SOCKET; see $TMP/log/munged.log: $(tail -n 3 "$TMP/log/munged.log" \
        "$TMP/log/munged.out" 2>/dev/null)"
start_daemon slurmctld "$TMP/log/slurmctld.out" slurmctld -D -i
start_daemon slurmd "$TMP/log/slurmd.out" slurmd -D -N "$NODE"

# --- 4. wait for the node ---------------------------------------------------------------------------------
log "waiting up to ${WAIT_S}s for node $NODE to be idle"
deadline=$(($(date +%s) + WAIT_S))
state=""
while :; do
    state=$(timeout 5 sinfo --noheader --nodes="$NODE" --format=%T 2>/dev/null | head -n 1 || true)
    [[ $state == idle ]] && break
    for pid in "${PIDS[@]}"; do
        kill -0 "$pid" 2>/dev/null || die 2 "a daemon (pid $pid) exited; logs in $TMP/log:" \
            "$(tail -n 5 "$TMP"/log/*.log "$TMP"/log/*.out 2>/dev/null)"
    done
    if (($(date +%s) > deadline)); then
        G2A_SLURM_KEEP=1
        die 2 "node $NODE not idle after ${WAIT_S}s (sinfo state: '${state:-no answer}'); logs kept in" \
            "$TMP/log (slurmctld.log, slurmd.log): $(tail -n 5 "$TMP/log/slurmctld.log" "$TMP/log/slurmd.log" \
            2>/dev/null). Raise G2A_SLURM_WAIT if the machine is just slow."
    fi
    sleep 1
done
log "cluster up: $(sinfo --noheader --format='%P %a %D %T %c CPUs %m MB')"

# --- 5. the chain through profiles/slurm ------------------------------------------------------------------
# Only what this node cannot give is overridden, read from the profile itself so that the test follows it:
# no gpu/gpu_model/gres (no GPUs here), the partition is this cluster's, threads and cpus_per_task at most
# the node's CPUs, mem_mb at most its memory. Runtimes, other resources and every other profile setting stay.
overlay_args() {
    python - "$PROFILE/config.yaml" "$PARTITION" "$NODE_CPUS" "$REAL_MEM_MB" <<'PY'
import shlex
import sys

import yaml

path, partition, cpus, mem = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
profile = yaml.safe_load(open(path))
gpu_keys = {"gpu", "gpu_model", "gpus", "cpus_per_gpu", "tasks_per_gpu"}


def local(resources):
    out = {}
    for key, value in resources.items():
        if key in gpu_keys or (key == "gres" and "gpu" in str(value)) or key == "slurm_account":
            continue
        if key == "slurm_partition":
            value = partition
        elif key in ("mem_mb", "mem_mb_per_cpu") and isinstance(value, int):
            value = min(value, mem)
        elif key == "cpus_per_task" and isinstance(value, int):
            value = min(value, cpus)
        out[key] = value
    return out


args = ["--default-resources"] + [f"{k}={v}" for k, v in local(
    {**profile.get("default-resources", {}), "slurm_partition": partition}).items()]
set_resources = [f"{rule}:{k}={v}" for rule, res in profile.get("set-resources", {}).items()
                 for k, v in local(res).items()]
if set_resources:
    args += ["--set-resources", *set_resources]
set_threads = [f"{rule}={min(int(n), cpus)}" for rule, n in profile.get("set-threads", {}).items()]
if set_threads:
    args += ["--set-threads", *set_threads]
print(shlex.join(args))
PY
}
OVERLAY=$(overlay_args) || die 4 "could not read $PROFILE/config.yaml (is it valid YAML?)"
echo "$OVERLAY" >"$TMP/overlay.txt"
log "overrides on top of --profile profiles/slurm: no GPU, partition $PARTITION, threads <= $NODE_CPUS" \
    "($(wc -w <"$TMP/overlay.txt") words; G2A_SLURM_KEEP=1 keeps them in $TMP/overlay.txt)"

prepare_workdir() {  # config/test.yaml, with N_1's iterations set (config.yaml's stages."1" survives its
    # `stages: {}`, as Snakemake merges config files, and would train N_1 2,400 iterations in each run)
    mkdir -p "$1"
    python - "$CONFIG" "$1/test.yaml" "$N1_ITERATIONS" <<'PY'
import sys

import yaml

config = yaml.safe_load(open(sys.argv[1]))
config.setdefault("stages", {})["1"] = {"iterations": int(sys.argv[3])}
yaml.safe_dump(config, open(sys.argv[2], "w"), sort_keys=False)
PY
}
run_workflow() {  # workdir, log, snakemake options...: in the background (signals reach the trap at once)
    local workdir=$1 logfile=$2 rc=0
    shift 2
    # the target first: --set-threads, --configfile etc. take several values and would swallow it
    (cd "$workdir" && exec setsid snakemake -s "$REPO/Snakefile" "$TARGET" "$@" --configfile test.yaml) \
        >"$logfile" 2>&1 </dev/null &
    CHILD=$!
    wait "$CHILD" || rc=$?
    CHILD=""
    return "$rc"
}

# Inside a job the executor plugin runs the rule with `srun`, but strips SLURM_* from srun's environment, so
# srun would look for /etc/slurm/slurm.conf. Rather than writing there, a wrapper first on the jobs' PATH
# (sbatch --export=ALL) points the real srun at this cluster's config.
mkdir -p "$TMP/bin"
printf '#!/bin/sh\nSLURM_CONF=%q exec %q "$@"\n' "$SLURM_CONF" "$(command -v srun)" >"$TMP/bin/srun"
chmod 755 "$TMP/bin/srun"

SLURM_DIR=$TMP/run-slurm
LOCAL_DIR=$TMP/run-local
prepare_workdir "$SLURM_DIR"
prepare_workdir "$LOCAL_DIR"
# the local run goes first, in the background: its jobs fill the Slurm run's waits on the scheduler
log "running $TARGET locally (profiles/default) in $LOCAL_DIR, beside the Slurm run"
# (exec setsid: the job is the leader of a process group of its own, which cleanup stops as a whole)
(cd "$LOCAL_DIR" && exec setsid bash -c 't=$(date +%s)
    snakemake -s "$1/Snakefile" "$2" --profile "$1/profiles/default" --configfile test.yaml &&
        echo $(($(date +%s) - t)) >"$3"' _ "$REPO" "$TARGET" "$TMP/local-seconds") \
    >"$TMP/local-run.log" 2>&1 </dev/null &
LOCAL_CHILD=$!
log "running $TARGET through Slurm in $SLURM_DIR"
t0=$(date +%s)
# --workflow-profile none: otherwise profiles/default (cores: 2, next to the Snakefile) is stacked on top
eval "overlay=($OVERLAY)"
if ! PATH=$TMP/bin:$PATH run_workflow "$SLURM_DIR" "$TMP/slurm-run.log" \
        --workflow-profile none --profile "$PROFILE" "${overlay[@]}"; then
    tail -n 40 "$TMP/slurm-run.log"
    for f in "$SLURM_DIR"/results/synth/logs/ours/*.log; do [[ -f $f ]] && { echo "== $f"; tail -n 5 "$f"; }; done
    G2A_SLURM_KEEP=1
    die 3 "snakemake --profile profiles/slurm failed; full log: $TMP/slurm-run.log, Slurm job logs under" \
        "$SLURM_DIR/.snakemake/slurm_logs, daemon logs in $TMP/log"
fi
SLURM_S=$(($(date +%s) - t0))
submitted=$(grep -c "has been submitted with SLURM jobid" "$TMP/slurm-run.log" || true)
log "Slurm run done in ${SLURM_S}s ($submitted jobs submitted with sbatch)"
# the jobs really ran in Slurm, with the profile's per-rule resources: ask the controller (MinJobAge keeps them)
squeue --noheader --states=all --format='%i %T %k %C %m' >"$TMP/jobs.txt"
sed 's/^/  squeue: /' "$TMP/jobs.txt"
completed=$(awk '$2 == "COMPLETED"' "$TMP/jobs.txt" | wc -l)
[[ $submitted -gt 0 && $completed -eq $submitted ]] ||
    die 1 "$submitted jobs submitted, but squeue lists $completed COMPLETED (see $TMP/jobs.txt above)"
# each job's CPUs and memory in Slurm are the profile's set-threads / set-resources (capped to the node)
python - "$PROFILE/config.yaml" "$TMP/jobs.txt" "$NODE_CPUS" "$REAL_MEM_MB" <<'PY' ||
import re
import sys

import yaml

profile = yaml.safe_load(open(sys.argv[1]))
cpus, mem = int(sys.argv[3]), int(sys.argv[4])


def entry(table, rule):
    """A rule's profile entry: its own, else its stage pattern's (train_* for train_3), as the workflow reads it."""
    return table.get(rule, table.get(re.sub(r"_[0-9]+$", "_*", rule)))


checked, wrong = set(), []
for line in open(sys.argv[2]):
    _, _, comment, job_cpus, job_mem = line.split()
    rule = re.match(r"rule_(.+?)(_wildcards_.*)?$", comment).group(1)
    want_cpus = min(int(entry(profile.get("set-threads", {}), rule) or 0), cpus)
    want_mem = (entry(profile.get("set-resources", {}), rule) or {}).get("mem_mb")
    if want_cpus and int(job_cpus) != want_cpus:
        wrong.append(f"{rule}: {job_cpus} CPUs, not {want_cpus}")
    if want_mem and job_mem != f"{min(int(want_mem), mem)}M":
        wrong.append(f"{rule}: {job_mem} memory, not {min(int(want_mem), mem)}M")
    if want_cpus or want_mem:
        checked.add(rule)
print("\n".join(wrong) or f"checked against the profile: {' '.join(sorted(checked))}")
sys.exit(1 if wrong or not any(r.startswith("train_") for r in checked) else 0)
PY
    die 1 "Slurm did not give the jobs the profile's resources (above; squeue: $TMP/jobs.txt)"
log "$completed Slurm jobs COMPLETED with the profile's CPUs and memory"

# --- 6. the same chain locally (started beside the Slurm run, above) -------------------------------------------
log "waiting for the local run (profiles/default) in $LOCAL_DIR"
rc=0
wait "$LOCAL_CHILD" || rc=$?
LOCAL_CHILD=""
if [[ $rc -ne 0 ]]; then
    tail -n 40 "$TMP/local-run.log"
    G2A_SLURM_KEEP=1
    die 3 "the local run failed (exit $rc); full log: $TMP/local-run.log"
fi
LOCAL_S=$(<"$TMP/local-seconds")
log "local run done in ${LOCAL_S}s"

# --- 7. compare -----------------------------------------------------------------------------------------------
same_curve() {  # two training curves: equal in every column but their timing (g2a.train.curve.untimed)
    python - "$1" "$2" <<'PY'
import sys
from pathlib import Path

from g2a.train.curve import read_curve, untimed

a, b = (untimed(read_curve(Path(p))) for p in sys.argv[1:])
sys.exit(0 if a == b and a else 1)
PY
}
compared=0
differ=()
while IFS= read -r rel; do
    compared=$((compared + 1))
    if [[ ! -f $SLURM_DIR/$rel ]]; then
        differ+=("$rel (missing in the Slurm run)")
    elif [[ $rel == *.curve.csv ]]; then
        same_curve "$LOCAL_DIR/$rel" "$SLURM_DIR/$rel" || differ+=("$rel (beyond its timing)")
    elif ! cmp -s "$LOCAL_DIR/$rel" "$SLURM_DIR/$rel"; then
        differ+=("$rel")
    fi
done < <(cd "$LOCAL_DIR" && find results/synth -type f \( -name 'N*.pt' -o -name 'N*.curve.csv' \
    -o -name 'eval_N*.csv' \) | sort)
expected=$((2 * LAST_STAGE + 1))  # N_i.pt and N_i.curve.csv for i <= LAST_STAGE, and the eval CSV
[[ $compared -eq $expected ]] ||
    die 1 "$compared checkpoints/curves/eval CSVs in the local run, not $expected (N1..N$LAST_STAGE and $TARGET)"
if [[ ${#differ[@]} -gt 0 ]]; then
    G2A_SLURM_KEEP=1
    printf '  differs: %s\n' "${differ[@]}"
    die 1 "${#differ[@]} of $compared outputs differ between $SLURM_DIR and $LOCAL_DIR"
fi
log "$compared outputs identical: N1..N$LAST_STAGE checkpoints and $TARGET byte for byte, curves but for their timing"
log "wall times: Slurm run ${SLURM_S}s, local run ${LOCAL_S}s, whole script $(($(date +%s) - START))s"
echo "PASS"
