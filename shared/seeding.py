"""Per-service random generators derived from one run seed (SeedSequence.spawn)."""

from __future__ import annotations

import numpy as np

SERVICE_ORDER = ("world", "fusion", "motivation", "rewards", "action", "tutor")


def service_seeds(seed: int) -> dict[str, np.random.SeedSequence]:
    """One independent seed sequence per service, stable for a given run seed."""
    children = np.random.SeedSequence(seed).spawn(len(SERVICE_ORDER))
    return dict(zip(SERVICE_ORDER, children))


def generator(seed: int, service: str) -> np.random.Generator:
    """The seeded generator a service core owns."""
    return np.random.default_rng(service_seeds(seed)[service])
