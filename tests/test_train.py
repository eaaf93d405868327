"""One training stage: schedules, sampling, MixView wiring, checkpoint provenance and bitwise resume."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from g2a.distributed import World
from g2a.errors import ConfigError
from g2a.models import load_checkpoint
from g2a.train import stage as stage_module
from g2a.train.curve import earlier_attempts_seconds, read_curve, untimed
from g2a.train.pools import EpochSampler, LabelledPool, UnlabelledPool
from g2a.train.schedule import ema_decay, mixview_weight, poly_lr, unlabelled_loss_weight
from g2a.train.settings import ModelSettings, StageSettings, stage_settings
from g2a.train.stage import StageData, StageJob, train_stage
from g2a.train.state import set_aside_path

CPU = torch.device("cpu")


def test_mixview_weight_ramps_linearly_from_zero_to_one() -> None:
    weights = [mixview_weight(t, 11) for t in range(11)]
    assert weights[0] == 0.0 and weights[-1] == 1.0
    assert np.allclose(np.diff(weights), 0.1)
    assert mixview_weight(0, 1) == 1.0
    # what a stage's loss applies (and its curve's lambda column shows): the ramp for MixView only
    for loss in ("mixview", "mixview_public"):
        assert [unlabelled_loss_weight(loss, t, 11) for t in range(11)] == weights
    assert {unlabelled_loss_weight("classmix", t, 11) for t in range(11)} == {1.0}
    assert {unlabelled_loss_weight("none", t, 11) for t in range(11)} == {0.0}


def test_poly_lr_decays_to_zero_with_power() -> None:
    assert poly_lr(0.01, 0, 100) == pytest.approx(0.01)
    assert poly_lr(0.01, 50, 100, 0.9) == pytest.approx(0.01 * 0.5**0.9)
    assert poly_lr(0.01, 100, 100) == 0.0


def test_ema_decay_follows_classmix() -> None:
    assert ema_decay(0) == 0.0
    assert ema_decay(1) == pytest.approx(0.5)
    assert ema_decay(10_000) == 0.99


def test_epoch_sampler_covers_each_frame_once_per_epoch_and_resumes() -> None:
    sampler = EpochSampler(10, torch.Generator().manual_seed(3))
    first_epoch = torch.cat([sampler.next(4), sampler.next(4), sampler.next(2)])
    assert sorted(first_epoch.tolist()) == list(range(10))
    saved, generator_state = sampler.state_dict(), sampler.generator.get_state()
    expected = torch.cat([sampler.next(3) for _ in range(5)])
    sampler.load_state_dict(saved)
    sampler.generator.set_state(generator_state)
    assert torch.equal(torch.cat([sampler.next(3) for _ in range(5)]), expected)


def test_settings_reject_unknown_keys_and_bad_values() -> None:
    with pytest.raises(ConfigError, match="train.iteratons"):
        stage_settings({"iteratons": 3})
    with pytest.raises(ConfigError, match="lr must be positive"):
        stage_settings({"lr": -0.1})
    with pytest.raises(ConfigError, match="unlabelled_loss"):
        stage_settings({"unlabelled_loss": "fixmatch"})
    with pytest.raises(ConfigError, match="mixview_teacher"):
        stage_settings({"mixview_teacher": "student"})


@pytest.mark.parametrize(("values", "message"), [
    ({"hflip": "false"}, "train.hflip is 'false', not true or false"),  # a truthy string would flip
    ({"iterations": "100"}, "train.iterations is '100', not a whole number"),
    ({"iterations": 10.5}, "train.iterations is 10.5, not a whole number"),
    ({"color_jitter": 0.5}, "train.color_jitter is 0.5, not a list of 3 numbers"),
    ({"scale": [0.5, "1"]}, r"train.scale is \[0.5, '1'\], not a list of 2 numbers"),
    ({"lr": True}, "train.lr is True, not a number"),
    ({"amp": 16}, "train.amp is 16, not a string or null"),
])
def test_settings_of_the_wrong_kind_are_refused_by_key(values: dict, message: str) -> None:
    """A job's --settings JSON is not checked by the config's schema: its values are typed here."""
    with pytest.raises(ConfigError, match=message):
        stage_settings(values)


def test_whole_numbers_pass_as_numbers_and_integral_floats_as_whole_numbers() -> None:
    """As JSON schema takes them: 1 is a number, 2400.0 an integer (kept as the int 2400)."""
    assert stage_settings({"lr": 1, "amp": None, "scale": [0.5, 1]}).lr == 1
    iterations = stage_settings({"iterations": 2400.0}).iterations
    assert type(iterations) is int and iterations == 2400


def test_a_forward_pass_of_one_image_is_refused_before_batchnorm_fails_on_it(tmp_path: Path) -> None:
    """The labelled batch and the mixed samples go through the model together: their sum must be 2 or more."""
    with pytest.raises(ConfigError, match=r"train.batch_labelled is 1 and no unlabelled batch .* two images"):
        stage_settings({"batch_labelled": 1, "unlabelled_loss": "none"})
    stage_settings({"batch_labelled": 1, "batch_unlabelled": 1, "unlabelled_loss": "mixview"})  # 2 a pass
    # two processes on the CPU normalise their own shares: 2 supervised images over 2 is one image a process
    settings = StageSettings(**{**SETTINGS, "unlabelled_loss": "none", "processes": 2})
    with pytest.raises(ConfigError, match=r"2 images a forward pass \(batch_labelled 2\) over 2 processes is 1 a"):
        train_stage(_data(), settings, MODEL, _job(tmp_path, "ddp"), torch.device("cpu"), World(rank=0, size=2))


def _data(seed: int = 0, frames: int = 6, size: tuple[int, int] = (32, 48)) -> StageData:
    rng = np.random.default_rng(seed)
    images = rng.integers(0, 256, (frames, *size, 3), dtype=np.uint8)
    labels = rng.integers(0, 4, (frames, *size), dtype=np.uint8)
    labels[:, :2] = 255  # ignored rows
    unlabelled = rng.integers(0, 256, (frames, *size, 3), dtype=np.uint8)
    return StageData(LabelledPool.concat([(images, labels)]), UnlabelledPool.concat([unlabelled]),
                     num_classes=4, ignore_index=255)


def _job(tmp: Path, name: str) -> StageJob:
    return StageJob(checkpoint=tmp / f"{name}.pt", curve=tmp / f"{name}.curve.csv", state=tmp / f".{name}.state",
                    provenance={"stage": name, "dataset": "toy", "num_classes": 4, "classes": ["a", "b", "c", "d"],
                                "inputs": {"frames": "abc"}}, progress=False)


SETTINGS = dict(iterations=6, batch_labelled=2, batch_unlabelled=2, checkpoint_every=2, seed=1)
MODEL = ModelSettings(encoder="tu-mobilenetv3_small_100")


def test_classmix_teacher_labels_weakly_augmented_frames(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """ClassMix's teacher sees each unlabelled frame as stored or mirrored, never colour-jittered: the strong
    augmentation comes after mixing (reference notes, section 2)."""
    torch.set_num_threads(1)
    data = _data()
    frames = torch.as_tensor(data.unlabelled.images).permute(0, 3, 1, 2).float() / 255
    views = torch.cat([frames, frames.flip(-1)])
    seen: list[torch.Tensor] = []
    real_predict = stage_module._predict

    def recording_predict(model, images, precision):
        seen.append(images.detach().clone())
        return real_predict(model, images, precision)

    monkeypatch.setattr(stage_module, "_predict", recording_predict)
    settings = StageSettings(**{**SETTINGS, "iterations": 2}, unlabelled_loss="classmix")
    train_stage(data, settings, MODEL, _job(tmp_path, "classmix"), CPU)
    assert len(seen) == 4  # x_a and x_b of each of 2 iterations
    for image in torch.cat(seen):
        distance = (views - image).abs().flatten(1).amax(dim=1).min()
        assert distance < 1e-6, "the teacher saw a jittered frame"


@pytest.mark.parametrize("loss", [{"unlabelled_loss": "mixview"}, {"unlabelled_loss": "classmix"},
                                  {"unlabelled_loss": "mixview", "mixview_teacher": "ema"},
                                  {"unlabelled_loss": "mixview", "scale": (0.5, 1.0)}],
                         ids=["mixview", "classmix", "mixview-ema", "mixview-scale"])
def test_resumed_stage_equals_uninterrupted_bitwise(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture[str], loss: dict[str, str]) -> None:
    torch.set_num_threads(1)
    settings = StageSettings(**SETTINGS, **loss)
    reference = train_stage(_data(), settings, MODEL, _job(tmp_path, "ref"), CPU)

    crashed = _job(tmp_path, "crash")
    real_save = stage_module.save_state
    calls = {"n": 0}

    def save_then_die(path, key, run, *rest):  # the process dies right after its second state save
        real_save(path, key, run, *rest)
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt("simulated kill")

    monkeypatch.setattr(stage_module, "save_state", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        train_stage(_data(), settings, MODEL, crashed, CPU)
    assert crashed.state.is_file() and not crashed.checkpoint.exists()
    monkeypatch.setattr(stage_module, "save_state", real_save)
    saved = torch.load(crashed.state, weights_only=True)
    assert saved["attempt"] == 1 and saved["seconds"] > 0, "the state holds the first attempt's training time"
    capsys.readouterr()
    resumed = train_stage(_data(), settings, MODEL, crashed, CPU)
    assert "resuming crash.pt from iteration 4" in capsys.readouterr().out, "a restart would give the same bytes"

    ref_state, ref_meta = load_checkpoint(reference)
    new_state, new_meta = load_checkpoint(resumed)
    assert ref_state.keys() == new_state.keys()
    for key in ref_state:
        assert torch.equal(ref_state[key], new_state[key]), key
    assert not crashed.state.exists(), "the resumable state is removed once the checkpoint is complete"
    assert ref_meta["seed"] == 1 and ref_meta["stage"] == "ref"
    ref_meta.pop("stage"), new_meta.pop("stage")
    assert ref_meta == new_meta
    curves = [read_curve(job.curve) for job in (crashed, _job(tmp_path, "ref"))]
    assert len(curves[0]) == 1  # one row per 10 iterations, plus the last: the resume came before any row
    assert (curves[0][0]["attempt"], curves[1][0]["attempt"]) == ("2", "1")
    assert earlier_attempts_seconds(crashed.curve) == saved["seconds"], "what the resume carried over, exactly"
    assert float(curves[0][0]["seconds"]) > saved["seconds"], "the last row counts both attempts' training time"
    assert earlier_attempts_seconds(_job(tmp_path, "ref").curve) == 0.0
    assert untimed(curves[0]) == untimed(curves[1]), "the resumed curve's losses equal the uninterrupted one's"


def _killed_after_first_save(settings: StageSettings, job: StageJob, monkeypatch: pytest.MonkeyPatch,
                             device: torch.device = CPU) -> StageJob:
    """Train `job` until its first state save, then die as a kill would (the state kept, no checkpoint)."""
    real_save = stage_module.save_state

    def save_then_die(path, key, run, *rest):
        real_save(path, key, run, *rest)
        raise KeyboardInterrupt("simulated kill")

    monkeypatch.setattr(stage_module, "save_state", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        train_stage(_data(), settings, MODEL, job, device)
    monkeypatch.setattr(stage_module, "save_state", real_save)
    return job


@pytest.mark.parametrize("change", ["code", "settings", "device", "precision"])
def test_a_state_of_other_training_code_or_settings_is_not_resumed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                   capsys: pytest.CaptureFixture[str],
                                                                   change: str) -> None:
    """g2a's training sources and the stage's settings are part of the run key: after a kill, edited code or
    another learning rate trains the stage anew rather than resuming the saved state; so does another device
    or precision, which the checkpoint records for the whole stage."""
    torch.set_num_threads(1)
    settings = StageSettings(**SETTINGS, unlabelled_loss="mixview")
    crashed = _killed_after_first_save(settings, _job(tmp_path, "crash"), monkeypatch)
    assert crashed.state.is_file()
    key = stage_module.run_key(settings, MODEL, crashed.provenance)
    if change == "code":
        monkeypatch.setattr(stage_module, "source_hash", lambda kind: f"edited {kind} sources")
    elif change == "settings":
        settings = StageSettings(**{**SETTINGS, "lr": 0.02}, unlabelled_loss="mixview")
    elif change == "device":  # a state saved by a GPU run, resumed on the CPU (its key: the same settings)
        state = torch.load(crashed.state, map_location="cpu", weights_only=True)
        assert state["device_type"] == "cpu"
        torch.save({**state, "device_type": "cuda"}, crashed.state)
    else:  # fp32 on one GPU is tf32 on an Ampere one: the same amp setting, another precision
        state = torch.load(crashed.state, map_location="cpu", weights_only=True)
        assert state["precision"] == "fp32"
        torch.save({**state, "precision": "tf32"}, crashed.state)
    assert (stage_module.run_key(settings, MODEL, crashed.provenance) != key) == (change in ("code", "settings"))
    capsys.readouterr()
    train_stage(_data(), settings, MODEL, crashed, CPU)
    out = capsys.readouterr().out
    assert "ignoring training state" in out and "resuming" not in out
    assert ("trained on cuda, this run trains on cpu" in out) == (change == "device")
    assert ("it was trained in tf32, this run trains in fp32" in out) == (change == "precision")
    assert len(read_curve(crashed.curve)) == 1 and crashed.checkpoint.is_file()
    assert [row["attempt"] for row in read_curve(crashed.curve)] == ["1"]  # a new first attempt, not a resume
    (aside,) = crashed.state.parent.glob(crashed.state.name + ".previous*")
    kept = torch.load(aside, map_location="cpu", weights_only=True)  # not overwritten
    assert kept["key"] == key and kept["iteration"] >= 1  # the crashed run's progress, whole
    assert not crashed.state.exists()


@pytest.mark.parametrize("teacher", ["online", "ema"])
def test_mixview_labels_come_from_the_chosen_predictor(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                       teacher: str) -> None:
    """online: ỹ_i is the trained model's prediction (the paper); ema: an EMA teacher's, updated every step."""
    torch.set_num_threads(1)
    predicted, updated = [], []
    real_predict, real_update = stage_module._predict, stage_module._update_teacher

    def spy_predict(model, images, precision):
        predicted.append(model)
        return real_predict(model, images, precision)

    def spy_update(teacher_model, student, decay):
        updated.append(teacher_model)
        real_update(teacher_model, student, decay)

    monkeypatch.setattr(stage_module, "_predict", spy_predict)
    monkeypatch.setattr(stage_module, "_update_teacher", spy_update)
    settings = StageSettings(**{**SETTINGS, "iterations": 3}, unlabelled_loss="mixview", mixview_teacher=teacher)
    checkpoint = train_stage(_data(), settings, MODEL, _job(tmp_path, teacher), CPU)
    assert len(predicted) == 3
    if teacher == "online":  # the model being trained: it has gradients, not a frozen copy
        assert updated == [] and all(m is predicted[0] for m in predicted)
        assert all(p.requires_grad for p in predicted[0].parameters())
        trained, _ = load_checkpoint(checkpoint)  # it ends with the stage's own final weights (no stale copy)
        live = predicted[0].state_dict()
        assert all(torch.equal(live[key], trained[key]) for key in trained)
    else:
        assert len(updated) == 3 and all(m is updated[0] for m in predicted)
        assert not any(p.requires_grad for p in updated[0].parameters())


def test_a_stage_resumed_on_other_hardware_records_every_attempts(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """Another CPU model or thread count resumes (hours of progress are kept) but is said, and the checkpoint
    lists each attempt's hardware: it equals no uninterrupted run on either."""
    torch.set_num_threads(1)
    settings = StageSettings(**SETTINGS, unlabelled_loss="none")
    job = _killed_after_first_save(settings, _job(tmp_path, "moved"), monkeypatch)
    first = torch.load(job.state, map_location="cpu", weights_only=True)["hardware"]
    assert len(first) == 1 and first[0]["threads"] == 1
    torch.set_num_threads(2)
    try:
        capsys.readouterr()
        _, provenance = load_checkpoint(train_stage(_data(), settings, MODEL, job, CPU))
    finally:
        torch.set_num_threads(1)
    out = capsys.readouterr().out
    assert "resuming moved.pt" in out and "this attempt runs on" in out
    assert [h["threads"] for h in provenance["trained_on_attempts"]] == [1, 2]
    assert provenance["trained_on"]["threads"] == 2


