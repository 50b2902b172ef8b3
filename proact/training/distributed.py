"""Per-rank randomness of a distributed (DDP) run.

Lightning seeds every process with the same global seed (``seed_everything`` in the launcher,
``reset_seed`` again when the process group starts), so without this every rank would draw
the same flow times, noise, audio augmentation and dropout masks: the extra ranks would add
data but no new noise samples. :class:`RankSeed` re-seeds rank ``r`` with ``seed + r`` once
the process group exists. The weights are built before that, from the shared seed, so the
ranks start identical (DDP broadcasts rank 0's anyway), and the data order is not touched:
:class:`proact.data.datamodule.WindowSampler` draws from its own generator, identical on
every rank, and Lightning's distributed sampler splits that one list between the ranks.

A single-process run is left exactly as it was (no re-seed), so its weights and losses do
not change.
"""

from __future__ import annotations

import os

import lightning as L


def rank_seed(seed: int, global_rank: int) -> int:
    """The seed of rank ``global_rank`` in a run seeded ``seed``."""
    return int(seed) + int(global_rank)


class RankSeed(L.Callback):
    """Seeds each process of a multi-process run with :func:`rank_seed` (``seed + rank``).

    ``setup`` runs after the strategy set up the process group (and after Lightning's own
    ``reset_seed``), before the first batch; with ``world_size == 1`` it does nothing.
    """

    def __init__(self, seed: int) -> None:
        self.seed = int(seed)
        self.applied: int | None = None

    def setup(self, trainer: L.Trainer, pl_module: L.LightningModule, stage: str) -> None:
        if trainer.world_size <= 1:
            return
        self.applied = rank_seed(self.seed, trainer.global_rank)
        # seed_everything also writes PL_GLOBAL_SEED, which Lightning reads afterwards as the
        # seed of its DistributedSampler: a per-rank value there would give each rank its own
        # permutation of the epoch, so ranks would share windows and miss others. Keep it global.
        shared = os.environ.get("PL_GLOBAL_SEED")
        L.seed_everything(self.applied, workers=True, verbose=False)
        if shared is None:
            os.environ.pop("PL_GLOBAL_SEED", None)
        else:
            os.environ["PL_GLOBAL_SEED"] = shared
