"""What a stage's step feeds its network and its losses: MixView pastes the classes of the online model's
prediction of x_i onto the labelled batch and the network trains on that mix; ClassMix mixes two
teacher-labelled batches by the first's classes; the MixView term has a gradient; the poly learning rate and
the EMA decay reach the loop. (The mixing functions alone: test_mixview.py; the loss sums: test_losses.py.)"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from test_train import MODEL, SETTINGS, _data, _job

from g2a.augment import IMAGENET_MEAN, IMAGENET_STD, normalize
from g2a.models import load_checkpoint
from g2a.train import stage as stage_module
from g2a.train.curve import read_curve
from g2a.train.schedule import ema_decay, poly_lr
from g2a.train.settings import StageSettings
from g2a.train.stage import train_stage

CPU = torch.device("cpu")


def _record(monkeypatch: pytest.MonkeyPatch, name: str, calls: list) -> None:
    """Wrap stage_module.<name> so that each call's arguments and result are appended to `calls` (cloned)."""
    real = getattr(stage_module, name)

    def clone(value):
        return value.detach().clone() if isinstance(value, torch.Tensor) else value

    def spy(*args, **kwargs):
        result = real(*args, **kwargs)
        returned = tuple(map(clone, result)) if isinstance(result, tuple) else clone(result)
        calls.append(([clone(a) for a in args], returned))
        return result

    monkeypatch.setattr(stage_module, name, spy)


def striped_teacher(model, images, precision):
    """Logits of 4 classes in column stripes, shifted by each image's mean: several classes a frame, another
    layout for another frame (a stand-in for `_predict`, whose untrained network may give one class alone)."""
    columns = torch.arange(images.shape[-1]) // 6
    shift = (images.mean(dim=(1, 2, 3)) * 100).long().view(-1, 1, 1)
    classes = ((columns.view(1, 1, -1) + shift) % 4).expand(images.shape[0], images.shape[2], -1)
    return torch.nn.functional.one_hot(classes, 4).permute(0, 3, 1, 2).float() * 5


def test_mixview_mixes_the_online_prediction_of_x_i_onto_the_labelled_batch_and_trains_on_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Per step: ỹ_i is the argmax of the model's prediction of the unlabelled batch x_i; MixView gets x_i, ỹ_i
    and the labelled batch; the network's training pass sees [labelled, mixed] images; the second loss term's
    target is the mixed labels."""
    torch.set_num_threads(1)
    monkeypatch.setattr(stage_module, "_predict", striped_teacher)
    predicts, mixes, forwards, losses, drawn = [], [], [], [], []
    for name, calls in (("_predict", predicts), ("mixview", mixes), ("forward_padded", forwards),
                        ("cross_entropy", losses), ("_unlabelled_batch", drawn)):
        _record(monkeypatch, name, calls)
    settings = StageSettings(**{**SETTINGS, "iterations": 2}, unlabelled_loss="mixview")
    train_stage(_data(), settings, MODEL, _job(tmp_path, "wiring"), CPU)
    assert len(predicts) == len(mixes) == len(drawn) == 2 and len(losses) == 4
    training_passes = [args[1] for args, _ in forwards]  # [2 labelled, 2 mixed]
    assert [len(batch) for batch in training_passes] == [4, 4]
    for t in range(2):
        x_unl_seen, online = predicts[t][0][1], predicts[t][1]
        (x_lab, y_lab, x_unl, y_online, _, _), (x_mix, y_mix) = mixes[t][0], mixes[t][1]
        assert torch.equal(x_unl, drawn[t][1]), "x_i is not the unlabelled batch"
        assert predicts[t][0][0] is forwards[t][0][0], "ỹ_i is not the online model's (mixview_teacher: online)"
        assert torch.equal(x_unl, x_unl_seen) and torch.equal(y_online, online.argmax(dim=1))
        mask = torch.isin(y_online, torch.unique(y_online[(y_mix == y_online) & (y_mix != y_lab)]))
        assert mask.any() and not mask.all()  # a mix of the two
        assert torch.equal(x_mix, torch.where(mask.unsqueeze(1), x_unl, x_lab))
        assert torch.allclose(training_passes[t], normalize(torch.cat([x_lab, x_mix])))
        assert torch.equal(losses[2 * t][0][1], y_lab) and torch.equal(losses[2 * t + 1][0][1], y_mix)


def test_the_mixview_term_moves_the_weights(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """One step at λ = 1 and the same step at λ = 0 end with other weights: the term has a gradient."""
    torch.set_num_threads(1)
    settings = StageSettings(**{**SETTINGS, "iterations": 1}, unlabelled_loss="mixview")
    with_term = train_stage(_data(), settings, MODEL, _job(tmp_path, "lambda1"), CPU)
    monkeypatch.setattr(stage_module, "unlabelled_loss_weight", lambda loss, t, total: 0.0)
    without = train_stage(_data(), settings, MODEL, _job(tmp_path, "lambda0"), CPU)
    a, b = load_checkpoint(with_term)[0], load_checkpoint(without)[0]
    moved = [key for key in a if a[key].is_floating_point() and not torch.equal(a[key], b[key])]
    assert moved, "the MixView term changed no weight"


def test_classmix_mixes_its_two_batches_by_the_teachers_classes_of_the_first(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The mask is half of the classes the teacher gives x_a; images and labels are x_a, y_a inside it and x_b,
    y_b outside, before the strong augmentation; the loss's target is that mix."""
    torch.set_num_threads(1)

    labellers: list[torch.nn.Module] = []
    monkeypatch.setattr(stage_module, "_predict",
                        lambda model, images, precision: (labellers.append(model), striped_teacher(
                            model, images, precision))[1])
    masks, jittered, losses, forwards = [], [], [], []
    _record(monkeypatch, "forward_padded", forwards)
    _record(monkeypatch, "class_mix_mask", masks)
    _record(monkeypatch, "color_jitter", jittered)
    _record(monkeypatch, "cross_entropy", losses)
    real_batch = stage_module._unlabelled_batch
    drawn: list[torch.Tensor] = []

    def recording_batch(*args, **kwargs):
        batch = real_batch(*args, **kwargs)
        drawn.append(batch.clone())
        return batch

    monkeypatch.setattr(stage_module, "_unlabelled_batch", recording_batch)
    settings = StageSettings(**{**SETTINGS, "iterations": 2}, unlabelled_loss="classmix")
    train_stage(_data(), settings, MODEL, _job(tmp_path, "classmix_wiring"), CPU)
    assert len(drawn) == 4 and len(masks) == 2 and len(labellers) == 4
    student = forwards[0][0][0]
    assert all(model is not student and not any(p.requires_grad for p in model.parameters()) for model in labellers)
    assert len({id(model) for model in labellers}) == 1, "one teacher labels both batches"
    for t in range(2):
        x_a, x_b = drawn[2 * t], drawn[2 * t + 1]
        y_a, y_b = striped_teacher(None, x_a, None).argmax(1), striped_teacher(None, x_b, None).argmax(1)
        (label, _, _), mask = masks[t]
        assert torch.equal(label, y_a) and mask.any() and not mask.all()
        for b in range(x_a.shape[0]):  # half of x_a's classes, whole
            assert len(torch.unique(y_a[b][mask[b]])) == len(torch.unique(y_a[b])) // 2
        inside = mask.unsqueeze(1)
        assert any(torch.equal(args[0], torch.where(inside, x_a, x_b)) for args, _ in jittered)
        assert torch.equal(losses[2 * t + 1][0][1], torch.where(mask, y_a, y_b))


