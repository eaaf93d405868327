"""`generate`: render every height of a data set along one route, plus a random-height test sequence from
another world, in the AirSim-Drone layout; atomically (a temporary sibling folder renamed at the end)."""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import multiprocessing
import os
import shutil
import tempfile
import time
import zlib
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from g2a.data.shares import pixel_shares
from g2a.data.spec import DatasetSpec
from g2a.errors import ConfigError, DataError
from g2a.synth import camera
from g2a.synth.camera import route_pose
from g2a.synth.classes import CLASS_NAMES, NUM_CLASSES
from g2a.synth.options import SynthOptions
from g2a.synth.render import Renderer
from g2a.synth.world import World

TRAIN_WORLD, TEST_WORLD = 0, 1
CHUNK = 25  # frames per work item
PNG_LEVEL = 1  # zlib level: fast; files are small at these resolutions
SUMMARY = "synth.json"  # the summary, the workflow's output of the synth rule
MARKER = ".g2a-synth"  # marks a root that g2a synth made (Snakemake deletes SUMMARY before a rerun)
log = logging.getLogger(__name__)
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")


@dataclass(frozen=True)
class SequencePlan:
    """One sequence to render: where its files go and the camera height of each frame."""

    name: str  # file prefix, e.g. "uav02"
    folder: str  # folder under the root, e.g. "uav02" or "test"
    csvs: tuple[str, ...]  # root-relative CSV lists that name its frames
    world_id: int
    heights: tuple[float, ...]  # one per frame
    bases: tuple[str, ...]  # each list's `base` folder, as g2a's reader has it ("" = the root)

    def image(self, k: int) -> str:
        return self.row(k)[0]

    def label(self, k: int) -> str:
        return self.row(k)[1]

    def row(self, k: int, csv: str = "", base: str = "") -> tuple[str, str]:
        """Frame k as the list `csv` of that `base` gives it: relative to the sequence folder where the reader
        looks there (the list's base, or the list lies in it), as the public AirSim-Drone lists are; else to
        the root, which the reader tries first."""
        inner = f"images/{self.name}_{k:05d}.png", f"semantic/{self.name}_{k:05d}.png"
        if self.folder in (base, str(Path(csv).parent)):
            return inner
        return f"{self.folder}/{inner[0]}", f"{self.folder}/{inner[1]}"


@dataclass(frozen=True)
class Task:
    """A chunk of frames of one sequence, rendered by one worker."""

    seed: int
    resolution: tuple[int, int]
    out: str
    plan: SequencePlan
    start: int
    stop: int
    view_distance: float


def plan_sequences(spec: DatasetSpec, options: SynthOptions) -> list[SequencePlan]:
    """Every height's sequence (same world, same route) and the test sequence (another world)."""
    plans = []
    for h in spec.heights:
        bases: dict[str, set[str]] = {}
        for fl in (h.train, h.eval):
            if fl is not None:
                bases.setdefault(fl.csv, set()).add(fl.base)
        # a CSV that two lists of different bases share gets rows from the root, which every reader tries first
        plans.append(SequencePlan(h.sequence, h.sequence, tuple(bases), TRAIN_WORLD,
                                  (float(h.height),) * options.frames_per_height,
                                  tuple(next(iter(b)) if len(b) == 1 else "" for b in bases.values())))
    if spec.test is not None and options.test_frames > 0:
        csv = Path(spec.test.csv)
        folder = spec.test.base or (str(csv.parent) if str(csv.parent) != "." else csv.stem)
        low, high = test_height_range(spec)
        rng = np.random.default_rng([options.seed, TEST_WORLD, 7])
        heights = tuple(float(v) for v in np.round(rng.uniform(low, high, options.test_frames), 3))
        plans.append(SequencePlan(Path(folder).name, folder, (spec.test.csv,), TEST_WORLD, heights,
                                  (spec.test.base,)))
    names = [p.name for p in plans]
    if len(set(names)) != len(names):
        raise ConfigError(f"data set {spec.name!r}: sequence names {names} repeat", fix="name each sequence once")
    return plans


def test_height_range(spec: DatasetSpec) -> tuple[float, float]:
    """Random test heights span the flight heights (2-10 m for AirSim-Drone)."""
    flight = [h.height for h in spec.flight] or [h.height for h in spec.heights]
    return float(min(flight)), float(max(flight))


def _check_spec(spec: DatasetSpec) -> None:
    if spec.layout != "airsim":
        raise ConfigError(f"data set {spec.name!r} has layout {spec.layout!r}; g2a synth writes the airsim layout",
                          fix="set layout: airsim")
    if tuple(spec.classes) != CLASS_NAMES:
        raise ConfigError(f"data set {spec.name!r} lists classes {list(spec.classes)}; g2a synth renders "
                          f"{list(CLASS_NAMES)}", fix="use the AirSim-Drone classes in this order")


