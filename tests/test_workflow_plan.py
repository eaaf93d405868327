"""Which files each stage reads and writes (g2a.workflow), without Snakemake."""

from __future__ import annotations

import ast
import re
from pathlib import Path
from typing import Any

import pytest
from fixtures import fixture_config

from g2a.config import dataset_spec, default_threads, schema_default
from g2a.errors import ConfigError, DataError
from g2a.workflow import (
    Baselines,
    Chain,
    baseline_settings_dict,
    expand_stage_patterns,
    freeze_config,
    pseudolabel_args,
    stage_numbers_without_rules,
    stage_settings_dict,
    train_launcher,
)

R = Path("results/fixture")


@pytest.fixture
def chain(tmp_path: Path) -> Chain:
    config = fixture_config(tmp_path, "airsim", heights=(1, 2, 3, 4))
    return Chain(dataset_spec(config, "fixture"), Path("results"))


def test_psi_is_ground_truth_plus_refreshed_plus_nearest_neighbour_labels(chain: Chain) -> None:
    assert chain.psi(1) == [(R / "frames/car00.h5", None)]
    assert chain.psi(2) == [(R / "frames/car00.h5", None), (R / "frames/uav02.h5", R / "ours/shards/X2_by_N1.h5")]
    assert chain.psi(4) == [
        (R / "frames/car00.h5", None),
        (R / "frames/uav02.h5", R / "ours/shards/X2_by_N2.h5"),  # refreshed by N_2 after stage 2
        (R / "frames/uav03.h5", R / "ours/shards/X3_by_N3.h5"),  # refreshed by N_3 after stage 3
        (R / "frames/uav04.h5", R / "ours/shards/X4_by_N3.h5"),  # nearest neighbour: N_3 labels height 4
    ]
    # U_i is Ψ_i's own height here, so train_i's inputs are Ψ_i's stores (finished runs keep their inputs)
    assert chain.stores_read(4) == sorted({store for store, _ in chain.psi(4)}) and chain.stores_read(1) == [
        R / "frames/car00.h5"]


def test_pseudolabel_stage_writes_the_nearest_and_the_refreshed_shard(chain: Chain) -> None:
    assert chain.pseudolabel_outputs(2) == {"nearest": R / "ours/shards/X2_by_N1.h5"}
    assert chain.pseudolabel_outputs(4) == {"nearest": R / "ours/shards/X4_by_N3.h5",
                                            "refresh": R / "ours/shards/X3_by_N3.h5"}
    produced = {p for i in range(2, 5) for p in chain.pseudolabel_outputs(i).values()}
    needed = {shard for i in range(1, 5) for _, shard in chain.psi(i) if shard}
    assert needed <= produced, "every shard a stage reads is made by some pseudolabel stage"


def test_eval_covers_every_flight_height_and_the_test_sequence(chain: Chain) -> None:
    targets = chain.eval_targets()
    assert [t[0] for t in targets] == ["uav02", "uav03", "uav04", "uav_test2"]
    assert chain.eval_csv(4) == R / "eval_N4.csv"


def test_no_stage_beyond_the_heights(chain: Chain) -> None:
    with pytest.raises(ConfigError, match="has 4 heights in chain .ours., so there is no stage N5"):
        chain.psi(5)


def test_baselines_train_on_their_methods_data(chain: Chain) -> None:
    baselines = Baselines(chain)
    labelled, unlabelled = baselines.sources("pseudo_labeling")
    assert labelled[1:] == [(R / f"frames/uav0{k}.h5", R / f"baselines/shards/X{k}_by_N1.h5") for k in (2, 3, 4)]
    assert unlabelled == []
    labelled, unlabelled = baselines.sources("classmix")
    assert labelled == [(R / "frames/car00.h5", None)] and len(unlabelled) == 3
    labelled, _ = baselines.sources("oracle")
    assert all(shard is None for _, shard in labelled) and len(labelled) == 4
    assert baselines.checkpoint("ground_only") == chain.checkpoint(1)
    short = Baselines.of_dirs(chain.spec, Path("results"), {}, "", "upto3/")
    assert short.checkpoint("classmix") == R / "baselines/upto3/classmix.pt" and short.length == 3
    for upto in ("upto1/", "upto4/"):  # all 4 heights are baselines/ itself: upto4/ would share its files
        with pytest.raises(ConfigError, match="use upto2 … upto3"):
            Baselines.of_dirs(chain.spec, Path("results"), {}, "", upto)


