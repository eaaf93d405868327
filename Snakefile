# g2a: progressive self-distillation for ground-to-aerial perception, as a cached, resumable workflow.
#   snakemake --cores 2 results/synth/eval_N10.csv     (the chain up to N_10 on the synthetic default)
#   snakemake --cores 2                                 (everything in `rule all`, plus the report inputs)
import os

from snakemake.utils import min_version, validate

min_version("9.0")


configfile: os.path.join(workflow.basedir, "config", "config.yaml")


validate(config, "workflow/schemas/config.schema.json")


wildcard_constraints:
    dataset="[A-Za-z0-9_-]+",
    frame_list="[A-Za-z0-9_.-]+",
    chain="ours|seeds/[0-9]+|(ablations|variants)/[a-z0-9_]+(/seeds/[0-9]+)?",
    eval_dir="((ablations|variants)/[a-z0-9_]+/)?(seeds/[0-9]+/)?",
    replica="(seeds/[0-9]+/)?",
    upto="(upto[0-9]+/)?",
    bdir="(baselines/upto[0-9]+/)?",


include: "workflow/rules/common.smk"
include: "workflow/rules/data.smk"
include: "workflow/rules/chain.smk"
include: "workflow/rules/baselines.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/paper.smk"


rule all:
    input:
        [f"results/{name}/eval_N{n}.csv" for name, n in DEFAULT_TARGETS],
        [f"results/{name}/report/miou_vs_height.png" for name, _ in DEFAULT_TARGETS],
        [f"results/{name}/inspect/montage.png" for name, _ in DEFAULT_TARGETS],  # the report's data montage
    default_target: True
