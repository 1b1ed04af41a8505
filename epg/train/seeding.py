"""One seeding call for every stage that builds a net (python, numpy, torch and Lightning's workers)."""

from __future__ import annotations

import lightning as L


def seed_everything(seed: int) -> None:
    """Seed python, numpy and torch (call before building a net, so that its initial weights are reproducible)."""
    L.seed_everything(seed, workers=True, verbose=False)
