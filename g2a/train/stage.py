"""One training stage N_i of Algorithm 1: supervised CE over Ψ_i plus λ·CE over MixView samples.

The same trainer serves the baselines: Ground-only and the Oracle (`unlabelled_loss="none"`),
Pseudo-Labeling (Ψ holds N_1's labels of every height) and ClassMix (`unlabelled_loss="classmix"`).
A stage saves its resumable state every `checkpoint_every` iterations to a path outside its declared
outputs; a restarted stage continues from it and ends with the same weights as an uninterrupted run.
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import nn
from tqdm import tqdm

from g2a.augment import color_jitter, gaussian_blur, normalize, random_hflip, to_float
from g2a.io import atomic_path, sha256_text
from g2a.losses import cross_entropy
from g2a.mixview import apply_mask, class_mix_mask, mixview
from g2a.models import build_model, checkpoint_provenance, forward_padded, save_checkpoint
from g2a.train.pools import EpochSampler, LabelledPool, UnlabelledPool
from g2a.train.schedule import ema_decay, mixview_weight, poly_lr
from g2a.train.settings import ModelSettings, StageSettings
from g2a.train.state import load_state, save_state

LOG_EVERY = 10
CURVE_FIELDS = ("iteration", "loss", "loss_supervised", "loss_unlabelled", "lambda", "lr", "images_per_s")


@dataclass
class StageData:
    """What one stage trains on."""

    labelled: LabelledPool  # Ψ_i
    unlabelled: UnlabelledPool | None  # U_i (MixView) or every flight height (ClassMix)
    num_classes: int
    ignore_index: int


@dataclass
class StageJob:
    """Where a stage writes and what it records about itself."""

    checkpoint: Path
    curve: Path
    state: Path  # resumable state, outside the declared outputs
    provenance: dict[str, Any] = field(default_factory=dict)  # dataset, classes, stage, config, inputs
    init_state: dict[str, torch.Tensor] | None = None  # warm start (N_{i-1}'s weights)
    progress: bool = True


@dataclass
class _Run:
    """Mutable training state: everything saved for a resume."""

    model: nn.Module
    optimizer: torch.optim.Optimizer
    generator: torch.Generator
    labelled_sampler: EpochSampler
    unlabelled_sampler: EpochSampler | None
    teacher: nn.Module | None
    iteration: int = 0
    curve: list[dict[str, float]] = field(default_factory=list)
    window: list[tuple[float, float, float]] = field(default_factory=list)  # losses since the last curve row


def run_key(settings: StageSettings, model: ModelSettings, provenance: dict[str, Any]) -> str:
    """Identity of a stage run: a saved state is resumed only if it has the same key."""
    return sha256_text(repr((settings.to_dict(), model, provenance.get("inputs"), provenance.get("stage"))))


def train_stage(data: StageData, settings: StageSettings, model_settings: ModelSettings, job: StageJob,
                device: torch.device) -> Path:
    """Train one stage and write its checkpoint and training curve; resume from `job.state` if present."""
    key = run_key(settings, model_settings, job.provenance)
    run = _new_run(data, settings, model_settings, job, device)
    resumed = load_state(job.state, key, run)
    if resumed:
        print(f"resuming {job.checkpoint.name} from iteration {run.iteration} ({job.state})")
    _loop(run, data, settings, job, key, device)
    _write_outputs(run, settings, model_settings, job)
    job.state.unlink(missing_ok=True)
    return job.checkpoint


def _new_run(data: StageData, settings: StageSettings, model_settings: ModelSettings, job: StageJob,
             device: torch.device) -> _Run:
    torch.manual_seed(settings.seed)
    model = build_model(data.num_classes, encoder=model_settings.encoder,
                        encoder_weights=model_settings.encoder_weights,
                        output_stride=model_settings.output_stride, weights_file=model_settings.weights_file)
    if settings.init == "warm":
        if job.init_state is None:
            raise ValueError("init: warm needs the previous stage's checkpoint")
        model.load_state_dict(job.init_state)
    model = model.to(device).train()
    optimizer = torch.optim.SGD(model.parameters(), lr=settings.lr, momentum=settings.momentum,
                                weight_decay=settings.weight_decay)
    generator = torch.Generator().manual_seed(settings.seed)
    labelled_sampler = EpochSampler(len(data.labelled), generator)
    unlabelled_sampler = None
    if settings.uses_unlabelled:
        if data.unlabelled is None or len(data.unlabelled) == 0:
            raise ValueError(f"unlabelled_loss={settings.unlabelled_loss} needs unlabelled frames")
        unlabelled_sampler = EpochSampler(len(data.unlabelled), generator)
    teacher = None
    if settings.unlabelled_loss == "classmix":
        teacher = copy.deepcopy(model).eval()
        for parameter in teacher.parameters():
            parameter.requires_grad_(False)
    return _Run(model, optimizer, generator, labelled_sampler, unlabelled_sampler, teacher)


def _loop(run: _Run, data: StageData, settings: StageSettings, job: StageJob, key: str,
          device: torch.device) -> None:
    total = settings.iterations
    images_in_window, started = 0, time.perf_counter()
    bar = tqdm(total=total, initial=run.iteration, desc=job.checkpoint.stem, unit="it",
               disable=not job.progress, dynamic_ncols=True, mininterval=1.0)
    while run.iteration < total:
        t = run.iteration
        lr = poly_lr(settings.lr, t, total, settings.poly_power)
        for group in run.optimizer.param_groups:
            group["lr"] = lr
        weight = mixview_weight(t, total)
        loss, supervised, unlabelled, images = _step(run, data, settings, weight, t, device)
        run.window.append((loss, supervised, unlabelled))
        images_in_window += images
        run.iteration += 1
        if run.iteration % LOG_EVERY == 0 or run.iteration == total:
            elapsed = max(time.perf_counter() - started, 1e-9)
            row = _curve_row(run.iteration, run.window, weight, lr, images_in_window / elapsed)
            run.curve.append(row)
            bar.set_postfix(loss=f"{row['loss']:.3f}", img_s=f"{row['images_per_s']:.1f}")
            run.window, images_in_window, started = [], 0, time.perf_counter()
        bar.update(1)
        if run.iteration % settings.checkpoint_every == 0 and run.iteration < total:
            save_state(job.state, key, run)
    bar.close()


def _curve_row(iteration: int, window: list[tuple[float, float, float]], weight: float, lr: float,
               images_per_s: float) -> dict[str, float]:
    count = max(len(window), 1)
    return {
        "iteration": iteration,
        "loss": sum(w[0] for w in window) / count,
        "loss_supervised": sum(w[1] for w in window) / count,
        "loss_unlabelled": sum(w[2] for w in window) / count,
        "lambda": weight,
        "lr": lr,
        "images_per_s": images_per_s,
    }


def _labelled_batch(run: _Run, data: StageData, settings: StageSettings,
                    device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    index = run.labelled_sampler.next(settings.batch_labelled)
    images = to_float(data.labelled.images[index]).to(device)
    labels = data.labelled.labels[index].long().to(device)
    return _augment(images, labels, settings, run.generator)


def _unlabelled_batch(run: _Run, data: StageData, settings: StageSettings, device: torch.device) -> torch.Tensor:
    assert run.unlabelled_sampler is not None and data.unlabelled is not None
    index = run.unlabelled_sampler.next(settings.batch_unlabelled)
    images = to_float(data.unlabelled.images[index]).to(device)
    return _augment(images, None, settings, run.generator)[0]


def _augment(images: torch.Tensor, labels: torch.Tensor | None, settings: StageSettings,
             generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor | None]:
    if settings.hflip:
        images, labels = random_hflip(images, labels, generator)
    images = color_jitter(images, *settings.color_jitter, generator=generator)
    return images, labels


def _set_training(model: nn.Module, training: bool) -> None:
    """model.train(training) without nn.Module.__setattr__'s per-module overhead (called twice a step)."""
    for module in model.modules():
        module.__dict__["training"] = training


