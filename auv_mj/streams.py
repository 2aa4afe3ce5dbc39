"""The named random streams of a run, all derived from its seed.

A leaf like :mod:`auv_mj.limits` (numpy only), so that both the scenario layer (the draws
of ``randomize``, before validation) and the physics (sensor noise, current, sea state)
take their streams from the same construction.
"""

from __future__ import annotations

import zlib

import numpy as np


class RandomStreams:
    """Every random stream of a run, derived from one seed, named and independent.

    ``stream(name)`` returns a generator on the child ``SeedSequence(seed,
    spawn_key=(crc32(name),))``: the same construction ``SeedSequence.spawn`` uses for its
    children, keyed by a stable hash of the name instead of the spawn order, so adding a
    stream never changes another one. Asking twice for a name gives two generators in the
    same state.
    """

    def __init__(self, seed: int) -> None:
        self.seed = int(seed)

    def seed_sequence(self, name: str) -> np.random.SeedSequence:
        """The child seed sequence of ``name``."""
        return np.random.SeedSequence(self.seed, spawn_key=(zlib.crc32(name.encode()),))

    def stream(self, name: str) -> np.random.Generator:
        """A fresh generator for the stream ``name`` (PCG64)."""
        return np.random.Generator(np.random.PCG64(self.seed_sequence(name)))
