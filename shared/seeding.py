"""Per-service random generators derived from one run seed (SeedSequence.spawn).

The order of the names decides which child each service gets; the program passes its
registry's order (``curiobot.registry.SEEDED``), so a run seed means the same draws
in every entry point.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def service_seeds(seed: int, names: Sequence[str]) -> dict[str, np.random.SeedSequence]:
    """One independent seed sequence per named service, stable for a given run seed and order."""
    children = np.random.SeedSequence(seed).spawn(len(names))
    return dict(zip(names, children))