@torch.no_grad()
def _predict(model: nn.Module, images: torch.Tensor) -> torch.Tensor:
    """Logits of a model in eval mode (the model's mode is restored afterwards)."""
    was_training = model.training
    _set_training(model, False)
    logits = forward_padded(model, normalize(images)).float()
    _set_training(model, was_training)
    return logits


def _step(run: _Run, data: StageData, settings: StageSettings, weight: float, t: int,
          device: torch.device) -> tuple[float, float, float, int]:
    """One SGD step; returns (loss, supervised loss, unlabelled loss, images trained on)."""
    x_lab, y_lab = _labelled_batch(run, data, settings, device)
    assert y_lab is not None
    unlabelled_weight, pixel_weight = weight, None
    if settings.unlabelled_loss in ("mixview", "mixview_public"):
        x_unl = _unlabelled_batch(run, data, settings, device)
        y_online = _predict(run.model, x_unl).argmax(dim=1)  # ỹ_i = N_i(x_i), online, hard
        pair = torch.arange(x_unl.shape[0], device=device) % x_lab.shape[0]
        variant = "paper" if settings.unlabelled_loss == "mixview" else "public_code"
        x_mix, y_mix = mixview(x_lab[pair], y_lab[pair], x_unl, y_online, data.ignore_index,
                               run.generator, variant=variant)
    elif settings.unlabelled_loss == "classmix":
        x_mix, y_mix, pixel_weight = _classmix_batch(run, data, settings, device)
        unlabelled_weight = 1.0
    else:
        x_mix = y_mix = None
    batch = x_lab if x_mix is None else torch.cat([x_lab, x_mix])
    logits = forward_padded(run.model, normalize(batch))
    supervised = cross_entropy(logits[: x_lab.shape[0]], y_lab, data.ignore_index)
    unlabelled = torch.zeros((), device=device)
    if x_mix is not None:
        unlabelled = cross_entropy(logits[x_lab.shape[0]:], y_mix, data.ignore_index, pixel_weight)
    loss = supervised + unlabelled_weight * unlabelled
    run.optimizer.zero_grad(set_to_none=True)
    loss.backward()
    run.optimizer.step()
    if run.teacher is not None:
        _update_teacher(run.teacher, run.model, ema_decay(t, settings.ema_decay))
    return float(loss.detach()), float(supervised.detach()), float(unlabelled.detach()), batch.shape[0]