def test_oracle_needs_labelled_flight_frames(tmp_path: Path) -> None:
    config = fixture_config(tmp_path, "airs", heights=(1, 2, 3))
    baselines = Baselines(Chain(dataset_spec(config, "fixture"), Path("results")))
    with pytest.raises(ConfigError, match="no Oracle"):
        baselines.sources("oracle")


def test_stage_settings_merge_and_ground_only_is_supervised() -> None:
    config = {"train": {"iterations": 10, "unlabelled_loss": "mixview", "init": "warm"},
              "stages": {"3": {"iterations": 99}},
              "baselines": {"train": {"iterations": 50}, "oracle": {"lr": 0.02}}}
    assert stage_settings_dict(config, 3)["iterations"] == 99
    assert stage_settings_dict(config, 2)["iterations"] == 10
    first = stage_settings_dict(config, 1)
    assert first["unlabelled_loss"] == "none" and first["init"] == "scratch"
    oracle = baseline_settings_dict(config, "oracle")
    assert oracle == {"iterations": 50, "unlabelled_loss": "none", "init": "scratch", "lr": 0.02}
    assert baseline_settings_dict(config, "classmix")["unlabelled_loss"] == "classmix"


def _ablation(tmp_path: Path, heights: tuple[int, ...], **entry: object) -> Chain:
    config = fixture_config(tmp_path, "airsim", heights=heights)
    config["ablations"] = {"variant": entry}
    return Chain.from_config(dataset_spec(config, "fixture"), Path("results"), config, "ablations/variant")


def test_interval_chain_samples_every_kth_height_and_shares_ground_only(tmp_path: Path) -> None:
    chain = _ablation(tmp_path, tuple(range(1, 11)), interval=3)
    assert [h.height for h in chain.heights] == [1, 4, 7, 10]  # the paper's Table 7, 3 m
    assert chain.checkpoint(1) == R / "ours/N1.pt"
    assert chain.psi(2)[1] == (R / "frames/uav04.h5", R / "ablations/variant/shards/X2_by_N1.h5")
    assert len(chain.eval_targets()) == 10, "evaluated on every flight height and the test sequence"
    assert chain.eval_csv(4) == R / "ablations/variant/eval_N4.csv"


def test_without_nearest_neighbour_psi_stops_below_the_current_height(tmp_path: Path) -> None:
    chain = _ablation(tmp_path, (1, 2, 3, 4), nearest_neighbour=False)
    assert chain.psi(2) == [(R / "frames/car00.h5", None)]
    assert chain.psi(4)[-1] == (R / "frames/uav03.h5", R / "ablations/variant/shards/X3_by_N3.h5")
    # U_2 is not in Ψ_2, but train_2 still reads it for MixView: its store is an input, so it is made first
    assert chain.stores_read(2) == [R / "frames/car00.h5", R / "frames/uav02.h5"]
    assert chain.unlabelled(2) == [R / "frames/uav02.h5"] and chain.unlabelled(1) == []


def test_ablation_settings_apply_from_stage_two(tmp_path: Path) -> None:
    chain = _ablation(tmp_path, (1, 2, 3), train={"unlabelled_loss": "none", "lr": 0.5})
    config = {"train": {"unlabelled_loss": "mixview", "lr": 0.05}}
    assert chain.settings(config, 2)["unlabelled_loss"] == "none" and chain.settings(config, 3)["lr"] == 0.5
    assert chain.settings(config, 1)["lr"] == 0.05, "N_1 is shared by every chain: no ablation changes it"
    assert chain.settings(config, 1)["unlabelled_loss"] == "none"  # N_1 is supervised anyway
    with pytest.raises(ConfigError, match="no ablation 'nope'"):
        Chain.from_config(chain.spec, Path("results"), {"ablations": {}}, "ablations/nope")


def test_training_jobs_start_under_torchrun_with_several_processes() -> None:
    assert train_launcher({"processes": 1}) == train_launcher({}) == "g2a"
    assert train_launcher({"processes": 4}) == "torchrun --standalone --nproc_per_node=4 -m g2a.cli"


