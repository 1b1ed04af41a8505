"""Which training items each epoch sees: fresh, without replacement, and the same whatever the loader workers.

An epoch of ``length`` items takes the next ``length`` positions of an endless stream made of one seeded random
permutation of all ``n_items`` after another (permutation p is seeded by (seed, p)). So consecutive epochs see
different items, no item comes back before every other item has been seen once, and ``length = n_items`` is a
plain permutation per epoch (the paper's "N epochs over the data"). The sampler runs in the main process and
yields keys ``epoch * n_items + item``; the dataset splits a key back into (epoch, item) and seeds its random
draws (augmentation angle, label subset) from (seed, epoch, item), never from the worker's torch seed.

Under DDP (``world`` ranks) the epoch's ``length`` items are the same stream, dealt out: rank r takes positions
r, r + world, r + 2 world, ... (``length // world`` of them, so every rank runs as many steps). The ranks' items
are disjoint and each rank's share depends only on (seed, epoch, rank, world). With ``steps_per_epoch: 0`` (the
paper profile) their union is the single-device epoch, one permutation (up to ``length % world`` dropped); with
``steps_per_epoch`` set, every rank takes that many batches, so an epoch holds ``world`` times more items and
results depend on the world size (through that and through the global batch of ``world x batch_size``).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from torch.utils.data import Sampler


class EpochSampler(Sampler[int]):
    def __init__(self, n_items: int, length: int, seed: int, rank: int = 0, world: int = 1):
        if n_items < 1 or length < 1:
            raise ValueError(f"EpochSampler needs n_items >= 1 and length >= 1 (got {n_items}, {length})")
        if not 0 <= rank < world or length < world:
            raise ValueError(f"EpochSampler needs 0 <= rank < world <= length (got rank {rank}, world {world}, "
                             f"length {length})")
        self.n_items, self.length, self.seed = n_items, length, seed
        self.rank, self.world = rank, world
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        """Lightning calls this before every training epoch; iterating without it advances the epoch itself."""
        self.epoch = epoch

    def items_of(self, epoch: int) -> np.ndarray:
        """The item ids of one epoch (over all ranks), in order."""
        start = epoch * self.length
        first, last = start // self.n_items, (start + self.length - 1) // self.n_items
        stream = np.concatenate([np.random.default_rng([self.seed, p]).permutation(self.n_items)
                                 for p in range(first, last + 1)])
        offset = start - first * self.n_items
        return stream[offset:offset + self.length]

    def rank_items(self, epoch: int) -> np.ndarray:
        """This rank's share of the epoch's items, in order."""
        return self.items_of(epoch)[self.rank::self.world][:len(self)]

    def __iter__(self) -> Iterator[int]:
        epoch = self.epoch
        self.epoch += 1
        return iter((epoch * self.n_items + self.rank_items(epoch)).tolist())

    def __len__(self) -> int:
        return self.length // self.world


def split_key(key: int, n_items: int) -> tuple[int, int]:
    """(epoch, item) of a sampler key; a plain index (< n_items) is epoch 0."""
    return divmod(int(key), n_items)
