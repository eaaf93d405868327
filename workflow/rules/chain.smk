# The progressive chain (Algorithm 1): for each height i, pseudolabel_i -> train_i -> eval_i.
# Stage 1 is Ground-only N_1 (height 1's ground truth, no MixView), shared by every chain of a seed.
# {chain} is "ours" (the method), "ablations/<v>" (config `ablations:`), "variants/<v>" (config `variants:`),
# optionally followed by a seed folder seeds/<s> (alone: the method with train seed s). The main chain's
# evals are results/{dataset}/eval_N{i}.csv, any other chain's results/{dataset}/<chain>/eval_N{i}.csv.


for _i in range(1, MAX_STAGES + 1):
    if _i >= 2:

        rule:
            name:
                f"pseudolabel_{_i}"
            input:
                checkpoint=lambda wc, i=_i: chain_of(wc).checkpoint(i - 1),
                frames=lambda wc, i=_i: chain_of(wc).train_frames(i),
                refresh_frames=lambda wc, i=_i: [chain_of(wc).train_frames(i - 1)] if i - 1 >= 2 else [],
            output:
                nearest=f"results/{{dataset}}/{{chain}}/shards/X{_i}_by_N{_i - 1}.h5",
                refresh=[f"results/{{dataset}}/{{chain}}/shards/X{_i - 1}_by_N{_i - 1}.h5"] if _i - 1 >= 2 else [],
            params:
                config=CONFIG_FILE,
                height=lambda wc, i=_i: chain_of(wc).height(i).height,
                # the shell text is formatted when the job runs: bind the per-height parts here, not in it
                refresh=lambda wc, input, output, i=_i: (
                    f"--frames {input.refresh_frames} --height {chain_of(wc).height(i - 1).height} "
                    f"--out {output.refresh}" if output.refresh else ""
                ),
                options=lambda wc: chain_of(wc).pseudolabel_options(config),
                options_args=lambda wc: pseudolabel_args(chain_of(wc).pseudolabel_options(config)),
                code=source_hash("pseudolabel"),
            log:
                f"results/{{dataset}}/logs/{{chain}}/pseudolabel_{_i}.log",
            benchmark:
                f"results/{{dataset}}/benchmarks/{{chain}}/pseudolabel_{_i}.tsv"
            conda:
                "../envs/g2a.yaml"
            threads: THREADS["pseudolabel"]
            resources:
                mem_mb=4000,
                runtime=30,
                model_jobs=1,  # one model (on the GPU where there is one): profiles/default runs one at a time
            shell:
                "g2a pseudolabel --config {params.config} --checkpoint {input.checkpoint} "
                "--frames {input.frames} --height {params.height} --out {output.nearest} {params.refresh} "
                "{params.options_args} --threads {threads} --no-progress > {log} 2>&1"

    rule:
        name:
            f"train_{_i}"
        input:
            frames=lambda wc, i=_i: [str(store) for store in chain_of(wc).stores_read(i)],
            shards=lambda wc, i=_i: [str(shard) for _, shard in chain_of(wc).psi(i) if shard],
            init=lambda wc, i=_i: [str(chain_of(wc).checkpoint(i - 1))] if warm_start(wc, i) else [],
            producers=lambda wc, i=_i: sorted({str(ckpt) for _, ckpt in chain_of(wc).producers(i)}),
            weights=weights_file,
        output:
            checkpoint=f"results/{{dataset}}/{{chain}}/N{_i}.pt",
            curve=f"results/{{dataset}}/{{chain}}/N{_i}.curve.csv",
        params:
            config=CONFIG_FILE,
            stage=f"N{_i}",
            hyperparameters=lambda wc, i=_i: train_hyperparameters(wc, i),
            # every setting the job reads, `checkpoint_every` too; a function of `input` is a derived param,
            # which Snakemake does not compare for reruns: `hyperparameters` (what decides the weights) is
            settings_json=lambda wc, input, i=_i: json.dumps(chain_of(wc).settings(config, i)),
            # `g2a`, or torchrun with train.processes processes (DDP): bound here, not in the shell text
            launcher=lambda wc, i=_i: train_launcher(chain_of(wc).settings(config, i)),
            labelled=lambda wc, input, i=_i: labelled_args(wc, input, i),
            unlabelled=lambda wc, i=_i: " ".join(f"--unlabelled {store}" for store in chain_of(wc).unlabelled(i)),
            producers=lambda wc, i=_i: producer_args(chain_of(wc).producers(i)),
            init=lambda wc, input: f"--init {input.init}" if input.init else "",
            state=lambda wc, i=_i: chain_of(wc).state(i),
            code=source_hash("train"),
        log:
            f"results/{{dataset}}/logs/{{chain}}/train_{_i}.log",
        benchmark:
            f"results/{{dataset}}/benchmarks/{{chain}}/train_{_i}.tsv"
        conda:
            "../envs/g2a.yaml"
        threads: THREADS["train"]
        resources:
            mem_mb=8000,
            runtime=120,
            model_jobs=1,  # one model (on the GPU where there is one): profiles/default runs one at a time
        shell:
            "{params.launcher} train --config {params.config} --stage {params.stage} {params.labelled} {params.producers} "
            "{params.unlabelled} {params.init} --settings '{params.settings_json}' "
            "--out {output.checkpoint} --curve {output.curve} --state {params.state} --threads {threads} "
            "> {log} 2>&1"

    rule:
        name:
            f"eval_{_i}"
        input:
            checkpoint=lambda wc, i=_i: chain_of(wc).checkpoint(i),
            frames=lambda wc: [str(store) for _, _, store in chain_of(wc).eval_targets()],
        output:
            f"results/{{dataset}}/{{eval_dir}}eval_N{_i}.csv",
        params:
            config=CONFIG_FILE,
            model_name=f"N{_i}",
            targets=lambda wc: " ".join(f"--target {s}:{h}:{p}" for s, h, p in chain_of(wc).eval_targets()),
            options=config.get("eval", {}),
            code=source_hash("eval"),
        log:
            f"results/{{dataset}}/logs/{{eval_dir}}eval_{_i}.log",
        benchmark:
            f"results/{{dataset}}/benchmarks/{{eval_dir}}eval_{_i}.tsv"
        conda:
            "../envs/g2a.yaml"
        threads: THREADS["eval"]
        resources:
            mem_mb=4000,
            runtime=30,
            model_jobs=1,  # one model (on the GPU where there is one): profiles/default runs one at a time
        shell:
            "g2a eval --config {params.config} --checkpoint {input.checkpoint} {params.targets} --model-name {params.model_name} "
            "--out {output} --threads {threads} --no-progress > {log} 2>&1"


rule no_such_stage:
    """Never runs: its input function stops the workflow with a clear error before any job starts."""
    input:
        no_such_stage,
    output:
        "results/{dataset}/{eval_dir}eval_N{stage}.csv",
    wildcard_constraints:
        stage=stage_numbers_without_rules(MAX_STAGES),
    log:
        "results/{dataset}/logs/{eval_dir}eval_N{stage}.log",
    conda:
        "../envs/g2a.yaml"
    localrule: True
    shell:
        "exit 1"
