# Raw data -> frame stores. The synthetic default is generated here; real data sets are the user's.


rule synth:
    """Render the synthetic AirSim-like street (AirSim-Drone layout) for a data set with a `synth:` block."""
    output:
        manifest="data/{dataset}/synth.json",
    params:
        config=CONFIG_FILE,
        options=lambda wc: synth_params(dataset_spec(config, wc.dataset)),
        code=source_hash("synth"),
    log:
        "results/{dataset}/logs/synth.log",
    benchmark:
        "results/{dataset}/benchmarks/synth.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: THREADS["synth"]
    resources:
        mem_mb=2000,
        runtime=30,
    shell:
        "g2a synth --config {params.config} --dataset {wildcards.dataset} --workers {threads} --force > {log} 2>&1"


rule prepare:
    """Decode, resize and store one CSV frame list as an HDF5 frame store."""
    input:
        check_raw_data,
    output:
        "results/{dataset}/frames/{frame_list}.h5",
    params:
        config=CONFIG_FILE,
        spec=frame_store_params,
        code=source_hash("prepare"),
    log:
        "results/{dataset}/logs/prepare_{frame_list}.log",
    benchmark:
        "results/{dataset}/benchmarks/prepare_{frame_list}.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: THREADS["prepare"]
    # every frame list the target needs is read, and a bad row in it found, before the first (long) training
    priority: 10
    resources:
        mem_mb=4000,
        runtime=30,
    shell:
        "g2a prepare --config {params.config} --dataset {wildcards.dataset} --list {wildcards.frame_list} "
        "--out results/{wildcards.dataset}/frames > {log} 2>&1"
