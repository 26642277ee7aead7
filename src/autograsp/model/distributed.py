"""Data-parallel training with torchrun: the process group from torchrun's environment, gloo on the CPU and
NCCL on CUDA, rank 0 alone writing (torchvision's references/detection pattern, with a CPU branch).

``torchrun --nproc_per_node N stages/train.py`` starts N processes with ``RANK``, ``WORLD_SIZE`` and
``LOCAL_RANK`` set (and ``MASTER_ADDR`` / ``MASTER_PORT``); a plain ``python stages/train.py`` has none of
them and trains in one process, as before.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import torch
import torch.distributed as tdist

ENV = ("RANK", "WORLD_SIZE", "LOCAL_RANK")


@dataclass(frozen=True)
class Dist:
    """This process's place: ``rank`` of ``world`` processes, ``local_rank`` on its machine (its GPU)."""

    rank: int = 0
    world: int = 1
    local_rank: int = 0

    @property
    def main(self) -> bool:
        """Rank 0: the one process that logs, checkpoints and writes the model."""
        return self.rank == 0


def from_env(env=None) -> Dist:
    """torchrun's ``RANK`` / ``WORLD_SIZE`` / ``LOCAL_RANK``; none of them set: one process.

    >>> from_env({}), from_env({"RANK": "1", "WORLD_SIZE": "2", "LOCAL_RANK": "1"}).main
    (Dist(rank=0, world=1, local_rank=0), False)
    """
    env = os.environ if env is None else env
    have = [k for k in ENV if k in env]
    if not have:
        return Dist()
    if len(have) < len(ENV):
        raise ValueError(
            f"distributed training: {', '.join(have)} set but not {', '.join(set(ENV) - set(have))} "
            "(start it with torchrun)"
        )
    d = Dist(int(env["RANK"]), int(env["WORLD_SIZE"]), int(env["LOCAL_RANK"]))
    if not 0 <= d.rank < d.world:
        raise ValueError(f"distributed training: RANK {d.rank} is not in 0..WORLD_SIZE-1 ({d.world})")
    return d


def device_for(d: Dist, dev: torch.device) -> torch.device:
    """The device of this rank: ``cuda:LOCAL_RANK`` for CUDA with several processes, else ``dev``."""
    if dev.type == "cuda" and d.world > 1:
        return torch.device("cuda", d.local_rank)
    return dev


def init(d: Dist, dev: torch.device) -> bool:
    """Join the process group (gloo on the CPU, NCCL on CUDA) if ``world`` > 1 and it is not joined yet.
    Returns True when this call created it (and :func:`close` should end it)."""
    if d.world == 1 or tdist.is_initialized():
        return False
    if dev.type == "cuda":
        torch.cuda.set_device(dev)
    tdist.init_process_group(
        "nccl" if dev.type == "cuda" else "gloo",
        rank=d.rank,
        world_size=d.world,
        device_id=dev if dev.type == "cuda" else None,
    )
    return True


def close(created: bool) -> None:
    if created and tdist.is_initialized():
        tdist.destroy_process_group()


def wrap(model: torch.nn.Module, d: Dist, dev: torch.device) -> torch.nn.Module:
    """DistributedDataParallel around ``model`` when ``world`` > 1 (it broadcasts rank 0's weights). On CUDA
    the BatchNorm layers become SyncBatchNorm first (batch statistics over all ranks' images); on the CPU
    they stay per process (SyncBatchNorm has no CPU implementation), so a
    2-process CPU run normalises over half the images of a 1-process one."""
    if d.world == 1:
        return model
    if dev.type == "cuda":
        model = torch.nn.SyncBatchNorm.convert_sync_batchnorm(model)
        return torch.nn.parallel.DistributedDataParallel(model, device_ids=[dev.index], output_device=dev.index)
    return torch.nn.parallel.DistributedDataParallel(model)


def unwrap(model: torch.nn.Module) -> torch.nn.Module:
    return model.module if isinstance(model, torch.nn.parallel.DistributedDataParallel) else model


def mean_over_ranks(values: list[float], d: Dist, dev: torch.device) -> list[float]:
    """The mean of ``values`` over all ranks (one all-reduce); the values themselves for one process."""
    if d.world == 1:
        return values
    t = torch.tensor(values, dtype=torch.float64, device=dev)
    tdist.all_reduce(t)
    return (t / d.world).tolist()


def gather_rng(d: Dist, dev: torch.device) -> list:
    """Every rank's torch generator states (CPU, and CUDA on CUDA), in rank order: a collective call (every
    rank makes it); a checkpoint keeps them, so a resumed run draws the RPN / RoI samples it would have."""
    mine = [torch.get_rng_state()] + ([torch.cuda.get_rng_state(dev)] if dev.type == "cuda" else [])
    if d.world == 1:
        return [mine]
    out = [None] * d.world
    tdist.all_gather_object(out, mine)
    return out


def set_rng(states, d: Dist, dev: torch.device) -> bool:
    """Restore this rank's generators from :func:`gather_rng`'s list; False (nothing done) when the list
    is missing or of another world size."""
    if not states or len(states) != d.world:
        return False
    mine = states[d.rank]
    torch.set_rng_state(mine[0])
    if dev.type == "cuda" and len(mine) > 1:
        torch.cuda.set_rng_state(mine[1], dev)
    return True