def test_a_job_reads_the_config_its_run_was_planned_with(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Another invocation in the folder (a dry run with other settings) rewrites the effective config; a job
    of the first run, told its snapshot by the Snakefile's shell prefix, still reads the first run's config."""
    import yaml

    from g2a.config import CONFIG_SNAPSHOT_ENV, EFFECTIVE_CONFIG_ENV, load_config

    base = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "config.yaml").read_text())
    other = {**base, "train": {**base["train"], "iterations": 7}}
    effective = tmp_path / "results/.config/effective.yaml"
    first = freeze_config(base, effective)
    second = freeze_config(other, effective)
    assert first[0] == second[0] == effective and first[1] != second[1]
    assert load_config(effective)["train"]["iterations"] == 7  # outside a job: the file as it is now
    assert load_config(first[1])["train"]["iterations"] == base["train"]["iterations"]
    monkeypatch.setenv(EFFECTIVE_CONFIG_ENV, str(effective))
    monkeypatch.setenv(CONFIG_SNAPSHOT_ENV, str(first[1]))
    assert load_config(effective)["train"]["iterations"] == base["train"]["iterations"]  # the planned one
    assert freeze_config(base, effective) == first and first[1].read_text() == effective.read_text()
    first[1].unlink()
    with pytest.raises(ConfigError, match="snapshot .* is gone"):
        load_config(effective)


def test_pseudolabel_jobs_pass_every_option_so_a_chains_override_wins() -> None:
    assert pseudolabel_args({}) == "--confidence none --scales 1.0 --no-hflip"
    assert pseudolabel_args({"confidence": 0.9, "scales": [1, 1.25], "hflip": True}) == (
        "--confidence 0.9 --scales 1.0 1.25 --hflip")


# what every command imports and no computed value depends on: errors, and how outputs are written and recorded
# (io.py's sha256_arrays is a frame store's content hash, so `prepare` hashes io.py; no other kind computes with
# it); and the planning a job's params hold (the config as loaded, the settings and options each rule passes;
# config.dataset_spec's class names come from data/spec.py, which `prepare` hashes: an edit re-prepares the
# stores and so reruns what reads them)
GLUE = {"errors.py", "provenance.py", "io.py", "trace.py", "config.py", "workflow.py"}
# each kind's command module, whose g2a imports (transitively) its RULE_SOURCES must hold, but for what the
# module holds for another kind (evaluate.py scores label shards too); shard_quality's and the tables' modules
# serve several kinds, so their lists are checked by the edits below
ENTRY_MODULES = {"synth": ("commands/synth.py", set()), "prepare": ("commands/prepare.py", set()),
                 "inspect": ("commands/inspect.py", set()), "pseudolabel": ("commands/pseudolabel.py", set()),
                 "train": ("commands/train.py", set()), "eval": ("commands/eval.py", {"data/shard.py"})}


def _run_time_imports(path: Path) -> set[str]:
    """The g2a modules a module imports when it runs (in functions too; not in `if TYPE_CHECKING:` blocks):
    `from g2a.x import y`, `import g2a.x` and `from g2a import x` (x a module) alike."""
    imported: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            return
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "g2a":
            imported.add(node.module)
            imported.update(f"{node.module}.{alias.name}" for alias in node.names)  # kept where a module
        elif isinstance(node, ast.Import):
            imported.update(alias.name for alias in node.names if alias.name.split(".")[0] == "g2a")
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text()))
    return imported


def imported_sources(package: Path, module: str) -> set[str]:
    """`module` and every g2a module it imports, in turn, as paths under g2a/ (`_run_time_imports`)."""
    found, todo = set(), [module]
    while todo:
        current = todo.pop()
        if current in found or current in GLUE:
            continue
        found.add(current)
        for name in _run_time_imports(package / current):
            path = name.removeprefix("g2a").lstrip(".").replace(".", "/")
            if not path:
                continue
            if (package / path).is_dir():
                todo.append(f"{path}/__init__.py")
            elif (package / f"{path}.py").is_file():
                todo.append(f"{path}.py")
    return found


def _files(path: Path) -> list[Path]:
    return sorted(path.rglob("*.py")) if path.is_dir() else [path]


def test_each_rule_kind_hashes_the_sources_it_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Editing a table's code reruns the tables, not the training; editing training reruns no table."""
    import shutil

    import g2a.provenance as provenance

    for kind, entries in provenance.RULE_SOURCES.items():
        missing = [entry for entry in entries if not (provenance._PACKAGE_DIR / entry).exists()]
        assert not missing, f"RULE_SOURCES[{kind!r}] names sources that are not in g2a/: {missing}"
    for kind, (module, elsewhere) in ENTRY_MODULES.items():
        listed = {str(file.relative_to(provenance._PACKAGE_DIR))
                  for entry in provenance.RULE_SOURCES[kind] for file in _files(provenance._PACKAGE_DIR / entry)}
        unhashed = imported_sources(provenance._PACKAGE_DIR, module) - listed - elsewhere
        assert not unhashed, f"RULE_SOURCES[{kind!r}] lacks {sorted(unhashed)}, which {module} imports"
    copy = tmp_path / "g2a"
    shutil.copytree(provenance._PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(provenance, "_PACKAGE_DIR", copy)
    before = {kind: provenance.source_hash(kind) for kind in provenance.RULE_SOURCES}
    for edited, changed in (("claims.py", {"tables"}), ("train/schedule.py", {"train"}),
                            ("data/store.py", {"prepare", "pseudolabel", "train", "eval", "shard_quality"}),
                            ("data/inspect.py", {"inspect"}), ("data/images.py", {"prepare", "inspect"}),
                            ("train/settings.py", {"pseudolabel", "train", "eval"}),
                            ("commands/train.py", {"train"}), ("commands/runtime.py", {"pseudolabel", "train", "eval"}),
                            ("commands/common.py", {"synth", "prepare", "inspect", "shard_quality"}),
                            ("io.py", {"prepare"}), ("commands/tools.py", set())):
        with open(copy / edited, "a") as handle:
            handle.write("\n# edited\n")
        after = {kind: provenance.source_hash(kind) for kind in provenance.RULE_SOURCES}
        assert {kind for kind in after if after[kind] != before[kind]} == changed, edited
        before = after


def test_outputs_record_the_sources_as_the_command_started(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """An output written at a job's end records the source hash of its kind read at the command's start (an edit
    meanwhile is not what ran), and that hash tells one uncommitted edit from another, which '-dirty' cannot."""
    import shutil

    import g2a.provenance as provenance

    provenance.git_commit()  # cached from the real checkout: the copy below is no git repository
    copy = tmp_path / "g2a"
    shutil.copytree(provenance._PACKAGE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(provenance, "_PACKAGE_DIR", copy)
    provenance.recorded_source_hash.cache_clear()
    try:
        provenance.freeze_code_identity()
        started = provenance.provenance_attrs(kind="eval", config={}, inputs={})["code_sha256"]
        assert started == provenance.source_hash("eval")
        with open(copy / "metrics.py", "a") as handle:
            handle.write("\n# edited while the job ran\n")
        assert provenance.source_hash("eval") != started
        assert provenance.provenance_attrs(kind="eval", config={}, inputs={})["code_sha256"] == started
        assert "code_sha256" not in provenance.provenance_attrs(kind="other", config={}, inputs={})
        figure = provenance.table_provenance({}, [], sources=("tables", "eval"))["code_sha256"]
        assert figure != provenance.table_provenance({}, [])["code_sha256"]  # a prediction's code too
    finally:
        provenance.recorded_source_hash.cache_clear()


# the sources each g2a command's outputs depend on (g2a.provenance.RULE_SOURCES kinds), by the command's words
COMMAND_SOURCES = [("g2a synth", {"synth"}), ("g2a prepare", {"prepare"}), ("g2a inspect", {"inspect"}),
                   ("g2a pseudolabel", {"pseudolabel"}), ("{params.launcher} train", {"train"}),
                   ("g2a eval-shards", {"shard_quality"}), ("g2a eval ", {"eval"}),
                   ("g2a paper qualitative", {"eval", "tables"}), ("g2a paper ", {"tables"}), ("g2a plot", {"tables"})]


def test_every_rule_that_runs_g2a_hashes_the_sources_of_its_command() -> None:
    """A rule without `source_hash(<its kind>)` would keep its outputs when the code that made them changes (a
    training rule hashing the eval sources would keep stale checkpoints)."""
    rules = Path(__file__).resolve().parents[1] / "workflow" / "rules"
    checked = 0
    for path in sorted(rules.glob("*.smk")):
        for block in re.split(r"\n\s*rule\b", path.read_text())[1:]:
            name = re.search(r"[:\s]+(?:name:\s*)?f?\"?(\w+)", block).group(1)
            shell = block.split("shell:", 1)[-1]
            if shell.strip() == '"exit 1"':  # no_such_stage: its input function stops the workflow first
                continue
            kinds = next((kinds for words, kinds in COMMAND_SOURCES if words in shell), None)
            assert kinds is not None, f"{path.name}: what does {name} run?"
            hashed = set(re.findall(r'source_hash\("(\w+)"\)', block.split("shell:", 1)[0]))
            assert hashed == kinds, f"{path.name}: rule {name} hashes {sorted(hashed)}, not {sorted(kinds)}"
            checked += 1
    assert checked == 20  # the chain's three (made once per stage), the baselines' three, data 2, report 2, paper 10


def test_every_figure_a_rule_writes_is_in_the_report_with_a_caption() -> None:
    """`snakemake --report` shows what rules mark with report(...): a PNG left out (the ablations plot once) is
    missing from it. Each PNG output is a report item whose caption file exists."""
    rules = Path(__file__).resolve().parents[1] / "workflow" / "rules"
    figures = 0
    for path in sorted(rules.glob("*.smk")):
        for block in re.split(r"\n\s*rule\b", path.read_text())[1:]:
            # the output: section, to the next line indented as little as its keyword (the next section)
            outputs = re.search(r"\n([ \t]*)output:[ \t]*\n((?:\1[ \t]+\S.*\n|[ \t]*\n)*)", block)
            if outputs is None:
                assert "output:" not in block, f"{path.name}: a rule's output: section is not where this looks"
                continue
            for match in re.finditer(r'(report\(\s*)?"([^"]+\.png)"(?:,\s*caption="([^"]+)")?', outputs.group(2)):
                reported, png, caption = match.groups()
                assert reported and caption, f"{path.name}: {png} is not a report item with a caption"
                assert (rules / caption).resolve().is_file(), f"{path.name}: caption {caption} of {png} is missing"
                figures += 1
    assert figures == 7  # the paper's five, the data montage and the mIoU-against-height plot


def test_every_rule_that_runs_a_model_takes_a_model_job_which_the_local_profile_caps_at_one() -> None:
    """On a GPU workstation a larger --cores would otherwise put several models on the one GPU at once."""
    import yaml

    repo = Path(__file__).resolve().parents[1]
    assert "model_jobs=1" in yaml.safe_load((repo / "profiles" / "default" / "config.yaml").read_text())["resources"]
    models = 0
    for path in sorted((repo / "workflow" / "rules").glob("*.smk")):
        for block in re.split(r"\n\s*rule\b", path.read_text())[1:]:
            shell = block.split("shell:", 1)[-1]
            if re.search(r"(g2a|\{params\.launcher}) (train|pseudolabel|eval|paper qualitative) ", shell):
                models += 1
                assert "model_jobs=1" in block.split("shell:", 1)[0], f"{path.name}: {block[:80]!r}"
    assert models == 7  # train, pseudolabel, eval of the chain and of the baselines; the prediction figure


def test_a_frame_stores_param_holds_only_what_the_store_is_made_from(tmp_path: Path) -> None:
    """A palette colour or another height's list reruns no prepare job; the resolution does, and so does a file
    the list names edited in place (synth.workers, which reruns no synth job either, in the synthetic data's
    param test below)."""
    import os

    from fixtures import make_airsim_fixture

    from g2a.workflow import prepare_params

    make_airsim_fixture(tmp_path / "data", heights=(1, 2, 3, 4), frames=2, size=(12, 20))
    config = fixture_config(tmp_path / "data", "airsim", heights=(1, 2, 3, 4))
    entry = config["datasets"]["fixture"]
    before = prepare_params(dataset_spec(config, "fixture"), "uav02")
    assert before["list"]["name"] == "uav02" and before["resolution"] == list(entry["resolution"])
    assert "root" not in before and before["files"]
    recoloured = {**entry, "palette": [[c, c, c] for c in range(len(entry["classes"]))],
                  "heights": entry["heights"][:3]}
    assert prepare_params(dataset_spec({"datasets": {"fixture": recoloured}}, "fixture"), "uav02") == before
    resized = {**entry, "resolution": [16, 24]}
    assert prepare_params(dataset_spec({"datasets": {"fixture": resized}}, "fixture"), "uav02") != before
    label = tmp_path / "data/uav02/semantic/000001.png"
    os.utime(label, ns=(label.stat().st_atime_ns, label.stat().st_mtime_ns + 1))  # rewritten in place
    edited = prepare_params(dataset_spec(config, "fixture"), "uav02")
    assert edited["files"] != before["files"] and {**edited, "files": before["files"]} == before
    (tmp_path / "data/uav03/images/000000.png").unlink()
    with pytest.raises(DataError, match=r"row 1: image file 'uav03/images/000000.png' not found"):
        prepare_params(dataset_spec(config, "fixture"), "uav03")
    with pytest.raises(ConfigError, match="no frame list 'uav09'"):
        prepare_params(dataset_spec(config, "fixture"), "uav09")
    from g2a.config import load_config

    repo_config = load_config(Path(__file__).resolve().parents[1] / "config/config.yaml")
    generated = prepare_params(dataset_spec(repo_config, "synth"), "uav02")
    assert generated["root"].endswith("data/synth") and "files" not in generated  # rerun with synth.json


def test_the_synthetic_datas_param_holds_its_options_and_every_sequence_it_renders(tmp_path: Path) -> None:
    """synth.workers writes the same bytes (no rerun); a seed, or a height added, moved or renamed, does rerun."""
    from g2a.workflow import synth_params

    config = fixture_config(tmp_path, "airsim", heights=(1, 2, 3, 4))
    entry = {**config["datasets"]["fixture"], "synth": {"seed": 1, "workers": 4}}

    def params(**changes: Any) -> dict[str, Any]:
        return synth_params(dataset_spec({"datasets": {"fixture": {**entry, **changes}}}, "fixture"))

    before = params()
    assert before["options"] == {"seed": 1} and len(before["sequences"]) == 4 and before["test"]
    assert params(synth={"seed": 1, "workers": 1}) == before
    assert params(palette=[[c, c, c] for c in range(len(entry["classes"]))]) == before
    moved = [dict(h) for h in entry["heights"]]
    moved[2]["height"] = 3.5
    renamed = [dict(h) for h in entry["heights"]]
    renamed[1]["sequence"] = "uav02b"
    for changed in (params(synth={"seed": 2}), params(heights=entry["heights"][:3]), params(heights=moved),
                    params(heights=renamed), params(test=None)):
        assert changed != before


def test_a_prepare_job_reads_its_own_frame_lists_csv(tmp_path: Path) -> None:
    """Your own data: the list's CSV is the job's input (an edit re-prepares the store); a missing CSV is an
    error naming it (left out of the inputs, it would rerun `prepare`: test_faults)."""
    from fixtures import make_airsim_fixture

    from g2a.workflow import frame_list_csvs

    root = make_airsim_fixture(tmp_path / "airsim", heights=(1, 2, 3), frames=2, size=(12, 20), public=True)
    config = fixture_config(root, "airsim", heights=(1, 2, 3))
    spec = dataset_spec(config, "fixture")
    (one,) = frame_list_csvs(spec, "uav02")
    assert one.is_file() and one.name == "uav02.csv"
    assert len(frame_list_csvs(spec)) == len(spec.frame_lists())
    assert frame_list_csvs(spec, "uav_test2") == [root / "uav_test2.csv"], "the test list where prepare reads it"
    one.unlink()
    with pytest.raises(DataError, match=rf"{one}: frame list 'uav02' of data set 'fixture' not found.*are kept"):
        frame_list_csvs(spec, "uav02")
    with pytest.raises(DataError, match=r"not found \(and 1 more of its lists\)"):
        (root / "uav03.csv").unlink()
        frame_list_csvs(spec)


def test_a_training_jobs_param_holds_only_what_decides_its_weights() -> None:
    """N_1 and the supervised baselines read no MixView or ClassMix setting: changing one retrains nothing."""
    from g2a.workflow import training_params

    base = {"iterations": 10, "unlabelled_loss": "none", "lr": 0.05}
    supervised = training_params(base, {})
    for unused in ({"ema_decay": 0.9}, {"mixview_teacher": "ema"}, {"batch_unlabelled": 2}, {"confidence": 0.5},
                   {"checkpoint_every": 7}):
        assert training_params({**base, **unused}, {}) == supervised, unused
    assert training_params({**base, "lr": 0.01}, {}) != supervised
    assert training_params(base, {"encoder": "x"}) != supervised
    assert training_params(base, {"decoder_channels": 256, "weights_file": None}) == supervised  # the defaults
    assert training_params(base, {"decoder_channels": 128}) != supervised
    mixview = {**base, "unlabelled_loss": "mixview"}
    assert training_params({**mixview, "ema_decay": 0.9}, {}) == training_params(mixview, {})  # online teacher
    assert training_params({**mixview, "mixview_teacher": "ema", "ema_decay": 0.9}, {}) != \
        training_params({**mixview, "mixview_teacher": "ema"}, {})
    classmix = {**base, "unlabelled_loss": "classmix"}
    assert training_params({**classmix, "confidence": 0.5}, {}) != training_params(classmix, {})


def test_a_stage_pattern_gives_every_stage_rule_its_entry_unless_the_rule_has_its_own() -> None:
    overrides = {"train_*": {"gpu": 1}, "train_2": {"gpu": 2}, "pseudolabel_*": 4, "train_baseline": 8}
    expanded = expand_stage_patterns(overrides, 12, "set-resources")
    assert sorted(rule for rule in expanded if rule.startswith("train_") and rule[6:].isdigit()) == sorted(
        f"train_{i}" for i in range(1, 13)
    )
    assert expanded["train_12"] == {"gpu": 1} and expanded["train_2"] == {"gpu": 2}
    assert [rule for rule in expanded if rule.startswith("pseudolabel_") and rule[12:].isdigit()] == [
        f"pseudolabel_{i}" for i in range(2, 13)  # stage 1 has no pseudo-labelling
    ]
    assert expanded["train_baseline"] == 8 and "eval_1" not in expanded and "train_13" not in expanded
    assert overrides == {"train_*": {"gpu": 1}, "train_2": {"gpu": 2}, "pseudolabel_*": 4, "train_baseline": 8}


def test_a_rules_own_resources_go_over_its_patterns_key_by_key() -> None:
    """As the workflow expands a profile's set-resources: key by key, in Snakemake's parsed Resources type."""
    from snakemake.resources import Resources

    def values(resources: Resources) -> dict:
        return {key: resource.value for key, resource in resources.items()}

    overrides = {"train_*": Resources.from_mapping({"gpu": 1, "mem_mb": 16000, "runtime": 120}),
                 "train_1": Resources.from_mapping({"runtime": 300})}
    expanded = expand_stage_patterns(overrides, 3, "set-resources", by_key=True)
    assert isinstance(expanded["train_1"], Resources)
    assert values(expanded["train_1"]) == {"gpu": 1, "mem_mb": 16000, "runtime": 300}
    assert values(expanded["train_3"]) == {"gpu": 1, "mem_mb": 16000, "runtime": 120}
    again = expand_stage_patterns(expanded, 3, "set-resources", by_key=True)
    assert {rule: values(v) for rule, v in again.items()} == {rule: values(v) for rule, v in expanded.items()}
    assert expand_stage_patterns({"train_*": 8, "train_1": 2}, 3, "set-threads")["train_1"] == 2


@pytest.mark.parametrize("key", ["train*", "baseline_*", "*"])
def test_a_pattern_that_names_no_stage_rules_is_refused_with_the_option(key: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(f"set-threads: '{key}' names no rules") + r".*use .*train_\*"):
        expand_stage_patterns({key: 8}, 4, "set-threads")


@pytest.mark.parametrize("stages", [1, 4, 9, 10, 19, 99, 100, 123])
def test_stage_numbers_without_rules_are_exactly_those_no_stage_rule_has(stages: int) -> None:
    pattern = re.compile(stage_numbers_without_rules(stages))
    for number in range(1500):
        assert bool(pattern.fullmatch(str(number))) == (number == 0 or number > stages), number
    assert pattern.fullmatch("03") and pattern.fullmatch("010")  # a leading zero names no rule either


def test_every_thread_kind_a_rule_takes_has_its_default_in_the_schema() -> None:
    """`threads:` may leave any kind out: the schema's defaults (2 a job, 1 for a frame store) fill it in, one
    per THREADS["kind"] the rules use, and the batch sizes the commands fall back on are the schema's too."""
    rules = Path(__file__).resolve().parents[1] / "workflow" / "rules"
    used = {kind for path in rules.glob("*.smk") for kind in re.findall(r'THREADS\["(\w+)"\]', path.read_text())}
    assert default_threads() == {"train": 2, "pseudolabel": 2, "eval": 2, "prepare": 1, "synth": 2}
    assert used == set(default_threads())
    assert schema_default("eval", "batch_size") == schema_default("pseudolabel", "batch_size") == 32
