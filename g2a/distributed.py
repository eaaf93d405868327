"""Several processes training one stage with DistributedDataParallel (launched by torchrun).

torchrun sets WORLD_SIZE, RANK and LOCAL_RANK in each process it starts; `World.from_env` reads them.
Backend nccl on CUDA (one GPU per process: cuda:LOCAL_RANK), gloo on the CPU. A single process (no torchrun)
is World() and every helper here is then a no-op, so the single-process code path is unchanged.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist
from torch import nn

from g2a.errors import ConfigError


@dataclass(frozen=True)
class World:
    """This process's place among the processes of one stage."""

    rank: int = 0
    size: int = 1
    local_rank: int = 0

    @property
    def distributed(self) -> bool:
        return self.size > 1

    @property
    def is_main(self) -> bool:
        """Rank 0 writes the checkpoint, the curve and the resumable state."""
        return self.rank == 0

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None) -> World:
        """The world torchrun describes in WORLD_SIZE / RANK / LOCAL_RANK (a single process without them)."""
        env = os.environ if env is None else env
        try:
            size = int(env.get("WORLD_SIZE", "1"))
            rank = int(env.get("RANK", "0"))
            local_rank = int(env.get("LOCAL_RANK", str(rank)))
        except ValueError:
            raise ConfigError("WORLD_SIZE, RANK and LOCAL_RANK must be integers (as torchrun sets them)",
                              fix="start the command with torchrun, or unset those variables") from None
        if size < 1 or not 0 <= rank < size:
            raise ConfigError(f"RANK={rank} does not fit WORLD_SIZE={size}",
                              fix="start the command with torchrun, or unset RANK and WORLD_SIZE")
        return cls(rank=rank, size=size, local_rank=local_rank)


def rank_seed(seed: int, rank: int) -> int:
    """A seed for rank `rank` of a run seeded `seed`: different per rank, fixed by (seed, rank)."""
    digest = hashlib.sha256(f"g2a-rank:{seed}:{rank}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


def setup(world: World, device: torch.device) -> torch.device:
    """Join the process group of `world`; return the device this rank trains on.

    On CUDA every rank uses cuda:LOCAL_RANK (torchrun starts one process per GPU) and the nccl backend;
    on the CPU the gloo backend. A single process returns `device` unchanged.
    """
    if not world.distributed:
        return device
    if device.type == "cuda":
        if world.local_rank >= torch.cuda.device_count():
            raise ConfigError(f"LOCAL_RANK={world.local_rank} but only {torch.cuda.device_count()} GPU(s) are "
                              "visible", fix="start at most one process per GPU (torchrun --nproc_per_node)")
        device = torch.device("cuda", world.local_rank)
        torch.cuda.set_device(device)
    if not dist.is_initialized():
        backend = "nccl" if device.type == "cuda" else "gloo"
        dist.init_process_group(backend, rank=world.rank, world_size=world.size,
                                device_id=device if device.type == "cuda" else None)
    return device


def shutdown(world: World) -> None:
    """Leave the process group (after a last barrier, so no rank exits while another still writes)."""
    if world.distributed and dist.is_initialized():
        dist.barrier()
        dist.destroy_process_group()


def barrier(world: World) -> None:
    if world.distributed:
        dist.barrier()


def all_gather(obj: Any, world: World) -> list[Any]:
    """Every rank's `obj` (picklable), in rank order; [obj] for a single process."""
    if not world.distributed:
        return [obj]
    gathered: list[Any] = [None] * world.size
    dist.all_gather_object(gathered, obj)
    return gathered


def sum_over_ranks(values: torch.Tensor, world: World) -> torch.Tensor:
    """Elementwise sum of a CPU tensor over the ranks (on the backend's device, returned on the CPU)."""
    if not world.distributed:
        return values
    device = torch.device("cuda", torch.cuda.current_device()) if dist.get_backend() == "nccl" else values.device
    total = values.to(device)
    dist.all_reduce(total, op=dist.ReduceOp.SUM)
    return total.cpu()


def broadcast_buffers(model: nn.Module, world: World) -> None:
    """Copy rank 0's buffers (BatchNorm running statistics) to every rank.

    Each rank's BatchNorm updates its running statistics from its own share of the batch; after this call
    all replicas hold the same state again (parameters stay equal through DDP's gradient averaging).
    """
    if not world.distributed:
        return
    for buffer in model.buffers():
        dist.broadcast(buffer, src=0)


def state_digest(model: nn.Module) -> str:
    """SHA-256 of a model's state dict (names, dtypes, shapes and bytes)."""
    digest = hashlib.sha256()
    for name, tensor in model.state_dict().items():
        value = tensor.detach().cpu().contiguous()
        digest.update(f"{name}:{value.dtype}:{tuple(value.shape)}".encode())
        digest.update(value.reshape(-1).view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()


def check_replicas_agree(model: nn.Module, world: World) -> str:
    """The state digest, after checking that every rank holds the same weights (RuntimeError if not)."""
    mine = state_digest(model)
    digests = all_gather(mine, world)
    if len(set(digests)) != 1:
        raise RuntimeError(f"the {world.size} ranks ended with different weights: {digests}")
    return mine
