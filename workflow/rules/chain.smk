# The progressive chain (Algorithm 1): for each height i, pseudolabel_i -> train_i -> eval_i.
# Stage 1 is Ground-only N_1 (height 1's ground truth, no MixView).


def train_hyperparameters(wildcards, i):
    """One dict param: Snakemake compares it as a whole, so swapped values are noticed."""
    return {"train": stage_settings_dict(config, i), "model": config.get("model", {})}


def warm_start(i):
    """Stage i starts from N_{i-1}'s weights (train.init: warm)."""
    return i >= 2 and stage_settings_dict(config, i).get("init", "scratch") == "warm"


def labelled_args(wildcards, input, i):
    c = chain_of(wildcards)
    return " ".join(f"--labelled {store}" + (f"={shard}" if shard else "") for store, shard in c.psi(i))


for _i in range(1, MAX_STAGES + 1):
    if _i >= 2:

        rule:
            name:
                f"pseudolabel_{_i}"
            input:
                checkpoint=f"results/{{dataset}}/{MAIN_CHAIN}/N{_i - 1}.pt",
                frames=lambda wc, i=_i: chain_of(wc).train_frames(i),
                refresh_frames=lambda wc, i=_i: [chain_of(wc).train_frames(i - 1)] if i - 1 >= 2 else [],
            output:
                nearest=f"results/{{dataset}}/{MAIN_CHAIN}/shards/X{_i}_by_N{_i - 1}.h5",
                refresh=[f"results/{{dataset}}/{MAIN_CHAIN}/shards/X{_i - 1}_by_N{_i - 1}.h5"] if _i - 1 >= 2 else [],
            params:
                height=lambda wc, i=_i: chain_of(wc).height(i).height,
                refresh_height=lambda wc, i=_i: chain_of(wc).height(i - 1).height,
                options=config.get("pseudolabel", {}),
                code=source_hash("pseudolabel"),
            log:
                f"results/{{dataset}}/logs/{MAIN_CHAIN}/pseudolabel_{_i}.log",
            benchmark:
                f"results/{{dataset}}/benchmarks/{MAIN_CHAIN}/pseudolabel_{_i}.tsv"
            threads: THREADS["pseudolabel"]
            resources:
                mem_mb=4000,
                runtime=30,
            run:
                shell(
                    "g2a pseudolabel {CONFIG_ARG} --checkpoint {input.checkpoint} --frames {input.frames} "
                    "--height {params.height} --out {output.nearest} --threads {threads} --no-progress > {log} 2>&1"
                )
                if output.refresh:
                    shell(
                        "g2a pseudolabel {CONFIG_ARG} --checkpoint {input.checkpoint} --frames {input.refresh_frames} "
                        "--height {params.refresh_height} --out {output.refresh} --threads {threads} "
                        "--no-progress >> {log} 2>&1"
                    )

    rule:
        name:
            f"train_{_i}"
        input:
            frames=lambda wc, i=_i: sorted({str(store) for store, _ in chain_of(wc).psi(i)}),
            shards=lambda wc, i=_i: [str(shard) for _, shard in chain_of(wc).psi(i) if shard],
            init=lambda wc, i=_i: [str(chain_of(wc).checkpoint(i - 1))] if warm_start(i) else [],
        output:
            checkpoint=f"results/{{dataset}}/{MAIN_CHAIN}/N{_i}.pt",
            curve=f"results/{{dataset}}/{MAIN_CHAIN}/N{_i}.curve.csv",
        params:
            stage=f"N{_i}",
            hyperparameters=lambda wc, i=_i: train_hyperparameters(wc, i),
            settings_json=lambda wc, i=_i: json.dumps(stage_settings_dict(config, i)),
            labelled=lambda wc, input, i=_i: labelled_args(wc, input, i),
            unlabelled=lambda wc, i=_i: f"--unlabelled {chain_of(wc).train_frames(i)}" if i >= 2 else "",
            init=lambda wc, input: f"--init {input.init}" if input.init else "",
            state=lambda wc, i=_i: chain_of(wc).state(i),
            code=source_hash("train"),
        log:
            f"results/{{dataset}}/logs/{MAIN_CHAIN}/train_{_i}.log",
        benchmark:
            f"results/{{dataset}}/benchmarks/{MAIN_CHAIN}/train_{_i}.tsv"
        threads: THREADS["train"]
        resources:
            mem_mb=8000,
            runtime=120,
        shell:
            "g2a train {CONFIG_ARG} --stage {params.stage} {params.labelled} {params.unlabelled} {params.init} --settings '{params.settings_json}' "
            "--out {output.checkpoint} --curve {output.curve} --state {params.state} --threads {threads} "
            "> {log} 2>&1"

    rule:
        name:
            f"eval_{_i}"
        input:
            checkpoint=f"results/{{dataset}}/{MAIN_CHAIN}/N{_i}.pt",
            frames=lambda wc: [str(store) for _, _, store in chain_of(wc).eval_targets()],
        output:
            f"results/{{dataset}}/eval_N{_i}.csv",
        params:
            model_name=f"N{_i}",
            targets=lambda wc: " ".join(f"--target {s}:{h}:{p}" for s, h, p in chain_of(wc).eval_targets()),
            options=config.get("eval", {}),
            code=source_hash("eval"),
        log:
            f"results/{{dataset}}/logs/{MAIN_CHAIN}/eval_{_i}.log",
        benchmark:
            f"results/{{dataset}}/benchmarks/{MAIN_CHAIN}/eval_{_i}.tsv"
        threads: THREADS["eval"]
        resources:
            mem_mb=4000,
            runtime=30,
        shell:
            "g2a eval {CONFIG_ARG} --checkpoint {input.checkpoint} {params.targets} --model-name {params.model_name} "
            "--out {output} --threads {threads} --no-progress > {log} 2>&1"
