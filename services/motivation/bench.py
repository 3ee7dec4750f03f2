"""``curiobot bench learner``: per-step cost against memory size, memory per exemplar.

The learner only ever searches one leaf (at most split_threshold + 1 exemplars), so a
step should cost about the same at 1,000 and at 100,000 exemplars. The stream is a
synthetic 28-d -> 25-d map with structure on a few dimensions (so the space splits
as the robot's does) plus noise.
"""

from __future__ import annotations

import time
import tracemalloc

import numpy as np

from curiobot.services.motivation.expert import predict
from curiobot.services.motivation.learner import Learner
from curiobot.shared.bins import motor_bins
from curiobot.shared.config import MotivationConfig, deploy_file
from curiobot.shared.loading import load_run_config


def synthetic(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    x = rng.uniform(0, 1, (n, 28))
    base = 0.5 + 0.3 * np.sin(3 * x[:, :25] + 2 * x[:, 25:26])
    y = np.where(x[:, 26:27] > 0.5, base, 1.0 - base) + rng.normal(0, 0.02, (n, 25))
    return x, np.clip(y, 0, 1)


def step_cost(learner: Learner, x: np.ndarray, y: np.ndarray) -> float:
    start = time.perf_counter()
    for xi, yi in zip(x, y):
        learner.observe(xi, yi)
    return (time.perf_counter() - start) / len(x)


def bench_learner(args) -> dict:
    """The figures with the default motivation, then the step cost and memory again with
    deploy/overlays/curious.toml's (trend LP keeps up to its window of errors a cell, an expert
    per cell), its keys prefixed ``curious_``."""
    rng = np.random.default_rng(0)
    out = _costs(MotivationConfig(), rng, args.steps or 2_000)
    out.update(_knn_search_choice(rng))
    curious = load_run_config([deploy_file("curious", "overlays")]).motivation
    for key, value in _costs(curious, np.random.default_rng(0), args.steps or 2_000).items():
        if not key.startswith("regions_at"):
            out[f"curious_{key}"] = value
    return out


def _costs(cfg: MotivationConfig, rng: np.random.Generator, probe: int) -> dict:
    """The step cost at 1k, 10k and 100k exemplars and the bytes an exemplar under ``cfg``."""
    sizes = (1_000, 10_000, 100_000)
    learner = Learner(28, 25, cfg, seed=0, bins=motor_bins(cfg))
    out: dict = {}
    filled = 0
    for size in sizes:
        x, y = synthetic(rng, size - filled)
        for xi, yi in zip(x, y):
            learner.observe(xi, yi)
        filled = size
        px, py = synthetic(rng, probe)
        out[f"us_per_step_at_{size}"] = round(1e6 * step_cost(learner, px, py), 1)
        filled += probe
        out[f"regions_at_{size}"] = learner.region_count
    out["cost_ratio_100k_vs_1k"] = round(out["us_per_step_at_100000"] / out["us_per_step_at_1000"], 2)
    out["array_bytes_per_exemplar"] = round(learner.memory_bytes() / learner.exemplar_count, 1)
    out["traced_bytes_per_exemplar"] = round(_traced_bytes_per_exemplar(rng, cfg), 1)
    return out


def _traced_bytes_per_exemplar(rng: np.random.Generator, cfg: MotivationConfig, n: int = 20_000) -> float:
    """Everything the learner allocates (arrays, tree nodes, histories) per exemplar."""
    x, y = synthetic(rng, n)
    tracemalloc.start()
    learner = Learner(28, 25, cfg, seed=1, bins=motor_bins(cfg))
    base = tracemalloc.get_traced_memory()[0]
    for xi, yi in zip(x, y):
        learner.observe(xi, yi)
    used = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    return used / learner.exemplar_count


def _knn_search_choice(rng: np.random.Generator, leaf: int = 251, queries: int = 2_000) -> dict:
    """Exact search vs a scipy KD-tree at a full leaf: the tree must be rebuilt per insertion."""
    from scipy.spatial import cKDTree  # heavy (~0.2 s) and only this comparison needs it

    learner = Learner(28, 25, MotivationConfig(split_threshold=10**9), seed=2)
    x, y = synthetic(rng, leaf)
    for xi, yi in zip(x, y):
        learner.observe(xi, yi)
    mem = learner.root.mem
    qs = rng.uniform(0, 1, (queries, 28)).astype(np.float32)
    start = time.perf_counter()
    for q in qs:
        predict(mem, q, 3, True, learner._default)
    exact = (time.perf_counter() - start) / queries
    start = time.perf_counter()
    for q in qs:
        tree = cKDTree(mem.x[: mem.n])
        tree.query(q, k=3)
    kdtree = (time.perf_counter() - start) / queries
    return {"exact_search_us_at_leaf": round(1e6 * exact, 1), "kdtree_build_query_us_at_leaf": round(1e6 * kdtree, 1)}
