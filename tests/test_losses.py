"""How a stage's loss is made: the cross entropy over non-ignored pixels, the sum of its two terms with the
unlabelled weight, which MixView variant and which ClassMix pixel weight each setting gives, the EMA update."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from test_train import MODEL, SETTINGS, _data, _job
from torch import nn

from g2a.losses import cross_entropy
from g2a.train import stage as stage_module
from g2a.train.schedule import mixview_weight
from g2a.train.settings import StageSettings
from g2a.train.stage import train_stage

CPU = torch.device("cpu")


def test_cross_entropy_is_the_mean_over_the_pixels_not_ignored() -> None:
    """Ignored pixels neither add loss nor count in the mean (the public code averaged over them too); pixel
    weights scale each pixel's term; a batch of ignore alone has loss 0."""
    generator = torch.Generator().manual_seed(0)
    logits = torch.randn(2, 3, 4, 5, generator=generator)
    target = torch.randint(0, 3, (2, 4, 5), generator=generator)
    target[0, :2] = 255
    log_p = logits.log_softmax(dim=1)
    valid = target != 255
    picked = -log_p.gather(1, target.clamp(max=2).unsqueeze(1)).squeeze(1)
    assert cross_entropy(logits, target, 255) == pytest.approx(float(picked[valid].mean()), rel=1e-6)
    weight = torch.rand(2, 4, 5, generator=generator)
    expected = float((picked * weight)[valid].sum() / valid.sum())
    assert cross_entropy(logits, target, 255, weight) == pytest.approx(expected, rel=1e-6)
    assert float(cross_entropy(logits, torch.full_like(target, 255), 255)) == 0.0


def _spy_losses(monkeypatch: pytest.MonkeyPatch) -> tuple[list[tuple[float, torch.Tensor | None]], list[float]]:
    """Record each cross entropy (value, pixel weight) and each step's total loss."""
    terms: list[tuple[float, torch.Tensor | None]] = []
    totals: list[float] = []
    real_cross_entropy, real_optimise = stage_module.cross_entropy, stage_module._optimise

    def spy_cross_entropy(logits, target, ignore_index, pixel_weight=None):
        value = real_cross_entropy(logits, target, ignore_index, pixel_weight)
        terms.append((float(value.detach()), None if pixel_weight is None else pixel_weight.detach().clone()))
        return value

    def spy_optimise(run, loss):
        totals.append(float(loss.detach()))
        real_optimise(run, loss)

    monkeypatch.setattr(stage_module, "cross_entropy", spy_cross_entropy)
    monkeypatch.setattr(stage_module, "_optimise", spy_optimise)
    return terms, totals


@pytest.mark.parametrize(("loss", "variant"), [("mixview", "paper"), ("mixview_public", "public_code")])
def test_a_mixview_stage_adds_its_term_with_the_lambda_ramp_and_its_variant(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, loss: str, variant: str) -> None:
    """loss = supervised + λ_t · MixView, λ from 0 at the first step to 1 at the last; `mixview` mixes as the
    paper's equation, `mixview_public` as the public code."""
    torch.set_num_threads(1)
    terms, totals = _spy_losses(monkeypatch)
    variants: list[str] = []
    real_mixview = stage_module.mixview

    def spy_mixview(*args, variant: str, **kwargs):
        variants.append(variant)
        return real_mixview(*args, variant=variant, **kwargs)

    monkeypatch.setattr(stage_module, "mixview", spy_mixview)
    settings = StageSettings(**{**SETTINGS, "iterations": 3}, unlabelled_loss=loss)
    train_stage(_data(), settings, MODEL, _job(tmp_path, loss), CPU)
    assert variants == [variant] * 3 and len(totals) == 3 and len(terms) == 6
    for t, total in enumerate(totals):
        (supervised, _), (mixed, _) = terms[2 * t], terms[2 * t + 1]
        assert total == pytest.approx(supervised + mixview_weight(t, 3) * mixed, rel=1e-5)
    assert mixview_weight(0, 3) == 0.0 and mixview_weight(2, 3) == 1.0


def _teacher_confident_on_the_left(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Make the teacher's softmax exactly 1 on the left half of every frame's columns and 0.5 (a tie of two
    classes) on the rest; returns the list the frames' widths are recorded in."""
    widths: list[int] = []

    def predict(model, images, precision):
        logits = torch.full((images.shape[0], 4, *images.shape[2:]), -1e4)  # the toy data's 4 classes
        left = images.shape[-1] // 2
        logits[:, 0, :, :left] = 20.0
        logits[:, :2, :, left:] = 10.0
        widths.append(images.shape[-1])
        return logits

    monkeypatch.setattr(stage_module, "_predict", predict)
    return widths


@pytest.mark.parametrize(("threshold", "share"), [(0.5, "all"), (0.75, "left"), (1.01, "none")])
def test_classmix_weighs_its_term_by_the_share_of_confident_teacher_pixels(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, threshold: float, share: str) -> None:
    """One weight for every pixel of the mixed batch: the share of its teacher pixels at or above `confidence`
    (0.5 counts at 0.5), not a per-pixel mask."""
    torch.set_num_threads(1)
    terms, totals = _spy_losses(monkeypatch)
    widths = _teacher_confident_on_the_left(monkeypatch)
    settings = StageSettings(**{**SETTINGS, "iterations": 2}, unlabelled_loss="classmix", confidence=threshold)
    train_stage(_data(), settings, MODEL, _job(tmp_path, f"classmix{threshold}"), CPU)
    width = widths[0]
    weight = {"all": 1.0, "left": (width // 2) / width, "none": 0.0}[share]
    pixel_weights = [w for _, w in terms if w is not None]
    assert len(widths) == 4 and len(pixel_weights) == 2
    assert all(torch.allclose(w, torch.full_like(w, weight)) for w in pixel_weights)
    for t, total in enumerate(totals):  # ClassMix's term enters at weight 1: its pixels carry the weight
        assert total == pytest.approx(terms[2 * t][0] + terms[2 * t + 1][0], rel=1e-5)


def test_the_ema_teacher_moves_by_its_decay_toward_the_student() -> None:
    """teacher ← d · teacher + (1 − d) · student for float tensors; integer buffers (BatchNorm's count) copied."""
    teacher, student = nn.BatchNorm2d(3), nn.BatchNorm2d(3)
    with torch.no_grad():
        teacher.weight.fill_(1.0)
        student.weight.fill_(3.0)
    student.num_batches_tracked.fill_(7)
    stage_module._update_teacher(teacher, student, 0.75)
    assert torch.allclose(teacher.weight, torch.full((3,), 1.5))  # 0.75 · 1 + 0.25 · 3
    assert int(teacher.num_batches_tracked) == 7 and torch.allclose(student.weight, torch.full((3,), 3.0))
