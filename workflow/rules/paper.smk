# The paper's tables and figures (Sec. V), for any data set: results/{dataset}/paper/
#   snakemake --cores 2 results/synth/paper/index.md      (builds every one of them)
# Which eval CSVs each reads: g2a.workflow.PaperPlan (config `paper:`, `variants:`, `ablations:`).


rule paper_main_table:
    """Paper Tables 3/4: every method at every flight height, mean and std, RAI; seeds' mean and spread."""
    input:
        lambda wc: run_inputs(paper_plan(wc).main_runs()),
    output:
        table=report("results/{dataset}/paper/main_table.csv", caption="../report/main_table.rst", category="Paper"),
        markdown="results/{dataset}/paper/main_table.md",
        plot=report("results/{dataset}/paper/miou_vs_height.png", caption="../report/paper_miou_vs_height.rst",
                    category="Paper"),
    params:
        runs=lambda wc: run_args(paper_plan(wc).main_runs()),
        code=source_hash("tables"),
    log:
        "results/{dataset}/logs/paper/main_table.log",
    benchmark:
        "results/{dataset}/benchmarks/paper/main_table.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "g2a paper main {params.runs} --csv {output.table} --markdown {output.markdown} --plot {output.plot} "
        "> {log} 2>&1"


rule paper_generalisation:
    """Paper Table 5: every method on the test sequence (another area, random heights), with RAI."""
    input:
        lambda wc: run_inputs(paper_plan(wc).main_runs()),
    output:
        table=report("results/{dataset}/paper/generalisation.csv", caption="../report/generalisation.rst",
                     category="Paper"),
        markdown="results/{dataset}/paper/generalisation.md",
    params:
        runs=lambda wc: run_args(paper_plan(wc).main_runs()),
        code=source_hash("tables"),
    log:
        "results/{dataset}/logs/paper/generalisation.log",
    benchmark:
        "results/{dataset}/benchmarks/paper/generalisation.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "g2a paper generalisation {params.runs} --csv {output.table} --markdown {output.markdown} > {log} 2>&1"


rule paper_adaptability:
    """Paper Fig. 8: each method's mean mIoU over heights 2..h_i, trained up to the maximum height h_i."""
    input:
        lambda wc: sorted({str(p) for _, _, p in paper_plan(wc).adaptability_curves()}),
    output:
        table="results/{dataset}/paper/adaptability.csv",
        markdown="results/{dataset}/paper/adaptability.md",
        plot=report("results/{dataset}/paper/adaptability.png", caption="../report/adaptability.rst",
                    category="Paper"),
    params:
        curves=lambda wc: pair_args("--curve", ((f"{m}@{h:g}", p) for m, h, p in paper_plan(wc).adaptability_curves())),
        code=source_hash("tables"),
    log:
        "results/{dataset}/logs/paper/adaptability.log",
    benchmark:
        "results/{dataset}/benchmarks/paper/adaptability.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "g2a paper adaptability {params.curves} --csv {output.table} --markdown {output.markdown} "
        "--plot {output.plot} > {log} 2>&1"


rule paper_progression:
    """Paper Fig. 9: mIoU of N_1 ... N_n on every flight height."""
    input:
        lambda wc: [str(p) for p in paper_plan(wc).progression().values()],
    output:
        table="results/{dataset}/paper/progression.csv",
        markdown="results/{dataset}/paper/progression.md",
        plot=report("results/{dataset}/paper/progression.png", caption="../report/progression.rst",
                    category="Paper"),
    params:
        stages=lambda wc: pair_args("--stage", paper_plan(wc).progression().items()),
        code=source_hash("tables"),
    log:
        "results/{dataset}/logs/paper/progression.log",
    benchmark:
        "results/{dataset}/benchmarks/paper/progression.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "g2a paper progression {params.stages} --csv {output.table} --markdown {output.markdown} "
        "--plot {output.plot} > {log} 2>&1"


rule paper_ablations:
    """Paper Fig. 10: sampling intervals, MixView and nearest-neighbour pseudo-labelling on and off."""
    input:
        lambda wc: run_inputs(paper_plan(wc).ablation_runs()),
    output:
        table=report("results/{dataset}/paper/ablations.csv", caption="../report/ablations.rst", category="Paper"),
        markdown="results/{dataset}/paper/ablations.md",
        plot=report("results/{dataset}/paper/ablations.png", caption="../report/ablations_plot.rst", category="Paper"),
    params:
        runs=lambda wc: run_args(paper_plan(wc).ablation_runs()),
        code=source_hash("tables"),
    log:
        "results/{dataset}/logs/paper/ablations.log",
    benchmark:
        "results/{dataset}/benchmarks/paper/ablations.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "g2a paper ablations {params.runs} --csv {output.table} --markdown {output.markdown} --plot {output.plot} "
        "> {log} 2>&1"


