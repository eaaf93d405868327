# Baselines with the same trainer: Ground-only (= the chain's N_1), Pseudo-Labeling, ClassMix, Oracle.
#   results/{dataset}/{replica}eval_{ground_only,pseudo_labeling,classmix,oracle}.csv
# {replica}: '' (the config's seed) or 'seeds/<s>/'; trained on heights 1..i only (the paper's Fig. 8):
#   results/{dataset}/{replica}baselines/upto<i>/eval_<method>.csv


rule pseudolabel_by_ground_only:
    """Pseudo-Labeling (Lee 2013): N_1 labels the frames of flight height k."""
    input:
        checkpoint=lambda wc: replica_chain(wc).checkpoint(1),
        frames=lambda wc: replica_chain(wc).train_frames(flight_height_index(wc)),
    output:
        "results/{dataset}/{replica}baselines/shards/X{k}_by_N1.h5",
    params:
        config=CONFIG_FILE,
        height=lambda wc: replica_chain(wc).height(flight_height_index(wc)).height,
        options=config.get("pseudolabel", {}),
        code=source_hash("pseudolabel"),
    log:
        "results/{dataset}/logs/{replica}baselines/pseudolabel_X{k}_by_N1.log",
    benchmark:
        "results/{dataset}/benchmarks/{replica}baselines/pseudolabel_X{k}_by_N1.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: THREADS["pseudolabel"]
    resources:
        mem_mb=4000,
        runtime=30,
        model_jobs=1,  # one model (on the GPU where there is one): profiles/default runs one at a time
    shell:
        "g2a pseudolabel --config {params.config} --checkpoint {input.checkpoint} --frames {input.frames} "
        "--height {params.height} --out {output} --threads {threads} --no-progress > {log} 2>&1"


rule train_baseline:
    """One comparison model trained from scratch on its method's data (no progressive chain)."""
    input:
        frames=lambda wc: sorted({str(s) for s, _ in baselines_of(wc).sources(wc.method)[0]}
                                 | {str(s) for s in baselines_of(wc).sources(wc.method)[1]}),
        shards=lambda wc: [str(shard) for _, shard in baselines_of(wc).sources(wc.method)[0] if shard],
        producers=lambda wc: sorted({str(ckpt) for _, ckpt in baselines_of(wc).producers(wc.method)}),
        weights=weights_file,
    output:
        checkpoint="results/{dataset}/{replica}baselines/{upto}{method}.pt",
        curve="results/{dataset}/{replica}baselines/{upto}{method}.curve.csv",
    wildcard_constraints:
        method="pseudo_labeling|classmix|oracle",
    params:
        config=CONFIG_FILE,
        hyperparameters=lambda wc: training_params(baseline_settings_dict(config, wc.method, replica_chain(wc).seed),
                                                   config.get("model", {})),
        # a derived param (a function of `input`): not compared for reruns, `hyperparameters` is (chain.smk)
        settings_json=lambda wc, input: json.dumps(baseline_settings_dict(config, wc.method, replica_chain(wc).seed)),
        launcher=lambda wc: train_launcher(baseline_settings_dict(config, wc.method, replica_chain(wc).seed)),
        labelled=lambda wc: " ".join(f"--labelled {s}" + (f"={x}" if x else "")
                                     for s, x in baselines_of(wc).sources(wc.method)[0]),
        unlabelled=lambda wc: " ".join(f"--unlabelled {s}" for s in baselines_of(wc).sources(wc.method)[1]),
        producers=lambda wc: producer_args(baselines_of(wc).producers(wc.method)),
        state=lambda wc: baselines_of(wc).state(wc.method),
        code=source_hash("train"),
    log:
        "results/{dataset}/logs/{replica}baselines/{upto}train_{method}.log",
    benchmark:
        "results/{dataset}/benchmarks/{replica}baselines/{upto}train_{method}.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: THREADS["train"]
    resources:
        mem_mb=8000,
        runtime=240,
        model_jobs=1,  # one model (on the GPU where there is one): profiles/default runs one at a time
    shell:
        "{params.launcher} train --config {params.config} --stage {wildcards.method} {params.labelled} {params.producers} "
        "{params.unlabelled} "
        "--settings '{params.settings_json}' --out {output.checkpoint} --curve {output.curve} "
        "--state {params.state} --threads {threads} > {log} 2>&1"


rule eval_baseline:
    """Evaluate a baseline on every evaluation height and the test sequence."""
    input:
        checkpoint=lambda wc: baselines_of(wc).checkpoint(wc.method),
        frames=lambda wc: [str(store) for _, _, store in replica_chain(wc).eval_targets()],
    output:
        "results/{dataset}/{replica}{bdir}eval_{method}.csv",
    wildcard_constraints:
        method="ground_only|pseudo_labeling|classmix|oracle",
    params:
        config=CONFIG_FILE,
        targets=lambda wc: " ".join(f"--target {s}:{h}:{p}" for s, h, p in replica_chain(wc).eval_targets()),
        options=config.get("eval", {}),
        code=source_hash("eval"),
    log:
        "results/{dataset}/logs/{replica}{bdir}eval_{method}.log",
    benchmark:
        "results/{dataset}/benchmarks/{replica}{bdir}eval_{method}.tsv"
    conda:
        "../envs/g2a.yaml"
    threads: THREADS["eval"]
    resources:
        mem_mb=4000,
        runtime=30,
        model_jobs=1,  # one model (on the GPU where there is one): profiles/default runs one at a time
    shell:
        "g2a eval --config {params.config} --checkpoint {input.checkpoint} {params.targets} --model-name {wildcards.method} "
        "--out {output} --threads {threads} --no-progress > {log} 2>&1"
