# Figures and tables for `snakemake --report report.html`.


rule inspect:
    """Frame counts, class shares per height and a montage of one frame per height."""
    input:
        check_raw_data,
    output:
        montage=report("results/{dataset}/inspect/montage.png", caption="../report/montage.rst", category="Data"),
        summary="results/{dataset}/inspect/summary.json",
    params:
        config=CONFIG_FILE,
        dataset=lambda wc: {key: value for key, value in config["datasets"][wc.dataset].items()
                            if key not in ("synth", "claims")},  # what inspect reads
        files=raw_data_files,  # data of your own: an image or label edited in place redraws the montage
        code=source_hash("inspect"),
    log:
        "results/{dataset}/logs/inspect.log",
    benchmark:
        "results/{dataset}/benchmarks/inspect.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    shell:
        "g2a inspect --config {params.config} {wildcards.dataset} --montage {output.montage} --json {output.summary} > {log} 2>&1"


rule plot_miou_vs_height:
    """mIoU against flight height: Ground-only (N_1) and the progressive chain's last model N_n."""
    input:
        ground_only="results/{dataset}/eval_N1.csv",
        ours=lambda wc: f"results/{wc.dataset}/eval_N{chain_of(wc).length}.csv",
    output:
        plot=report("results/{dataset}/report/miou_vs_height.png", caption="../report/miou_vs_height.rst",
                    category="Results"),
        table=report("results/{dataset}/report/miou_table.csv", caption="../report/miou_table.rst",
                     category="Results"),
        markdown="results/{dataset}/report/miou_table.md",
    params:
        code=source_hash("tables"),
    log:
        "results/{dataset}/logs/plot_miou_vs_height.log",
    benchmark:
        "results/{dataset}/benchmarks/plot_miou_vs_height.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    shell:
        "g2a plot --eval Ground-only={input.ground_only} --eval Ours={input.ours} "
        "--plot {output.plot} --table {output.table} --markdown {output.markdown} > {log} 2>&1"
