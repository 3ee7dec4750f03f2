"""The intrinsic motivation system: experts, splits, learning progress, preference, persistence."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from curiobot.services.motivation import Learner, LearnerFileError
from curiobot.services.motivation.core import MotivationCore
from curiobot.services.motivation.expert import Memory, predict
from curiobot.services.motivation.progress import ErrorHistory
from curiobot.shared.bins import MotorBins
from curiobot.shared.config import ConfigError, LeaveOneOutErrors, MotivationConfig, WorldConfig
from curiobot.shared.messages import Motor, Percept


def test_knn_expert_with_literal_exemplars():
    mem = Memory(2, 1)
    for x, y in [((0.0, 0.0), 0.0), ((1.0, 0.0), 1.0), ((0.0, 1.0), 2.0), ((1.0, 1.0), 3.0)]:
        mem.add(np.array(x, dtype=np.float32), np.array([y]))
    q = np.array([0.9, 0.1], dtype=np.float32)
    assert predict(mem, q, 1, False, np.zeros(1))[0] == pytest.approx(1.0)
    assert predict(mem, q, 4, False, np.zeros(1))[0] == pytest.approx(1.5)
    # distance weighting: (1, 0) -> 1 at 0.2236 and (1, 1) -> 3 at 0.8062 from (0.9, 0.2)
    q2 = np.array([0.9, 0.2], dtype=np.float32)
    w1, w2 = 1 / np.hypot(0.1, 0.2), 1 / np.hypot(0.1, 0.8)
    assert predict(mem, q2, 2, True, np.zeros(1))[0] == pytest.approx((w1 * 1 + w2 * 3) / (w1 + w2), rel=1e-4)
    assert predict(Memory(2, 1), q, 3, True, np.full(1, 0.5))[0] == 0.5


def test_predict_first_then_learn():
    learner = Learner(1, 1, MotivationConfig(k=1))
    first = learner.observe([0.3], [0.9])
    assert first.error == pytest.approx((0.9 - 0.5) ** 2)  # empty memory predicts 0.5
    again = learner.observe([0.3], [0.9])
    assert again.error == pytest.approx(0.0, abs=1e-12)


def test_split_cuts_the_dimension_the_output_depends_on_near_its_threshold():
    rng = np.random.default_rng(0)
    learner = Learner(4, 3, MotivationConfig(split_threshold=250))
    split = None
    for _ in range(260):
        x = rng.uniform(0, 1, 4)
        y = np.full(3, 0.2) + 0.05 * x[0] if x[2] < 0.6 else np.full(3, 0.8) - 0.05 * x[1]
        split = learner.observe(x, y).split
        if split:
            break
    assert split is not None and split.dim == 2 and split.value == pytest.approx(0.6, abs=0.03)
    low, high = learner.region(split.low), learner.region(split.high)
    assert low.upper[2] == high.lower[2] == split.value
    assert low.memory.n + high.memory.n == 251
    assert min(low.memory.n, high.memory.n) >= 0.2 * 251
    # points land on their side
    assert learner.region_of([0.5, 0.5, 0.59, 0.5]) == split.low
    assert learner.region_of([0.5, 0.5, 0.61, 0.5]) == split.high


def test_children_start_with_the_parents_error_history():
    rng = np.random.default_rng(1)
    learner = Learner(2, 1, MotivationConfig(split_threshold=50, split_histories="parent"))
    parent_errors = None
    for _ in range(200):
        x = rng.uniform(0, 1, 2)
        leaf = learner.leaf(x)
        before = list(leaf.history.errors)
        obs = learner.observe(x, [float(x[0] > 0.5)])
        if obs.split:
            parent_errors = before + [obs.error]
            break
    assert parent_errors is not None
    for child in (obs.split.low, obs.split.high):
        assert list(learner.region(child).history.errors) == parent_errors[-41:]
        assert learner.region(child).history.stats()[1] == pytest.approx(obs.lp)


def test_lp_is_positive_while_error_falls():
    h = ErrorHistory(theta=25, tau=15)
    for i in range(100):
        h.add(1.0 / (1 + 0.1 * i))
    mean, lp = h.stats()
    assert lp > 0.0 and mean == pytest.approx(np.mean([1.0 / (1 + 0.1 * i) for i in range(74, 100)]))


def test_lp_is_zero_when_error_is_flat_and_negative_when_it_rises():
    flat = ErrorHistory(25, 15, [0.3] * 60)
    assert flat.stats()[1] == pytest.approx(0.0, abs=1e-15)
    rising = ErrorHistory(25, 15, [0.01 * i for i in range(60)])
    assert rising.stats()[1] < 0.0
    young = ErrorHistory(25, 15, [1.0, 0.5, 0.1])
    assert young.stats()[1] == 0.0  # fewer than tau errors: no progress measured yet


def test_lp_averages_near_zero_on_pure_noise():
    rng = np.random.default_rng(2)
    learner = Learner(2, 3, MotivationConfig(split_threshold=250))
    lps = [learner.observe(rng.uniform(0, 1, 2), rng.uniform(0, 1, 3)).lp for _ in range(3000)]
    errors_scale = 0.5  # mean error of uniform noise in 3 dims is about 0.5
    assert abs(np.mean(lps[200:])) < 0.02 * errors_scale


def test_lp_of_a_learnable_stream_is_positive_then_fades():
    rng = np.random.default_rng(3)
    learner = Learner(1, 1, MotivationConfig(split_threshold=100000))
    lps = []
    for _ in range(1500):
        x = rng.uniform(0, 1)
        lps.append(learner.observe([x], [0.5 + 0.4 * np.sin(6 * x)]).lp)
    assert np.mean(lps[20:200]) > 0.0
    assert abs(np.mean(lps[1000:])) < 0.2 * np.mean(lps[20:200])


# --- the learner prefers what it can learn ------------------------------------------
NOISE, MASTERED, LEARNABLE = 0, 1, 2


def activity_output(activity: int, x: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Three synthetic activities: pure noise, a constant (mastered at once), a smooth map."""
    if activity == NOISE:
        return rng.uniform(0, 1, 3)
    if activity == MASTERED:
        return np.full(3, 0.2)
    return 0.5 + 0.4 * np.sin(np.pi * np.array([x[0] + x[1], 2 * x[0] - x[1], 3 * x[1]]))


