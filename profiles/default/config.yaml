# Local runs (read automatically by snakemake): one training job at a time on 2 cores.
cores: 2
resources:                 # every train, pseudolabel and eval job holds a model (on the GPU where there is one):
  - model_jobs=1           # one at a time, whatever --cores; more with --resources model_jobs=N where they fit
rerun-incomplete: true     # a killed run resumes: train_i picks up its saved state
keep-going: true
printshellcmds: true
show-failed-logs: true
latency-wait: 5