def _classmix_batch(run: _Run, data: StageData, settings: StageSettings,
                    device: torch.device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """ClassMix (Olsson et al.): mix two unlabelled images by the teacher's classes of the first."""
    assert run.teacher is not None
    x_a = _unlabelled_batch(run, data, settings, device)
    x_b = _unlabelled_batch(run, data, settings, device)
    p_a, p_b = _predict(run.teacher, x_a).softmax(dim=1), _predict(run.teacher, x_b).softmax(dim=1)
    conf_a, y_a = p_a.max(dim=1)
    conf_b, y_b = p_b.max(dim=1)
    mask = class_mix_mask(y_a, data.ignore_index, run.generator)
    x_mix, y_mix = apply_mask(mask, x_a, x_b), apply_mask(mask, y_a, y_b)
    confidence = apply_mask(mask, conf_a, conf_b)
    # strong augmentation after mixing, as ClassMix does
    x_mix = gaussian_blur(color_jitter(x_mix, *settings.color_jitter, generator=run.generator), run.generator)
    fraction = (confidence >= settings.confidence).float().mean()
    return x_mix, y_mix, fraction.expand_as(confidence)


@torch.no_grad()
def _update_teacher(teacher: nn.Module, student: nn.Module, decay: float) -> None:
    for t_param, s_param in zip(teacher.state_dict().values(), student.state_dict().values(), strict=True):
        if t_param.dtype.is_floating_point:
            t_param.mul_(decay).add_(s_param, alpha=1.0 - decay)
        else:
            t_param.copy_(s_param)


def _write_outputs(run: _Run, settings: StageSettings, model_settings: ModelSettings, job: StageJob) -> None:
    extra = {k: v for k, v in job.provenance.items() if k not in ("config", "inputs", "num_classes", "classes",
                                                                 "dataset")}
    provenance = checkpoint_provenance(
        config={"train": settings.to_dict(), "model": dataclasses.asdict(model_settings),
                **job.provenance.get("config", {})},
        inputs=job.provenance.get("inputs", {}), seed=settings.seed,
        num_classes=int(job.provenance["num_classes"]), classes=list(job.provenance["classes"]),
        dataset=str(job.provenance["dataset"]), iterations=settings.iterations, **extra,
    )
    state = {k: v.detach().cpu().contiguous() for k, v in run.model.state_dict().items()}
    save_checkpoint(job.checkpoint, state, provenance)
    with atomic_path(job.curve) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=CURVE_FIELDS)
        writer.writeheader()
        writer.writerows(run.curve)
