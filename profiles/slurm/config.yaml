# Slurm cluster, through snakemake-executor-plugin-slurm (2.8):
#   snakemake --workflow-profile none --profile profiles/slurm results/synth/eval_N10.csv
# (--workflow-profile none: else profiles/default, next to the Snakefile, is stacked on top of this profile
#  and its `cores: 2` caps every job's threads -- and so its --cpus-per-task -- at 2.)
# To adapt it to your cluster (README "Cluster and GPU"):
#   partition  slurm_partition under default-resources (CPU jobs); the GPU partition in &gpu_job below
#   account    slurm_account: <account> under default-resources (without one the plugin guesses your
#              default account with sacct and submits without one where that finds none)
#   GPU type   gpu_model: <type> next to gpu: 1 (sbatch --gpus=<type>:1), or instead of both
#              gres: "gpu:<type>:1" (sbatch --gres=gpu:<type>:1); never both: the plugin passes both on
#   QoS        qos: <qos> and constraint: <feature> (the plugin passes --qos / -C and refuses them in
#              slurm_extra); extra: slurm_extra: "'--<option>=<value>'" for anything else sbatch needs
# tests/slurm/run.sh runs the tiny chain with this profile on a one-node localhost Slurm. It reads this file
# and overrides only what that node cannot give: it drops gpu/gpu_model/gres, sets its own partition and
# caps threads at 2 and mem_mb at the node's memory; everything else here is used as it is.
executor: slurm
jobs: 4                              # jobs queued in Slurm at once (the chain itself is sequential)
latency-wait: 30                     # shared file systems may show outputs late
rerun-incomplete: true               # a killed training job resumes from its saved state
keep-going: true
show-failed-logs: true               # a failed job's log, printed (as profiles/default does)
printshellcmds: true
slurm-status-command: squeue         # works without slurmdbd; the plugin's default is sacct
slurm-init-seconds-before-status-checks: 5
default-resources:                   # the partition of every job; memory and runtime of rules that set none
  slurm_partition: debug             # placeholder: your CPU partition
  mem_mb: 2000
  runtime: 30                        # minutes
set-threads:                         # --cpus-per-task of each job (a rule's own `threads:` are 1-2)
  train_*: 8                         # every stage's train_<i> (g2a expands the pattern per config)
  train_baseline: 8
  pseudolabel_*: 4
  pseudolabel_by_ground_only: 4
  eval_*: 4
  eval_baseline: 4
  paper_qualitative: 4               # predicts with four methods' models (its rule's own: threads.eval)
set-resources:
  # training: one GPU each (plugin: `gpu` -> sbatch --gpus), host memory for the frame stores and loaders.
  # The rules are per stage (train_<i>, pseudolabel_<i>, eval_<i>, as many as the config has heights):
  # train_* stands for every train_<i> (so pseudolabel_*, eval_*); a rule named on its own, e.g.
  # train_1: {runtime: 300}, keeps the pattern's other resources (set-threads: its own threads).
  train_*: &gpu_job
    gpu: 1
    # gpu_model: a100                # your GPU type, if the cluster has several
    # slurm_partition: gpu           # your GPU partition, if it is not the default one
    mem_mb: 16000
    runtime: 120                     # minutes; N_1 trains longest on the default (2,400 iterations); config/paper.yaml: 75,000 each
  train_baseline: {<<: *gpu_job, runtime: 240}
  # pseudo-labelling and evaluation: CPU only (inference over a few hundred frames: the synthetic default's;
  # the real AirSim-Drone evaluates about 10,000 frames at 216x384: raise runtime, or give these a GPU too).
  # With config/paper.yaml (ResNet-101, 75,000 iterations a stage) on a GPU cluster, replace the four entries
  # below by a GPU each and longer limits, and raise train_*'s runtime (or let jobs resume: README):
  #   pseudolabel_*: &infer_job {<<: *gpu_job, runtime: 90}
  #   pseudolabel_by_ground_only: *infer_job
  #   eval_*: *infer_job
  #   eval_baseline: *infer_job
  pseudolabel_*: &cpu_job
    mem_mb: 4000
    runtime: 30
  pseudolabel_by_ground_only: *cpu_job
  eval_*: *cpu_job
  eval_baseline: *cpu_job
