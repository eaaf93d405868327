"""Resumable training state: saved atomically beside (not inside) a stage's declared outputs.

Under DDP rank 0 writes the one state file; it holds every rank's RNG states (`ranks`, in rank order) and
each rank restores its own. Weights, optimiser, GradScaler, samplers and curve are the same on every rank.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import TYPE_CHECKING, Any

import torch

from g2a.device import hardware
from g2a.io import atomic_path

if TYPE_CHECKING:
    from g2a.train.stage import _Run


def rng_state(run: _Run) -> dict[str, Any]:
    """This process's random-number states: its generator, torch's CPU RNG and its CUDA device's RNG."""
    cuda = torch.cuda.get_rng_state(run.device) if run.device.type == "cuda" else None
    return {"generator": run.generator.get_state(), "torch_rng": torch.get_rng_state(), "cuda_rng": cuda}


def save_state(path: Path, key: str, run: _Run, ranks: list[dict[str, Any]] | None = None) -> None:
    """Write everything a resume needs: weights, optimiser, GradScaler, RNG states, sampler positions, curve,
    and the training time and attempt so far.

    `ranks`: every rank's `rng_state` (default: this process's alone).
    """
    state = {
        "key": key,
        "iteration": run.iteration,
        "model": run.model.state_dict(),
        "optimizer": run.optimizer.state_dict(),
        "scaler": None if run.scaler is None else run.scaler.state_dict(),
        "teacher": None if run.teacher is None else run.teacher.state_dict(),
        "sampler_generator": run.sampler_generator.get_state(),
        "ranks": ranks if ranks is not None else [rng_state(run)],
        "labelled_sampler": run.labelled_sampler.state_dict(),
        "unlabelled_sampler": None if run.unlabelled_sampler is None else run.unlabelled_sampler.state_dict(),
        "curve": run.curve,
        "window": run.window,  # the losses the next curve row averages: a resumed curve equals an uninterrupted one
        "seconds": run.seconds(),
        "attempt": run.attempt,
        # the device type: with `amp` (in the run key) it decides the precision that the checkpoint records
        "device_type": run.device.type,
        "precision": run.precision.label,  # fp32 and tf32 (an Ampere GPU's fp32) tell apart what amp does not
        "hardware": [*run.earlier_hardware, hardware(run.device)],  # each attempt's, this one's last
    }
    with atomic_path(path) as tmp:
        torch.save(state, tmp)


def load_state(path: Path, key: str, run: _Run) -> bool:
    """Restore `run` from `path` if it holds a state of the same run key; False if there is none.

    A state this run cannot resume is moved aside to `<path>.previous` (or `.previous.2`, …; the main process
    does), not left to be overwritten: it may be hours of another code's or setting's progress, or a file
    `--state` named by mistake.
    """
    if not path.is_file():
        return False
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except (OSError, RuntimeError, EOFError, ValueError, pickle.UnpicklingError) as error:
        return _set_aside(path, run, f"ignoring unreadable training state {path} ({type(error).__name__})")
    if not isinstance(state, dict) or state.get("key") != key or len(state.get("ranks", [])) != run.world.size:
        return _set_aside(path, run, f"ignoring training state {path}: it belongs to another configuration, "
                                     "inputs or training code")
    if state["device_type"] != run.device.type:
        return _set_aside(path, run, f"ignoring training state {path}: it was trained on {state['device_type']}, "
                                     f"this run trains on {run.device.type}, and a checkpoint records one device "
                                     "and precision")
    if state.get("precision", run.precision.label) != run.precision.label:
        return _set_aside(path, run, f"ignoring training state {path}: it was trained in {state['precision']}, "
                                     f"this run trains in {run.precision.label} (another GPU or TF32 setting), and a "
                                     "checkpoint records one precision")
    earlier = list(state.get("hardware", []))
    if earlier and earlier[-1] != hardware(run.device) and run.world.is_main:
        print(f"resuming a state trained on {earlier[-1]}; this attempt runs on {hardware(run.device)}: the "
              "checkpoint records both (trained_on_attempts) and equals no uninterrupted run on either")
    run.model.load_state_dict(state["model"])
    run.optimizer.load_state_dict(state["optimizer"])
    if run.scaler is not None and state["scaler"] is not None:
        run.scaler.load_state_dict(state["scaler"])
    if run.teacher is not None and state["teacher"] is not None:
        run.teacher.load_state_dict(state["teacher"])
    run.sampler_generator.set_state(state["sampler_generator"])
    _restore_rng(run, state["ranks"][run.world.rank])
    run.labelled_sampler.load_state_dict(state["labelled_sampler"])
    if run.unlabelled_sampler is not None and state["unlabelled_sampler"] is not None:
        run.unlabelled_sampler.load_state_dict(state["unlabelled_sampler"])
    run.iteration = int(state["iteration"])
    run.curve = list(state["curve"])
    run.window = [tuple(losses) for losses in state.get("window", [])]
    run.seconds_before, run.attempt = float(state["seconds"]), int(state["attempt"]) + 1
    run.earlier_hardware = earlier
    return True


def set_aside_path(path: Path) -> Path:
    """A free name to keep a state that could not be resumed: `<state>.previous`, else `.previous.2`, … (one set
    aside never replaces another: each may be a different code's or setting's progress)."""
    aside, n = path.with_name(path.name + ".previous"), 1
    while aside.exists():
        n += 1
        aside = path.with_name(f"{path.name}.previous.{n}")
    return aside


def _set_aside(path: Path, run: _Run, why: str) -> bool:
    """Move a state that cannot be resumed out of the way (main process), say so, and start over: False."""
    if run.world.is_main:
        aside = set_aside_path(path)
        path.replace(aside)
        print(f"{why}; moved it to {aside}; starting over")
    return False


def _restore_rng(run: _Run, saved: dict[str, Any]) -> None:
    run.generator.set_state(saved["generator"])  # after the sampler generator: one object for one process
    torch.set_rng_state(saved["torch_rng"])
    if saved["cuda_rng"] is not None and run.device.type == "cuda":
        torch.cuda.set_rng_state(saved["cuda_rng"], run.device)