def test_unreadable_state_is_not_resumed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    torch.set_num_threads(1)
    job = _job(tmp_path, "n")
    first = set_aside_path(job.state)
    first.write_bytes(b"set aside before")  # one set aside earlier: kept too
    job.state.write_bytes(b"not a state")  # or a file --state named by mistake: kept, not overwritten
    train_stage(_data(), StageSettings(**{**SETTINGS, "iterations": 2}), MODEL, job, CPU)
    assert "ignoring unreadable training state" in capsys.readouterr().out
    assert job.checkpoint.is_file() and first.read_bytes() == b"set aside before"
    assert first.with_name(first.name + ".2").read_bytes() == b"not a state"


def test_supervised_only_stage_learns_a_fixed_batch(tmp_path: Path) -> None:
    torch.set_num_threads(1)
    labels = np.zeros((2, 32, 48), dtype=np.uint8)
    labels[:, :, 24:] = 1
    labels[1, :16] = 2
    palette = np.array([[200, 30, 30], [30, 30, 200], [30, 200, 30]], dtype=np.uint8)
    data = StageData(LabelledPool.concat([(palette[labels], labels)]), None, num_classes=4, ignore_index=255)
    settings = StageSettings(iterations=20, batch_labelled=2, unlabelled_loss="none", lr=0.05, hflip=False,
                             color_jitter=(0.0, 0.0, 0.0), checkpoint_every=100)
    job = _job(tmp_path, "sup")
    train_stage(data, settings, MODEL, job, CPU)
    rows = [line.split(",") for line in job.curve.read_text().splitlines()[2:]]  # after provenance and header
    first, last = float(rows[0][1]), float(rows[-1][1])
    assert last < 0.8 * first, (first, last)
    from g2a.trace import read_record

    record, trained = read_record(job.curve), read_record(job.checkpoint)  # the curve records its training
    assert record.kind == "training_curve" and (record.config_sha256, record.inputs) == (trained.config_sha256,
                                                                                         trained.inputs)