def choose_greedily(score, seeds=range(10), steps=600, epsilon=0.2) -> np.ndarray:
    """A simple greedy chooser: the activity whose region scores best, epsilon-greedy.

    The sensorimotor point of activity a is (a / 2, x1, x2), so the learner may
    separate the activities by splitting the first dimension.
    """
    counts = np.zeros(3, dtype=int)
    for seed in seeds:
        rng = np.random.default_rng(seed)
        # IAC as published (DESIGN §6): children copy their parent's histories
        cfg = MotivationConfig(split_threshold=30, split_histories="parent")
        learner = Learner(3, 3, cfg, seed=seed)
        for _ in range(steps):
            xs = rng.uniform(0, 1, (3, 2))
            if rng.random() < epsilon:
                act = int(rng.integers(3))
            else:
                scores = np.array([score(learner.region(learner.region_of([a / 2, *xs[a]]))) for a in range(3)])
                act = int(rng.choice(np.flatnonzero(scores == scores.max())))
            counts[act] += 1
            learner.observe([act / 2, *xs[act]], activity_output(act, xs[act], rng))
    return counts / counts.sum()


def test_signed_lp_prefers_the_learnable_over_noise_and_the_mastered():
    share = choose_greedily(lambda region: region.history.stats()[1])
    assert share[LEARNABLE] > share[MASTERED] and share[LEARNABLE] > share[NOISE]
    assert share[LEARNABLE] > 0.45 and share[NOISE] < 0.2


def test_absolute_lp_would_be_drawn_to_noise():
    # The contrast that makes the signed form matter (DESIGN §6): |LP| chases noise.
    share = choose_greedily(lambda region: abs(region.history.stats()[1]))
    assert share[NOISE] > share[LEARNABLE]


