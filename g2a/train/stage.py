"""One training stage N_i of Algorithm 1: supervised CE over Ψ_i plus λ·CE over MixView samples.

The same trainer serves the baselines: Ground-only and the Oracle (`unlabelled_loss="none"`),
Pseudo-Labeling (Ψ holds N_1's labels of every height) and ClassMix (`unlabelled_loss="classmix"`).
A stage saves its resumable state every `checkpoint_every` iterations to a path outside its declared
outputs; a restarted stage continues from it and, on the CPU, ends with the same weights as an
uninterrupted run (CUDA's kernels are not bitwise deterministic).
Its curve (g2a.train.curve) records which attempt each row came from and the training time of every
attempt, so that a resumed job's cost is known.

Mixed precision (`amp`: bf16 / fp16 autocast, fp16 with a GradScaler) is used on CUDA only. Under torchrun
(`processes` > 1) the ranks train one DistributedDataParallel model: every rank draws the same global batch
indices (a shared, seeded sampler generator) and trains on its own contiguous share of them, with its own
seeded generator for augmentation and mixing; rank 0 writes every file and all ranks resume from it.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from timm.layers import convert_sync_batchnorm
from torch import nn
from torch.nn.parallel import DistributedDataParallel
from tqdm import tqdm

from g2a.augment import color_jitter, gaussian_blur, normalize, random_hflip, random_scale, to_float
from g2a.device import Precision, hardware, resolve_precision, to_device
from g2a.distributed import (
    World,
    all_gather,
    barrier,
    broadcast_buffers,
    check_replicas_agree,
    rank_seed,
    sum_over_ranks,
)
from g2a.errors import ConfigError
from g2a.io import sha256_text
from g2a.losses import cross_entropy
from g2a.mixview import apply_mask, class_mix_mask, mixview
from g2a.models import build_model, checkpoint_provenance, forward_padded, load_trained_state, save_checkpoint
from g2a.provenance import provenance_attrs, source_hash
from g2a.train.curve import LOG_EVERY, write_curve
from g2a.train.pools import EpochSampler, LabelledPool, UnlabelledPool
from g2a.train.schedule import ema_decay, poly_lr, unlabelled_loss_weight
from g2a.train.settings import ModelSettings, StageSettings
from g2a.train.state import load_state, rng_state, save_state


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
    init_path: Path | None = None  # the checkpoint init_state was read from
    progress: bool = True


@dataclass
class _Run:
    """Mutable training state: everything saved for a resume."""

    model: nn.Module  # the network itself (what is saved), also under DDP
    optimizer: torch.optim.Optimizer
    generator: torch.Generator  # augmentation and mixing; seeded per rank under DDP
    sampler_generator: torch.Generator  # batch order: the same on every rank (`generator` for one process)
    labelled_sampler: EpochSampler
    unlabelled_sampler: EpochSampler | None
    teacher: nn.Module | None
    device: torch.device = torch.device("cpu")
    precision: Precision = field(default_factory=Precision)
    scaler: torch.amp.GradScaler | None = None  # fp16 loss scaling (its state is part of the resumable state)
    world: World = field(default_factory=World)
    ddp: nn.Module | None = None  # the DistributedDataParallel wrapper of `model` when world.size > 1
    iteration: int = 0
    curve: list[dict[str, float]] = field(default_factory=list)
    window: list[tuple[float, float, float]] = field(default_factory=list)  # losses since the last curve row
    attempt: int = 1  # 2 after one resume from a saved state, ...
    seconds_before: float = 0.0  # training time of the earlier attempts, each up to its last saved state
    earlier_hardware: list[dict[str, Any]] = field(default_factory=list)  # what each earlier attempt ran on
    attempt_started: float = field(default_factory=time.perf_counter)

    def seconds(self) -> float:
        """Training time of every attempt so far, this one up to now."""
        return self.seconds_before + time.perf_counter() - self.attempt_started

    @property
    def network(self) -> nn.Module:
        """What the training forward pass calls: the DDP wrapper (gradient averaging) or the model."""
        return self.model if self.ddp is None else self.ddp


def run_key(settings: StageSettings, model: ModelSettings, provenance: dict[str, Any]) -> str:
    """Identity of a stage run: a saved state is resumed only if it has the same key.

    It holds what the job's param holds (`StageSettings.decisive_dict`) and the training code: a state saved
    before g2a's training sources changed is not resumed (its first iterations ran other code).
    """
    return sha256_text(repr((settings.decisive_dict(), model, provenance.get("inputs"), provenance.get("stage"),
                             source_hash("train"))))


def train_stage(data: StageData, settings: StageSettings, model_settings: ModelSettings, job: StageJob,
                device: torch.device, world: World | None = None) -> Path:
    """Train one stage and write its checkpoint and training curve; resume from `job.state` if present.

    `world` is this process's rank among `settings.processes` processes (torchrun; the process group must be
    set up, see g2a.distributed.setup); None is a single process.
    """
    world = world or World()
    if settings.processes != world.size:
        raise ConfigError(f"train.processes is {settings.processes} but {world.size} process(es) run this stage",
                          fix=f"launch with torchrun --nproc_per_node={settings.processes} (the workflow does), "
                              "or set train.processes to the number of processes")
    share = settings.images_per_step // world.size
    if world.size > 1 and device.type != "cuda" and share < 2:  # SyncBatchNorm (CUDA only) pools the shares
        batches = ", ".join(f"{key} {batch}" for key, batch in settings.batches().items())
        raise ConfigError(
            f"train: {settings.images_per_step} images a forward pass ({batches}) over {world.size} processes is "
            f"{share} a process: on {device.type} each process normalises its own share, and BatchNorm needs two",
            fix=f"give {2 * world.size} images a step or more, or run fewer processes")
    key = run_key(settings, model_settings, job.provenance)
    run = _new_run(data, settings, model_settings, job, device, world)
    resumed = load_state(job.state, key, run)
    if resumed and world.is_main:
        print(f"resuming {job.checkpoint.name} from iteration {run.iteration} ({job.state})")
    _wrap_ddp(run)
    _loop(run, data, settings, job, key, device)
    if world.distributed:
        digest = check_replicas_agree(run.model, world)
        if world.is_main:
            print(f"{world.size} ranks agree on the final weights (sha256 {digest[:16]})")
    if world.is_main:
        _write_outputs(run, settings, model_settings, job)
        job.state.unlink(missing_ok=True)
    barrier(world)  # every rank returns once the checkpoint is complete
    return job.checkpoint


def _new_run(data: StageData, settings: StageSettings, model_settings: ModelSettings, job: StageJob,
             device: torch.device, world: World) -> _Run:
    precision = resolve_precision(settings.amp, device)
    torch.manual_seed(settings.seed)  # the same initial weights on every rank
    model = build_model(data.num_classes, encoder=model_settings.encoder,
                        encoder_weights=model_settings.encoder_weights,
                        output_stride=model_settings.output_stride, weights_file=model_settings.weights_file,
                        decoder_channels=model_settings.decoder_channels)
    if settings.init == "warm":
        if job.init_state is None:
            raise ConfigError("train.init is warm but no checkpoint to start from was given",
                              fix="pass --init with the previous stage's checkpoint (the workflow does), or set "
                                  "train.init: scratch (`g2a train --index 1` trains N_1 from scratch)")
        load_trained_state(model, job.init_state, job.init_path or "the checkpoint to start from")
    model = model.to(device).train()
    teacher = None
    if settings.uses_teacher:
        teacher = copy.deepcopy(model).eval()
        for parameter in teacher.parameters():
            parameter.requires_grad_(False)
    if world.distributed:
        torch.manual_seed(rank_seed(settings.seed, world.rank))  # dropout masks differ between ranks
        if device.type == "cuda":  # BatchNorm statistics over the global batch (timm's norm+act layers too)
            model = convert_sync_batchnorm(model)
    optimizer = torch.optim.SGD(model.parameters(), lr=settings.lr, momentum=settings.momentum,
                                weight_decay=settings.weight_decay)
    generator, sampler_generator = _generators(settings.seed, world)
    labelled_sampler = EpochSampler(len(data.labelled), sampler_generator)
    unlabelled_sampler = None
    if settings.uses_unlabelled:
        if data.unlabelled is None or len(data.unlabelled) == 0:
            raise ConfigError(f"train.unlabelled_loss is {settings.unlabelled_loss} but no unlabelled frames "
                              "were given", fix="pass --unlabelled STORE (the frames of the stage's height), or "
                                                "set train.unlabelled_loss: none")
        unlabelled_sampler = EpochSampler(len(data.unlabelled), sampler_generator)
    return _Run(model, optimizer, generator, sampler_generator, labelled_sampler, unlabelled_sampler, teacher,
                device=device, precision=precision, scaler=precision.grad_scaler(), world=world)


def _generators(seed: int, world: World) -> tuple[torch.Generator, torch.Generator]:
    """(augmentation generator, sampler generator): one generator for a single process (as before DDP)."""
    if not world.distributed:
        generator = torch.Generator().manual_seed(seed)
        return generator, generator
    return torch.Generator().manual_seed(rank_seed(seed, world.rank)), torch.Generator().manual_seed(seed)


def _wrap_ddp(run: _Run) -> None:
    """Wrap the model in DistributedDataParallel (after a resume, so every rank starts from the same state).

    Buffers are not broadcast at each forward: `broadcast_buffers` copies rank 0's BatchNorm statistics to
    every rank after each step instead, so that all replicas (and ClassMix teachers) stay bitwise equal.
    """
    if not run.world.distributed:
        return
    device_ids = [run.device.index] if run.device.type == "cuda" else None
    run.ddp = DistributedDataParallel(run.model, device_ids=device_ids, broadcast_buffers=False)


def _loop(run: _Run, data: StageData, settings: StageSettings, job: StageJob, key: str,
          device: torch.device) -> None:
    total = settings.iterations
    images_in_window, started = 0, time.perf_counter()
    bar = tqdm(total=total, initial=run.iteration, desc=job.checkpoint.stem, unit="it",
               disable=not job.progress or not run.world.is_main, dynamic_ncols=True, mininterval=_bar_interval(),
               maxinterval=_bar_interval())
    while run.iteration < total:
        t = run.iteration
        lr = poly_lr(settings.lr, t, total, settings.poly_power)
        for group in run.optimizer.param_groups:
            group["lr"] = lr
        weight = unlabelled_loss_weight(settings.unlabelled_loss, t, total)  # logged as the curve's lambda
        loss, supervised, unlabelled, images = _step(run, data, settings, weight, t, device)
        run.window.append((loss, supervised, unlabelled))
        images_in_window += images
        run.iteration += 1
        if run.iteration % LOG_EVERY == 0 or run.iteration == total:
            elapsed = max(time.perf_counter() - started, 1e-9)
            window, images_in_window = _over_ranks(run.window, images_in_window, run.world)
            row = _curve_row(run.iteration, window, weight, lr, images_in_window / elapsed, run)
            run.curve.append(row)
            bar.set_postfix(loss=f"{row['loss']:.3f}", img_s=f"{row['images_per_s']:.1f}", refresh=False)
            run.window, images_in_window, started = [], 0, time.perf_counter()
        bar.update(1)
        if run.iteration % settings.checkpoint_every == 0 and run.iteration < total:
            _save_resumable(run, job, key)
    bar.close()


def _bar_interval() -> float:
    """Seconds between progress-bar updates: 1 on a terminal, 30 into a log file (a job's log keeps the bar's
    loss and speed without an update a second over a stage of hours)."""
    return 1.0 if sys.stderr.isatty() else 30.0


def _save_resumable(run: _Run, job: StageJob, key: str) -> None:
    """Every rank hands its RNG states to rank 0, which writes the resumable state (atomically)."""
    ranks = all_gather(rng_state(run), run.world)
    if run.world.is_main:
        save_state(job.state, key, run, ranks)


def _over_ranks(window: list[tuple[float, float, float]], images: int,
                world: World) -> tuple[list[tuple[float, float, float]], int]:
    """The losses averaged and the image count summed over the ranks (unchanged for one process)."""
    if not world.distributed:
        return window, images
    values = torch.tensor([*(v for row in window for v in row), float(images)], dtype=torch.float64)
    total = sum_over_ranks(values, world)
    losses = (total[:-1] / world.size).view(-1, 3).tolist()
    return [(a, b, c) for a, b, c in losses], int(total[-1].item())


def _curve_row(iteration: int, window: list[tuple[float, float, float]], weight: float, lr: float,
               images_per_s: float, run: _Run) -> dict[str, float]:
    count = max(len(window), 1)
    return {
        "iteration": iteration,
        "loss": sum(w[0] for w in window) / count,
        "loss_supervised": sum(w[1] for w in window) / count,
        "loss_unlabelled": sum(w[2] for w in window) / count,
        "lambda": weight,
        "lr": lr,
        "images_per_s": images_per_s,
        "seconds": run.seconds(),
        "attempt": run.attempt,
        "earlier_attempts_seconds": run.seconds_before,
    }


def _share(index: torch.Tensor, world: World) -> torch.Tensor:
    """This rank's contiguous share of a global batch of indices (all of it for one process)."""
    if not world.distributed:
        return index
    per_rank = index.numel() // world.size
    return index[world.rank * per_rank:(world.rank + 1) * per_rank]