rule paper_per_class:
    """Paper Tables 8/9: IoU of each class for Ground-only and Ours, with the class's pixel share."""
    input:
        evals=lambda wc: [str(p) for p in paper_plan(wc).per_class().values()],
        shares="results/{dataset}/inspect/summary.json",
    output:
        table=report("results/{dataset}/paper/per_class.csv", caption="../report/per_class.rst", category="Paper"),
        markdown="results/{dataset}/paper/per_class.md",
    params:
        evals=lambda wc: pair_args("--eval", paper_plan(wc).per_class().items()),
        code=source_hash("tables"),
    log:
        "results/{dataset}/logs/paper/per_class.log",
    benchmark:
        "results/{dataset}/benchmarks/paper/per_class.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "g2a paper per-class {params.evals} --shares {input.shares} --csv {output.table} "
        "--markdown {output.markdown} > {log} 2>&1"


rule paper_claims:
    """The paper's claims (Sec. V) on the main table's and the ablation table's runs: measured, paper, holds."""
    input:
        lambda wc: sorted(set(run_inputs(paper_plan(wc).main_runs()) + run_inputs(paper_plan(wc).ablation_runs()))),
    output:
        table=report("results/{dataset}/paper/claims.csv", caption="../report/claims.rst", category="Paper"),
        markdown="results/{dataset}/paper/claims.md",
    params:
        runs=lambda wc: run_args(paper_plan(wc).main_runs()),
        ablations=lambda wc: run_args(paper_plan(wc).ablation_runs(), "--ablation"),
        parts=lambda wc: claim_args(paper_plan(wc)),
        code=source_hash("tables"),
    log:
        "results/{dataset}/logs/paper/claims.log",
    benchmark:
        "results/{dataset}/benchmarks/paper/claims.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "g2a paper claims {params.runs} {params.ablations} {params.parts} --csv {output.table} "
        "--markdown {output.markdown} > {log} 2>&1"


rule paper_qualitative:
    """Paper Fig. 6/7: image, ground truth and each method's prediction at several heights."""
    input:
        models=lambda wc: [str(p) for p in paper_plan(wc).qualitative_models().values()],
        stores=lambda wc: [str(p) for _, p in paper_plan(wc).qualitative_stores()],
    output:
        report("results/{dataset}/paper/qualitative.png", caption="../report/qualitative.rst", category="Paper"),
    params:
        config=CONFIG_FILE,
        models=lambda wc: pair_args("--model", paper_plan(wc).qualitative_models().items()),
        stores=lambda wc: pair_args("--store", paper_plan(wc).qualitative_stores()),
        frames=lambda wc: paper_plan(wc).qualitative_frames(),
        colours=lambda wc: config["datasets"][wc.dataset]["palette"],  # a palette edit redraws the figure
        code=source_hash("eval"),
        tables=source_hash("tables"),
    log:
        "results/{dataset}/logs/paper/qualitative.log",
    benchmark:
        "results/{dataset}/benchmarks/paper/qualitative.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: THREADS["eval"]
    resources:
        mem_mb=2000,
        runtime=10,
        model_jobs=1,  # predicts with each method's model, one after another
    shell:
        "g2a paper qualitative --config {params.config} --dataset {wildcards.dataset} {params.models} "
        "{params.stores} --frames {params.frames} --plot {output} --threads {threads} > {log} 2>&1"


rule paper_pseudolabel_quality:
    """Beyond the paper: how right the main chain's pseudo-labels are at each height, before and after N_i."""
    input:
        shards=lambda wc: [str(p) for p in paper_plan(wc).chain().shards()],
        frames=lambda wc: [str(p) for p in paper_plan(wc).chain().shard_stores()],  # each shard reads its store
    output:
        table="results/{dataset}/paper/pseudolabel_quality.csv",
        markdown=report("results/{dataset}/paper/pseudolabel_quality.md",
                        caption="../report/pseudolabel_quality.rst", category="Paper"),
    params:
        config=CONFIG_FILE,
        shards=lambda wc, input: " ".join(f"--shard {shard}" for shard in input.shards),
        code=source_hash("shard_quality"),
    log:
        "results/{dataset}/logs/paper/pseudolabel_quality.log",
    benchmark:
        "results/{dataset}/benchmarks/paper/pseudolabel_quality.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "g2a eval-shards --config {params.config} --dataset {wildcards.dataset} {params.shards} "
        "--out {output.table} --markdown {output.markdown} > {log} 2>&1"


rule paper:
    """Every table and figure of the paper, and an index that shows the tables."""
    input:
        lambda wc: [str(p) for p in paper_plan(wc).outputs()],
    output:
        "results/{dataset}/paper/index.md",
    params:
        sections=lambda wc: pair_args("--section", paper_plan(wc).sections()),
        code=source_hash("tables"),
    log:
        "results/{dataset}/logs/paper/index.log",
    benchmark:
        "results/{dataset}/benchmarks/paper/index.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    shell:
        "g2a paper index {params.sections} --markdown {output} > {log} 2>&1"
