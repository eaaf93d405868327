# Slurm cluster: `snakemake --profile profiles/slurm results/synth/eval_N10.csv`
# Adapt slurm_partition (and slurm_account, or keep slurm-no-account) to your cluster; README "Cluster".
executor: slurm
jobs: 4
latency-wait: 30
rerun-incomplete: true
keep-going: true
printshellcmds: true
slurm-no-account: true               # replace with slurm_account in default-resources on accounting clusters
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 5
default-resources:
  slurm_partition: debug             # placeholder: your CPU partition
  mem_mb: 2000
  runtime: 30
set-threads:
  train_1: 8
  train_2: 8
  train_3: 8
  train_4: 8
  train_5: 8
  train_6: 8
  train_7: 8
  train_8: 8
  train_9: 8
  train_10: 8
set-resources:
  # training on one GPU each; `gpu` / `gpu_model` are read by the slurm executor plugin (--gpus)
  train_1: {gpu: 1, mem_mb: 16000, runtime: 120}
  train_2: {gpu: 1, mem_mb: 16000, runtime: 120}
  train_3: {gpu: 1, mem_mb: 16000, runtime: 120}
  train_4: {gpu: 1, mem_mb: 16000, runtime: 120}
  train_5: {gpu: 1, mem_mb: 16000, runtime: 120}
  train_6: {gpu: 1, mem_mb: 16000, runtime: 120}
  train_7: {gpu: 1, mem_mb: 16000, runtime: 120}
  train_8: {gpu: 1, mem_mb: 16000, runtime: 120}
  train_9: {gpu: 1, mem_mb: 16000, runtime: 120}
  train_10: {gpu: 1, mem_mb: 16000, runtime: 120}