# --- rendering (runs in worker processes) -------------------------------------------------------------
@functools.lru_cache(maxsize=2)
def _renderer(seed: int, world_id: int, height: int, width: int, view_distance: float) -> Renderer:
    """One renderer (and its tile cache) per world and resolution, reused by a worker's tasks."""
    return Renderer(World(seed, world_id), height, width, view_distance)


def frame_rng(seed: int, plan: SequencePlan, k: int) -> np.random.Generator:
    """The sensor-noise stream of frame k of a sequence."""
    return np.random.default_rng([seed, plan.world_id, zlib.crc32(plan.name.encode()), k])


def render_task(task: Task) -> tuple[str, int, np.ndarray]:
    """Render and write the frames of a task; return (sequence, frames, class pixel counts)."""
    h, w = task.resolution
    renderer = _renderer(task.seed, task.plan.world_id, h, w, task.view_distance)
    counts = np.zeros(NUM_CLASSES + 1, np.int64)
    out = Path(task.out)
    for k in range(task.start, task.stop):
        pose = route_pose(renderer.world.params, k, task.plan.heights[k])
        image, label = renderer.render(pose, frame_rng(task.seed, task.plan, k))
        Image.fromarray(image, "RGB").save(out / task.plan.image(k), format="PNG", compress_level=PNG_LEVEL)
        Image.fromarray(label, "L").save(out / task.plan.label(k), format="PNG", compress_level=PNG_LEVEL)
        counts += np.bincount(label.ravel(), minlength=NUM_CLASSES + 1)[: NUM_CLASSES + 1]
    return task.plan.name, task.stop - task.start, counts


def _tasks(plans: list[SequencePlan], options: SynthOptions, out: Path) -> list[Task]:
    """Chunks in route order (chunk j of every sequence before chunk j + 1): tiles are reused in cache."""
    longest = max(len(p.heights) for p in plans)
    tasks = []
    for start in range(0, longest, CHUNK):
        for plan in plans:
            stop = min(start + CHUNK, len(plan.heights))
            if start < stop:
                tasks.append(Task(options.seed, options.resolution, str(out), plan, start, stop,
                                  options.view_distance))
    return tasks


@contextlib.contextmanager
def _single_threaded_env() -> Iterator[None]:
    """Child processes start with one BLAS/OpenMP thread each."""
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    os.environ.update({k: "1" for k in _THREAD_VARS})
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _start_method() -> str:
    """fork where the platform has it (no re-import of the caller's script), else spawn."""
    return "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"


def _run(tasks: list[Task], workers: int, progress: bool) -> Iterator[tuple[str, int, np.ndarray]]:
    from tqdm import tqdm

    total = sum(t.stop - t.start for t in tasks)
    if workers == 1:
        with tqdm(total=total, unit="frame", desc="g2a synth", disable=not progress) as bar:
            try:
                for task in tasks:
                    result = render_task(task)
                    bar.update(result[1])
                    yield result
            finally:
                _renderer.cache_clear()  # free the tile caches of this process
        return
    context = multiprocessing.get_context(_start_method())
    with _single_threaded_env():  # workers start (and inherit this environment) at the first submit
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=context)
        try:
            futures = [pool.submit(render_task, task) for task in tasks]
        except BaseException:
            pool.shutdown(cancel_futures=True)
            raise
    try:
        with tqdm(total=total, unit="frame", desc="g2a synth", disable=not progress) as bar:
            for future in as_completed(futures):
                result = future.result()
                bar.update(result[1])
                yield result
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


# --- output -------------------------------------------------------------------------------------------
def _prepare_folders(tmp: Path, plans: list[SequencePlan]) -> None:
    for plan in plans:
        (tmp / plan.folder / "images").mkdir(parents=True, exist_ok=True)
        (tmp / plan.folder / "semantic").mkdir(parents=True, exist_ok=True)


def _write_lists(tmp: Path, plans: list[SequencePlan]) -> None:
    for plan in plans:
        for csv, base in zip(plan.csvs, plan.bases, strict=True):
            rows = "".join(",".join(plan.row(k, csv, base)) + "\n" for k in range(len(plan.heights)))
            (tmp / csv).parent.mkdir(parents=True, exist_ok=True)
            (tmp / csv).write_text(rows)


def _shares(counts: np.ndarray) -> dict[str, float]:
    """Each class's share of the labelled pixels (as `g2a inspect` gives them), rounded."""
    shares, _ = pixel_shares(counts, NUM_CLASSES)
    return {name: round(float(shares[c]), 5) for c, name in enumerate(CLASS_NAMES)}