# --- persistence -------------------------------------------------------------------
def _stream(seed: int, n: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = rng.uniform(0, 1, 5)
        yield x, np.array([x[0] > 0.4, np.sin(3 * x[1]), x[2] * x[3]], dtype=float) * 0.8 + 0.1


def test_save_load_continue_equals_never_stopping(tmp_path):
    data = list(_stream(4, 1200))
    cfg = MotivationConfig(split_threshold=60)
    straight = Learner(5, 3, cfg, seed=9)
    expected = [straight.observe(x, y) for x, y in data]
    first = Learner(5, 3, cfg, seed=9)
    for x, y in data[:700]:
        first.observe(x, y)
    first.save(tmp_path / "state.npz")
    resumed = Learner.load(tmp_path / "state.npz")
    got = [resumed.observe(x, y) for x, y in data[700:]]
    assert got == expected[700:]
    assert resumed.regions() == straight.regions()
    assert resumed.seed == 9 and resumed.cfg == cfg


def test_save_load_continue_equals_never_stopping_with_motor_bins(tmp_path):
    rng = np.random.default_rng(3)
    data = [(x, x[:2] * 0.5 + 0.25 * (x[2] > 0.5)) for x in rng.uniform(0, 1, (900, 5))]
    cfg, bins = MotivationConfig(split_threshold=60), MotorBins(offset=2)
    straight = Learner(5, 2, cfg, seed=1, bins=bins)
    expected = [straight.observe(x, y) for x, y in data]
    first = Learner(5, 2, cfg, seed=1, bins=bins)
    for x, y in data[:500]:
        first.observe(x, y)
    first.save(tmp_path / "state.npz")
    resumed = Learner.load(tmp_path / "state.npz")
    assert resumed.bins == bins
    assert [resumed.observe(x, y) for x, y in data[500:]] == expected[500:]
    assert resumed.regions() == straight.regions()


def test_lp_is_kept_per_motor_bin_and_children_inherit_every_bin():
    bins = MotorBins(offset=1)  # sm = [s, v, w, gripper]
    cfg = MotivationConfig(split_threshold=40, theta=3, tau=2, split_histories="parent")
    learner = Learner(4, 1, cfg, bins=bins)
    forward, backward = [0.5, 0.9, 0.5, 0.5], [0.5, 0.1, 0.5, 0.5]
    obs = [learner.observe(forward if i % 2 else backward, [0.2 if i % 2 else 0.8 * (i % 4 == 0)]) for i in range(30)]
    assert {o.bin for o in obs} == {bins.of(forward), bins.of(backward)}
    [leaf] = learner.leaves()
    fwd, bwd = leaf.bins[bins.of(forward)], leaf.bins[bins.of(backward)]
    assert list(fwd.errors) != list(bwd.errors)  # each bin has its own errors
    assert obs[-1].lp == fwd.stats()[1] if obs[-1].bin == bins.of(forward) else bwd.stats()[1]
    info = learner.regions()[0]
    assert len(info.bin_lp) == bins.count == 12
    rng = np.random.default_rng(0)
    while learner.region_count == 1:
        learner.observe([rng.uniform(), *forward[1:]], [0.5])
    for child in learner.leaves():
        assert list(child.bins[bins.of(backward)].errors) == list(bwd.errors)  # inherited, unchanged since


def test_a_version_1_learner_file_is_refused_naming_both_versions(tmp_path):
    import json

    learner = Learner(2, 1)
    learner.observe([0.1, 0.2], [0.3])
    learner.save(tmp_path / "new.npz")
    data = dict(np.load(tmp_path / "new.npz"))
    header = json.loads(bytes(data["header"]).decode())
    header["version"] = 1
    data["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / "old.npz", **data)
    with pytest.raises(LearnerFileError, match=r"version 1 .*reads 2") as err:
        Learner.load(tmp_path / "old.npz")
    assert "no motor bins" in str(err.value)


def test_corrupt_or_foreign_files_give_a_clear_error(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip at all")
    with pytest.raises(LearnerFileError, match="cannot read learner state"):
        Learner.load(bad)
    learner = Learner(2, 1)
    learner.observe([0.1, 0.2], [0.3])
    good = tmp_path / "good.npz"
    learner.save(good)
    data = dict(np.load(good))
    import json

    header = json.loads(bytes(data["header"]).decode())
    header["version"] = 99
    data["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / "future.npz", **data)
    with pytest.raises(LearnerFileError, match="version 99"):
        Learner.load(tmp_path / "future.npz")
    header["format"] = "something-else"
    data["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / "other.npz", **data)
    with pytest.raises(LearnerFileError, match="not a curiobot learner file"):
        Learner.load(tmp_path / "other.npz")
    with pytest.raises(LearnerFileError):
        Learner.load(tmp_path / "missing.npz")


def test_regions_list_boxes_counts_errors_and_lp():
    learner = Learner(2, 1, MotivationConfig(split_threshold=20))
    rng = np.random.default_rng(5)
    for _ in range(100):
        x = rng.uniform(0, 1, 2)
        learner.observe(x, [float(x[1] > 0.5)])
    regions = learner.regions()
    assert len(regions) == learner.region_count > 1
    assert sum(r.count for r in regions) == 100
    for r in regions:
        assert all(lo <= hi for lo, hi in zip(r.lower, r.upper)) and r.mean_error >= 0


# --- the core ----------------------------------------------------------------------------
def percept(t: int, v: float = 0.5) -> Percept:
    return Percept(t=t, s=(v,) * 25)


def test_core_learns_from_sm_t_minus_1_and_s_t():
    core = MotivationCore(MotivationConfig(), WorldConfig())
    [first] = core.on_percept(percept(0))
    assert first.region == -1  # nothing to learn from yet, but lock-step gets its answer
    core.on_motor(Motor(t=0, translational=0.5, rotational=0.0, gripper="close"))
    [second] = core.on_percept(percept(1, 0.7))
    assert second.region == 0 and second.error > 0 and second.t == 1
    assert core.learner.exemplar_count == 1
    x = core.learner.root.memory.x[0]
    assert x[25:].tolist() == pytest.approx([1.0, 0.5, 1.0])  # M(t-1) normalised
    assert core.on_percept(percept(1, 0.7)) == [second]  # re-published: same answer, no learning
    assert core.learner.exemplar_count == 1
    # over a network motor(1) may come after percept(2): the exemplar waits for it
    assert core.on_percept(percept(2)) == []
    [third] = core.on_motor(Motor(t=1, translational=0.0, rotational=0.0))
    assert third.t == 2 and third.region == 0 and core.learner.exemplar_count == 2
    # a motor that never comes (real time): the next percept flushes the step without an exemplar
    assert core.on_percept(percept(3)) == []
    [fourth] = core.on_percept(percept(4))
    assert (fourth.t, fourth.region) == (3, -1)
    assert core.learner.exemplar_count == 2


def test_a_cut_between_adjacent_float32_values_still_separates_them():
    # Two clusters one float32 ulp apart on dimension 0: the cut must fall between them.
    a = np.float32(0.3)
    b = np.nextafter(a, np.float32(1.0))
    learner = Learner(2, 1, MotivationConfig(split_threshold=19, min_child_fraction=0.2))
    split = None
    for i in range(20):
        x = a if i % 2 else b
        split = learner.observe([float(x), 0.5], [0.1 if i % 2 else 0.9]).split or split
    assert split is not None and split.dim == 0
    low, high = learner.region(split.low), learner.region(split.high)
    assert low.memory.n == high.memory.n == 10
    assert learner.region_of([float(a), 0.5]) == split.low
    assert learner.region_of([float(b), 0.5]) == split.high


def test_a_cell_expert_predicts_a_bin_from_its_own_exemplars_and_the_leaf_until_it_has_k():
    bins = MotorBins(translational=3, rotational=1, gripper=False, offset=2)  # SM = [x1, x2, v, w, g]
    leaf_cfg = MotivationConfig(split_threshold=1000, k=3)
    cell_cfg = MotivationConfig(split_threshold=1000, k=3, expert="cell")
    learners = {name: Learner(5, 2, cfg, bins=bins) for name, cfg in (("leaf", leaf_cfg), ("cell", cell_cfg))}
    rng = np.random.default_rng(0)
    for _ in range(20):  # bin 1 (v in [1/3, 2/3)) gives 0, just below the edge
        x = rng.uniform(0, 1, 2)
        for learner in learners.values():
            learner.observe([*x, 0.65, 0.5, 0.5], [0.0, 0.0])
    query = np.array([0.5, 0.5, 0.67, 0.5, 0.5])  # bin 2, just above the edge
    for learner in learners.values():  # two exemplars of bin 2, fewer than k: the whole leaf
        for x in ((0.2, 0.2), (0.8, 0.8)):
            learner.observe([*x, 0.95, 0.5, 0.5], [1.0, 1.0])
    assert np.allclose(learners["cell"].predict(query), learners["leaf"].predict(query))
    for learner in learners.values():
        learner.observe([0.5, 0.8, 0.95, 0.5, 0.5], [1.0, 1.0])
    assert np.allclose(learners["cell"].predict(query), [1.0, 1.0])  # bin 2's own outcomes
    assert np.all(learners["leaf"].predict(query) < 0.5)  # the neighbours across the edge win
    with pytest.raises(ConfigError, match="loo"):
        MotivationConfig(expert="cell", errors=LeaveOneOutErrors())
    with pytest.raises(ConfigError, match="expert"):
        MotivationConfig(expert="region")


def test_a_version_2_learner_file_with_its_histories_in_the_header_loads_and_continues_exactly(tmp_path):
    # version 3 keeps the error histories in one array; a version 2 file (a run directory of an
    # earlier curiobot) had them in the JSON header, node by node, and still resumes
    import json

    rng = np.random.default_rng(4)
    data = [(x, x[:1] * 0.5 + 0.2 * (x[1] > 0.5)) for x in rng.uniform(0, 1, (500, 4))]
    cfg = MotivationConfig(split_threshold=40)
    straight = Learner(4, 1, cfg, seed=1, bins=MotorBins(offset=1))
    expected = [straight.observe(x, y) for x, y in data]
    first = Learner(4, 1, cfg, seed=1, bins=MotorBins(offset=1))
    for x, y in data[:300]:
        first.observe(x, y)
    first.save(tmp_path / "v3.npz")
    arrays = dict(np.load(tmp_path / "v3.npz"))
    header = json.loads(bytes(arrays["header"]).decode())
    assert header["version"] == 3 and len(header["nodes"]) > 1
    flat, ends = arrays.pop("errors"), np.cumsum(arrays.pop("error_counts"))
    cuts = [flat[a:b].tolist() for a, b in zip([0, *ends[:-1]], ends)]
    per_node = 1 + len(header["nodes"][0]["bin_seen"])
    for i, node in enumerate(header["nodes"]):
        node["errors"], node["bin_errors"] = cuts[i * per_node], cuts[i * per_node + 1 : (i + 1) * per_node]
    header["version"] = 2
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / "v2.npz", **arrays)
    resumed = Learner.load(tmp_path / "v2.npz")
    assert [resumed.observe(x, y) for x, y in data[300:]] == expected[300:]
    arrays = dict(np.load(tmp_path / "v3.npz"))
    arrays["error_counts"] = arrays["error_counts"][:-1]  # a history short: refused, not misread
    np.savez(tmp_path / "torn.npz", **arrays)
    with pytest.raises(LearnerFileError, match="do not match the tree"):
        Learner.load(tmp_path / "torn.npz")


@pytest.mark.parametrize(
    "sm,s,words",
    [
        ([0.5] * 27 + [1.5], [0.5] * 25, "sm[27] = 1.5 is outside [0, 1]"),
        ([0.5] * 28, [0.5] * 24 + [-0.1], "s[24] = -0.1 is outside [0, 1]"),
        ([math.nan] + [0.5] * 27, [0.5] * 25, "sm[0] = nan is not a finite number"),
        ([0.5] * 28, [math.inf] + [0.5] * 24, "s[0] = inf is not a finite number"),
        ([0.5] * 27, [0.5] * 25, "sm must hold 28 values, not 27"),
    ],
)
def test_bad_input_to_the_learner_is_a_clear_error_and_teaches_it_nothing(sm, s, words):
    learner = Learner(28, 25)
    with pytest.raises(ValueError, match=re.escape(words)):
        learner.observe(sm, s)
    assert learner.steps == 0 and learner.root.mem.n == 0
    if len(sm) == 28 and len(s) == 25 and "s[" not in words:
        with pytest.raises(ValueError, match=re.escape(words)):
            learner.predict(sm)
