"""Resumable training state: saved atomically beside (not inside) a stage's declared outputs."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from g2a.io import atomic_path

if TYPE_CHECKING:
    from g2a.train.stage import _Run


def save_state(path: Path, key: str, run: _Run) -> None:
    """Write everything a resume needs: weights, optimiser, RNG states, sampler positions, curve."""
    state = {
        "key": key,
        "iteration": run.iteration,
        "model": run.model.state_dict(),
        "optimizer": run.optimizer.state_dict(),
        "teacher": None if run.teacher is None else run.teacher.state_dict(),
        "generator": run.generator.get_state(),
        "torch_rng": torch.get_rng_state(),
        "cuda_rng": torch.cuda.get_rng_state_all() if torch.cuda.is_available() else [],
        "labelled_sampler": run.labelled_sampler.state_dict(),
        "unlabelled_sampler": None if run.unlabelled_sampler is None else run.unlabelled_sampler.state_dict(),
        "curve": run.curve,
        "window": run.window,  # the losses the next curve row averages: a resumed curve equals an uninterrupted one
    }
    with atomic_path(path) as tmp:
        torch.save(state, tmp)


def load_state(path: Path, key: str, run: _Run) -> bool:
    """Restore `run` from `path` if it holds a state of the same run key; False if there is none."""
    if not path.is_file():
        return False
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except (OSError, RuntimeError, EOFError, ValueError, pickle.UnpicklingError) as error:
        print(f"ignoring unreadable training state {path} ({type(error).__name__}); starting over")
        return False
    if state.get("key") != key:
        print(f"ignoring training state {path}: it belongs to another configuration or inputs; starting over")
        return False
    run.model.load_state_dict(state["model"])
    run.optimizer.load_state_dict(state["optimizer"])
    if run.teacher is not None and state["teacher"] is not None:
        run.teacher.load_state_dict(state["teacher"])
    run.generator.set_state(state["generator"])
    torch.set_rng_state(state["torch_rng"])
    if state["cuda_rng"] and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda_rng"])
    run.labelled_sampler.load_state_dict(state["labelled_sampler"])
    if run.unlabelled_sampler is not None and state["unlabelled_sampler"] is not None:
        run.unlabelled_sampler.load_state_dict(state["unlabelled_sampler"])
    run.iteration = int(state["iteration"])
    run.curve = list(state["curve"])
    run.window = [tuple(losses) for losses in state.get("window", [])]
    return True
