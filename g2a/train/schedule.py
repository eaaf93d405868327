"""The learning-rate and MixView-weight schedules of one stage."""

from __future__ import annotations


def poly_lr(base_lr: float, iteration: int, total: int, power: float = 0.9) -> float:
    """Polynomial decay: base_lr * (1 - iteration / total) ** power."""
    return base_lr * (1.0 - min(iteration, total) / total) ** power


def mixview_weight(iteration: int, total: int) -> float:
    """λ of the MixView loss: linear from 0 at the first iteration to 1 at the last."""
    if total <= 1:
        return 1.0
    return min(1.0, max(0.0, iteration / (total - 1)))


def unlabelled_loss_weight(unlabelled_loss: str, iteration: int, total: int) -> float:
    """The weight of the unlabelled loss in a stage's total loss: MixView's λ ramp (either MixView), 1 for
    ClassMix (its confidence weights the pixels instead), 0 for a supervised stage."""
    if unlabelled_loss == "none":
        return 0.0
    if unlabelled_loss == "classmix":
        return 1.0
    return mixview_weight(iteration, total)


def ema_decay(iteration: int, max_decay: float = 0.99) -> float:
    """ClassMix teacher decay: min(1 - 1/(t+1), max_decay)."""
    return min(1.0 - 1.0 / (iteration + 1), max_decay)