def _labelled_batch(run: _Run, data: StageData, settings: StageSettings,
                    device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    index = _share(run.labelled_sampler.next(settings.batch_labelled), run.world)
    images = to_float(to_device(data.labelled.images[index], device))
    labels = to_device(data.labelled.labels[index], device).long()
    images, labels = _augment(images, labels, settings, run.generator)
    assert labels is not None
    return random_scale(images, labels, settings.scale, data.ignore_index, run.generator)


def _unlabelled_batch(run: _Run, data: StageData, settings: StageSettings, device: torch.device,
                      jitter: bool = True) -> torch.Tensor:
    """A batch of unlabelled frames, flipped and, with `jitter`, colour-jittered (ClassMix's teacher sees them
    weakly augmented, flips only, and its mix is jittered afterwards)."""
    assert run.unlabelled_sampler is not None and data.unlabelled is not None
    index = _share(run.unlabelled_sampler.next(settings.batch_unlabelled), run.world)
    images = to_float(to_device(data.unlabelled.images[index], device))
    return _augment(images, None, settings, run.generator, jitter)[0]


def _augment(images: torch.Tensor, labels: torch.Tensor | None, settings: StageSettings,
             generator: torch.Generator, jitter: bool = True) -> tuple[torch.Tensor, torch.Tensor | None]:
    if settings.hflip:
        images, labels = random_hflip(images, labels, generator)
    if jitter:
        images = color_jitter(images, *settings.color_jitter, generator=generator)
    return images, labels


def _set_training(model: nn.Module, training: bool) -> None:
    """model.train(training) without nn.Module.__setattr__'s per-module overhead (called twice a step)."""
    for module in model.modules():
        module.__dict__["training"] = training


@torch.no_grad()
def _predict(model: nn.Module, images: torch.Tensor, precision: Precision) -> torch.Tensor:
    """Float32 logits of a model in eval mode (the model's mode is restored afterwards)."""
    was_training = model.training
    _set_training(model, False)
    with precision.autocast():
        logits = forward_padded(model, normalize(images))
    _set_training(model, was_training)
    return logits.float()


def _step(run: _Run, data: StageData, settings: StageSettings, weight: float, t: int,
          device: torch.device) -> tuple[float, float, float, int]:
    """One SGD step; returns (loss, supervised loss, unlabelled loss, images trained on)."""
    x_lab, y_lab = _labelled_batch(run, data, settings, device)
    assert y_lab is not None
    pixel_weight = None
    if settings.uses_mixview:
        x_unl = _unlabelled_batch(run, data, settings, device)
        predictor = run.model if run.teacher is None else run.teacher  # online N_i (paper) or its EMA
        y_online = _predict(predictor, x_unl, run.precision).argmax(dim=1)  # ỹ_i = N_i(x_i), hard
        pair = torch.arange(x_unl.shape[0], device=device) % x_lab.shape[0]
        variant = "paper" if settings.unlabelled_loss == "mixview" else "public_code"
        x_mix, y_mix = mixview(x_lab[pair], y_lab[pair], x_unl, y_online, data.ignore_index,
                               run.generator, variant=variant)
    elif settings.unlabelled_loss == "classmix":
        x_mix, y_mix, pixel_weight = _classmix_batch(run, data, settings, device)
    else:
        x_mix = y_mix = None
    batch = x_lab if x_mix is None else torch.cat([x_lab, x_mix])
    with run.precision.autocast():
        logits = forward_padded(run.network, normalize(batch))
    supervised = cross_entropy(logits[: x_lab.shape[0]], y_lab, data.ignore_index)
    unlabelled = torch.zeros((), device=device)
    if x_mix is not None:
        unlabelled = cross_entropy(logits[x_lab.shape[0]:], y_mix, data.ignore_index, pixel_weight)
    loss = supervised + weight * unlabelled
    _optimise(run, loss)
    broadcast_buffers(run.model, run.world)
    if run.teacher is not None:
        _update_teacher(run.teacher, run.model, ema_decay(t, settings.ema_decay))
    return float(loss.detach()), float(supervised.detach()), float(unlabelled.detach()), batch.shape[0]


def _optimise(run: _Run, loss: torch.Tensor) -> None:
    """Backward pass and SGD step; with fp16, through the GradScaler (skips steps with inf/NaN gradients)."""
    run.optimizer.zero_grad(set_to_none=True)
    if run.scaler is None:
        loss.backward()
        run.optimizer.step()
        return
    run.scaler.scale(loss).backward()
    run.scaler.step(run.optimizer)
    run.scaler.update()


def _classmix_batch(run: _Run, data: StageData, settings: StageSettings,
                    device: torch.device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """ClassMix (Olsson et al.): mix two unlabelled images by the teacher's classes of the first."""
    assert run.teacher is not None
    x_a = _unlabelled_batch(run, data, settings, device, jitter=False)  # the teacher labels weak views
    x_b = _unlabelled_batch(run, data, settings, device, jitter=False)
    p_a = _predict(run.teacher, x_a, run.precision).softmax(dim=1)
    p_b = _predict(run.teacher, x_b, run.precision).softmax(dim=1)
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


def _attempts_hardware(run: _Run) -> dict[str, Any]:
    """`trained_on_attempts`, every attempt's hardware in order, where a resumed stage ran on more than one
    (another CPU model or thread count: the checkpoint equals no uninterrupted run's); none otherwise."""
    attempts = [*run.earlier_hardware, hardware(run.device)]
    distinct = [h for k, h in enumerate(attempts) if k == 0 or h != attempts[k - 1]]
    return {"trained_on_attempts": distinct} if len(distinct) > 1 else {}


def _write_outputs(run: _Run, settings: StageSettings, model_settings: ModelSettings, job: StageJob) -> None:
    extra = {k: v for k, v in job.provenance.items() if k not in ("config", "inputs", "num_classes", "classes",
                                                                 "dataset")}
    provenance = checkpoint_provenance(
        config={"train": settings.to_dict(), "model": dataclasses.asdict(model_settings),
                **job.provenance.get("config", {})},
        inputs=job.provenance.get("inputs", {}), seed=settings.seed,
        num_classes=int(job.provenance["num_classes"]), classes=list(job.provenance["classes"]),
        dataset=str(job.provenance["dataset"]), iterations=settings.iterations, precision=run.precision.label,
        trained_on=hardware(run.device), **_attempts_hardware(run), **extra,
    )
    state = {k: v.detach().cpu().contiguous() for k, v in run.model.state_dict().items()}
    save_checkpoint(job.checkpoint, state, provenance)
    curve_record = provenance_attrs(kind="training_curve", config=json.loads(provenance["config_json"]),
                                    inputs=json.loads(provenance["inputs_json"]))
    write_curve(job.curve, run.curve, {**curve_record, "checkpoint": str(job.checkpoint)})
