# Local runs (read automatically by snakemake): one training job at a time on 2 cores.
cores: 2
rerun-incomplete: true     # a killed run resumes: train_i picks up its saved state
keep-going: true
printshellcmds: true
show-failed-logs: true
latency-wait: 5