def test_scale_changes_what_a_stage_trains_on(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """train.scale is not a dead option: the supervised loss sees samples shrunk to half size and padded with
    ignore (3/4 of the pixels), where the plain stage sees only the data's two ignored rows (1/16)."""
    torch.set_num_threads(1)
    supervised_targets: list[torch.Tensor] = []
    real_cross_entropy = stage_module.cross_entropy

    def spy(logits, target, ignore_index, *weight):
        if not weight:  # the supervised term (the unlabelled one passes its pixel weights)
            supervised_targets.append(target.detach().clone())
        return real_cross_entropy(logits, target, ignore_index, *weight)

    monkeypatch.setattr(stage_module, "cross_entropy", spy)
    ignored = {}
    for name, scale in (("plain", (1.0, 1.0)), ("scaled", (0.5, 0.5))):
        supervised_targets.clear()
        train_stage(_data(), StageSettings(**SETTINGS, scale=scale), MODEL, _job(tmp_path, name), CPU)
        assert len(supervised_targets) == SETTINGS["iterations"]
        ignored[name] = float(torch.cat([t.flatten() for t in supervised_targets]).eq(255).float().mean())
    assert ignored["plain"] == pytest.approx(2 / 32)
    assert 0.7 < ignored["scaled"] < 0.8, ignored


def test_the_progress_bar_updates_a_log_file_every_30_s_and_a_terminal_every_second(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A stage of hours writes its bar into the job's log ~120 times an hour, not 3,600."""
    import io

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr("sys.stderr", io.StringIO())
    assert stage_module._bar_interval() == 30.0
    monkeypatch.setattr("sys.stderr", Terminal())
    assert stage_module._bar_interval() == 1.0