def test_the_loop_sets_the_poly_learning_rate_and_the_ema_decay_of_each_step(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Step t's SGD step runs at poly_lr(t) (as the curve logs it); the EMA teacher moves by ema_decay(t)."""
    torch.set_num_threads(1)
    decays: list[float] = []
    rates: list[float] = []
    real_optimise = stage_module._optimise
    monkeypatch.setattr(stage_module, "_optimise",
                        lambda run, loss: (rates.append(run.optimizer.param_groups[0]["lr"]), real_optimise(run, loss)))
    real_update = stage_module._update_teacher
    monkeypatch.setattr(stage_module, "_update_teacher",
                        lambda teacher, student, decay: (decays.append(decay), real_update(teacher, student, decay)))
    settings = StageSettings(**{**SETTINGS, "iterations": 4, "lr": 0.2}, unlabelled_loss="mixview",
                             mixview_teacher="ema", ema_decay=0.6)
    job = _job(tmp_path, "schedules")
    train_stage(_data(), settings, MODEL, job, CPU)
    assert decays == pytest.approx([ema_decay(t, settings.ema_decay) for t in range(4)])
    assert decays == pytest.approx([0.0, 0.5, 0.6, 0.6])  # min(1 − 1/(t + 1), ema_decay)
    assert rates == pytest.approx([poly_lr(0.2, t, 4, settings.poly_power) for t in range(4)])
    assert rates[0] == pytest.approx(0.2) and rates[3] < rates[2] < rates[1] < rates[0]
    (last,) = [row for row in read_curve(job.curve) if int(row["iteration"]) == 4]
    assert float(last["lr"]) == pytest.approx(rates[3])


def test_normalize_is_the_imagenet_standardisation() -> None:
    """(x − mean) / std with ImageNet's constants, per channel (its reference is written out, not the code's)."""
    images = torch.tensor([0.5, 0.0, 1.0]).view(1, 3, 1, 1).expand(2, 3, 2, 2)
    expected = [(0.5 - IMAGENET_MEAN[0]) / IMAGENET_STD[0], (0.0 - IMAGENET_MEAN[1]) / IMAGENET_STD[1],
                (1.0 - IMAGENET_MEAN[2]) / IMAGENET_STD[2]]
    assert IMAGENET_MEAN == (0.485, 0.456, 0.406) and IMAGENET_STD == (0.229, 0.224, 0.225)
    assert torch.allclose(normalize(images)[0, :, 0, 0], torch.tensor(expected))