def _summary(spec: DatasetSpec, options: SynthOptions, plans: list[SequencePlan],
             counts: dict[str, np.ndarray], frames: dict[str, int], seconds: float) -> dict[str, Any]:
    from g2a.provenance import code_version

    sequences = {}
    for plan in plans:
        heights = sorted(set(plan.heights))
        sequences[plan.name] = {
            "folder": plan.folder, "lists": list(plan.csvs), "frames": frames[plan.name],
            "world": "train" if plan.world_id == TRAIN_WORLD else "test",
            "height": heights[0] if len(heights) == 1 else "random",
            "height_range": [min(plan.heights), max(plan.heights)],
            "class_shares": _shares(counts[plan.name]),
        }
        if len(heights) > 1:
            sequences[plan.name]["frame_heights"] = list(plan.heights)
    train = sum((counts[p.name] for p in plans if p.world_id == TRAIN_WORLD), np.zeros(NUM_CLASSES + 1, np.int64))
    total_frames = sum(frames.values())
    return {
        "g2a_kind": "synth",
        "g2a_version": code_version(),
        "dataset": spec.name,
        "options": options.to_dict(),
        "classes": list(CLASS_NAMES),
        "camera": {"hfov_deg": camera.HFOV_DEG, "pitch_deg": camera.PITCH_DEG, "step_m": camera.STEP},
        "heights": [float(h.height) for h in spec.heights],
        "sequences": sequences,
        "class_shares": _shares(train),
        "frames": total_frames,
        "wall_seconds": round(seconds, 3),
        "frames_per_second": round(total_frames / max(seconds, 1e-9), 2),
    }


def made_by_synth(root: Path) -> bool:
    """Whether `root` holds an earlier `g2a synth` tree (its marker, or its summary: Snakemake deletes that
    before rerunning the synth rule) or nothing."""
    return root.is_dir() and ((root / MARKER).is_file() or (root / SUMMARY).is_file() or not any(root.iterdir()))


def _install(tmp: Path, root: Path, force: bool) -> None:
    """Move the finished tree to `root`. With force, an earlier synth's tree there is replaced; anything else
    (a data set of the user's own, an earlier g2a's tree without the marker) is moved aside, never deleted."""
    if not root.exists():
        os.replace(tmp, root)
        return
    if not force:
        raise _exists(root)
    ours = made_by_synth(root)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    aside = root.with_name(f".{root.name}.old-{os.getpid()}" if ours else f"{root.name}.kept-{stamp}-{os.getpid()}")
    os.replace(root, aside)
    try:
        os.replace(tmp, root)
    except OSError:
        os.replace(aside, root)
        raise
    if ours:
        shutil.rmtree(aside, ignore_errors=True)
    else:
        log.warning("%s held files that g2a synth did not make (no %s): moved to %s, not deleted; delete that "
                    "folder once nothing in it is needed (for data of your own, drop the data set's synth: "
                    "block from the config)", root, MARKER, aside)


def _exists(root: Path) -> DataError:
    return DataError("the synthetic data set already exists", path=root, fix="pass --force to replace it")


def generate(root: Path, spec: DatasetSpec, options: SynthOptions, *, force: bool = False,
             progress: bool = True) -> dict[str, Any]:
    """Render the data set described by `spec` into `root`; return the summary written to synth.json."""
    root = Path(root)
    _check_spec(spec)
    if root.exists() and not force:
        raise _exists(root)
    plans = plan_sequences(spec, options)
    root.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{root.name}.", suffix=".tmp", dir=root.parent))
    tmp.chmod(0o755)
    try:
        started = time.perf_counter()
        _prepare_folders(tmp, plans)
        counts = {p.name: np.zeros(NUM_CLASSES + 1, np.int64) for p in plans}
        frames = dict.fromkeys(counts, 0)
        for name, n, c in _run(_tasks(plans, options, tmp), options.workers, progress):
            counts[name] += c
            frames[name] += n
        _write_lists(tmp, plans)
        summary = _summary(spec, options, plans, counts, frames, time.perf_counter() - started)
        (tmp / SUMMARY).write_text(json.dumps(summary, indent=2) + "\n")
        (tmp / MARKER).write_text(f"made by g2a synth {summary['g2a_version']}; `g2a synth --force` may replace it\n")
        _install(tmp, root, force)
    except BaseException as error:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(error, BrokenProcessPool | OSError):
            raise DataError(f"rendering the synthetic data set failed ({type(error).__name__}: {error}); nothing "
                            "was written", path=root, fix="free disk space or memory, or lower synth.workers "
                            "(threads.synth in the workflow), and rerun") from error
        raise
    return summary
