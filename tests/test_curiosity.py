"""Curiosity's measures: robust LP by hand, and the three-activity test (noise, mastered, learnable)."""

from __future__ import annotations

import dataclasses
from typing import ClassVar, Literal

import numpy as np
import pytest

from curiobot.benchmarks.activities import run
from curiobot.services.motivation import Learner
from curiobot.services.motivation.expert import Memory, loo_errors, predict
from curiobot.services.motivation.progress import ErrorHistory, PaperLP, RobustLP, TrendLP
from curiobot.shared.bins import MotorBins
from curiobot.shared.config import ConfigError, LeaveOneOutErrors, MotivationConfig, RobustProgress, TrendProgress
from curiobot.shared.loading import configured, load_run_config


def history(errors) -> ErrorHistory:
    h = ErrorHistory(25, 15)
    for e in errors:
        h.add(float(e))
    return h


def test_robust_lp_counts_a_clear_fall_of_the_error_and_not_noise():
    rng = np.random.default_rng(0)
    robust = RobustLP(z=1.0, optimism=0.0)
    falling = history(np.linspace(1.0, 0.2, 41) + rng.normal(0, 0.02, 41))
    assert robust(falling)[1] > 0.2
    noisy = [robust(history(rng.uniform(0, 1, 41)))[1] for _ in range(200)]
    assert np.mean([v == 0.0 for v in noisy]) > 0.8  # fluctuation in noise counts as no progress
    assert PaperLP()(history(rng.uniform(0, 1, 41)))[1] != 0.0  # where the signed LP sees some


def test_the_exploration_bonus_decays_with_visits_and_a_new_cell_is_worth_the_prior():
    robust = RobustLP(z=1.0, optimism=0.04)
    assert robust(ErrorHistory(25, 15))[1] == robust.prior == 0.04
    mastered = history([0.0] * 99)  # perfectly predicted, tried 99 times
    assert robust(mastered)[1] == pytest.approx(0.04 / 10)
    assert PaperLP()(mastered)[1] == 0.0 and PaperLP().prior == 0.0


@pytest.mark.parametrize(
    "cfg",
    [
        MotivationConfig(split_threshold=60, progress=RobustProgress()),
        MotivationConfig(split_threshold=60, progress=TrendProgress(window=120)),
        MotivationConfig(split_threshold=60, errors=LeaveOneOutErrors(sample=8)),
        MotivationConfig(split_threshold=60, split_histories="own"),
        MotivationConfig(split_threshold=60, split_histories="held"),
        MotivationConfig(split_threshold=60, expert="cell"),
        MotivationConfig(split_threshold=60, progress=TrendProgress(window=120), expert="cell"),
    ],
    ids=["robust", "trend", "loo", "own", "held", "cell", "trend-cell"],
)
def test_save_load_continue_is_bit_exact(tmp_path, cfg):
    rng = np.random.default_rng(2)
    data = [(x, x[:2] * 0.5 + 0.2 * (x[2] > 0.5)) for x in rng.uniform(0, 1, (700, 5))]
    straight = Learner(5, 2, cfg, seed=1, bins=MotorBins(offset=2))
    expected = [straight.observe(x, y) for x, y in data]
    if isinstance(cfg.progress, TrendProgress):  # a trend cell keeps more than the paper's windows of errors
        assert max(len(r.history.errors) for r in straight.leaves()) > 41
    first = Learner(5, 2, cfg, seed=1, bins=MotorBins(offset=2))
    for x, y in data[:400]:
        first.observe(x, y)
    first.save(tmp_path / "state.npz")
    resumed = Learner.load(tmp_path / "state.npz")
    assert [resumed.observe(x, y) for x, y in data[400:]] == expected[400:]


@pytest.mark.parametrize("weighted", [True, False])
def test_leave_one_out_errors_are_each_exemplars_error_predicted_from_the_others(weighted):
    rng = np.random.default_rng(4)
    default = np.full(2, 0.5)
    for n in (1, 2, 3, 4, 30):
        mem = Memory(5, 2)
        for _ in range(n):
            mem.add(rng.uniform(0, 1, 5).astype(np.float32), rng.uniform(0, 1, 2))
        by_hand = []
        for i in range(n):
            others = Memory.from_arrays(np.delete(mem.x[:n], i, 0), np.delete(mem.y[:n], i, 0))
            diff = mem.y[i].astype(np.float64) - predict(others, mem.x[i], 3, weighted, default)
            by_hand.append(diff @ diff)
        got = loo_errors(mem, np.arange(n), 3, weighted, default)
        np.testing.assert_allclose(got, by_hand, rtol=1e-5, atol=1e-9)  # float32 distances


def test_the_loo_series_falls_on_the_learnable_and_stays_flat_on_noise_and_the_mastered():
    # errors kind "loo": a cell's errors are its expert's leave-one-out errors on its own
    # exemplars, re-measured after each one; competence that grows shows as a fall
    cfg = MotivationConfig(split_threshold=1000, errors=LeaveOneOutErrors())
    rng = np.random.default_rng(5)
    series = {}
    for name, f in (
        ("noise", lambda x: rng.uniform(0, 1, 2)),
        ("mastered", lambda x: np.array([0.5, 0.5])),
        ("learnable", lambda x: 0.5 + 0.4 * np.array([np.sin(2 * np.pi * x[0]), np.cos(3 * x[1])])),
    ):
        learner = Learner(5, 2, cfg, seed=0)
        series[name] = [learner.observe(x, f(x)).mean_error for x in rng.uniform(0, 1, (400, 5))]
    early, late = (lambda s: np.mean(s[30:80])), (lambda s: np.mean(s[-50:]))
    assert late(series["learnable"]) < 0.5 * early(series["learnable"])
    assert late(series["mastered"]) == early(series["mastered"]) == 0.0
    assert abs(late(series["noise"]) - early(series["noise"])) < 0.15 * early(series["noise"])


@pytest.mark.parametrize("mode", ["parent", "own", "held"])
def test_a_new_leaf_takes_its_parents_histories_or_its_own_exemplars_errors(mode):
    cfg = MotivationConfig(split_threshold=40, split_histories=mode)
    learner = Learner(5, 2, cfg, seed=0, bins=MotorBins(offset=2))
    rng = np.random.default_rng(7)
    arrived = []  # (sm, bin, error) of every exemplar, in order
    for x in rng.uniform(0, 1, (41, 5)):
        obs = learner.observe(x, np.array([x[0] > 0.5, x[1]], dtype=float))
        arrived.append((x, obs.bin, obs.error))
    assert obs.split is not None  # the 41st exemplar cut the root
    root = learner.region(0)
    for child in (learner.region(obs.split.low), learner.region(obs.split.high)):
        mine = [(b, e) for x, b, e in arrived if learner.region_of(x) == child.id]
        assert child.mem.n == len(mine)
        if mode == "parent":
            assert list(child.history.errors) == list(root.history.errors)
            assert child.history.seen == 41
        else:
            assert list(child.history.errors) == [e for _, e in mine][-child.history.size :]
            for b, history in enumerate(child.bins):
                assert list(history.errors) == [e for bb, e in mine if bb == b][-history.size :]
                assert history.seen == sum(bb == b for bb, _ in mine)
                # held: worth the parent's value until it is tried again; own: its own
                expected = learner.progress(root.bins[b]) if mode == "held" else learner.progress(history)
                assert learner.value(history) == expected


def test_full_windows_hold_lp_at_0_until_both_windows_are_full():
    errors = [3.0] + [0.01] * 40  # an empty expert's guess, then a learnt cell
    partial, full = PaperLP(), PaperLP(full_windows=True)
    assert partial(history(errors[:20]))[1] > 0.4  # the first error still in the past window
    assert full(history(errors[:20]))[1] == 0.0 and full(history(errors[:40]))[1] == 0.0
    assert full(history(errors))[1] == partial(history(errors))[1]
    with pytest.raises(ConfigError, match="full_windows"):  # the old form's value, converted
        configured(MotivationConfig(), {"lp_windows": "half"})


@pytest.mark.parametrize("mode", ["parent", "own", "held"])
def test_action_selections_mirror_holds_the_learners_values_after_every_split(mode):
    from curiobot.services.action.mirror import RegionMirror
    from curiobot.shared import codec
    from curiobot.shared.messages import Learning

    cfg = MotivationConfig(split_threshold=30, split_histories=mode)
    bins = MotorBins(offset=2)
    learner = Learner(5, 2, cfg, seed=0, bins=bins)
    mirror = RegionMirror(sm_dim=5, bins=bins, prior=learner.progress.prior)
    rng = np.random.default_rng(8)
    splits = 0
    for t, x in enumerate(rng.uniform(0, 1, (400, 5))):
        obs = learner.observe(x, np.array([x[0] > 0.5, x[2] * x[3]], dtype=float))
        msg = Learning(
            t, obs.region, obs.error, obs.mean_error, obs.lp, learner.region_count, obs.split, obs.bin, obs.seen
        )
        mirror.on_learning(codec.decode(Learning, codec.encode(msg)))  # as it travels
        splits += obs.split is not None
        for r in learner.regions():
            for b in range(bins.count):
                assert mirror.lp.get((r.id, b), mirror.prior) == r.bin_lp[b], (t, r.id, b)
                assert mirror.seen.get((r.id, b), 0) == r.bin_seen[b], (t, r.id, b)
    assert splits >= 5 and not mirror.stale


def test_unknown_split_histories_are_a_config_error():
    with pytest.raises(ConfigError, match="split_histories"):
        MotivationConfig(split_histories="grandparent")


def test_unknown_error_series_and_a_tiny_loo_sample_are_config_errors():
    with pytest.raises(ConfigError, match=r"\[motivation.errors\] kind = 'future': must be 'arrival' or 'loo'"):
        configured(MotivationConfig(), {"errors": "future"})
    with pytest.raises(ConfigError, match=r"\[motivation.errors\] sample = 1"):
        LeaveOneOutErrors(sample=1)
    with pytest.raises(ConfigError, match="sample = 1"):  # the old flat form, converted
        configured(MotivationConfig(), {"lp_errors": "loo", "loo_sample": 1})


def test_an_unknown_progress_measure_is_a_config_error():
    with pytest.raises(ConfigError, match=r"\[motivation.progress\] kind = 'absolute'"):
        configured(MotivationConfig(), {"progress": "absolute"})
    with pytest.raises(ConfigError, match="must be a table"):
        MotivationConfig(progress="trend")  # type: ignore[arg-type]


BASE = MotivationConfig(split_threshold=100, split_histories="parent")  # as these were measured


def test_a_random_chooser_spreads_its_choices_evenly():
    r = run(BASE, steps=1500, seed=3, chooser="random")
    assert all(abs(s - 1 / 3) < 0.05 for s in r.shares)


def test_signed_lp_avoids_the_noise_but_robust_lp_does_not_tell_it_from_the_learnable():
    # the measured behaviour of both (docs/results/three-activity), so a change shows up here
    paper = [run(BASE, steps=2000, seed=s) for s in (100, 101)]
    held = [run(dataclasses.replace(BASE, split_histories="held"), steps=2000, seed=s) for s in (100, 101)]
    assert all(r.shares[0] <= 0.15 for r in paper + held)
    robust = [run(dataclasses.replace(BASE, progress=RobustProgress()), steps=2000, seed=s) for s in (100, 101)]
    assert all(r.shares[0] > 0.15 for r in robust)


def long_history(errors) -> ErrorHistory:
    h = ErrorHistory(25, 15, keep=200)
    for e in errors:
        h.add(float(e))
    return h


def test_trend_lp_sees_a_slow_fall_that_two_short_windows_miss_and_not_noise_or_the_mastered():
    rng = np.random.default_rng(0)
    trend = TrendLP(z=1.0, optimism=0.0, window=200)
    # a slow learner: the error falls by 0.1 over 200 errors, under noise 100 times its step
    slows = [np.linspace(0.3, 0.2, 200) + rng.normal(0, 0.05, 200) for _ in range(200)]
    robust = RobustLP(z=1.0, optimism=0.0)
    seen_by_trend = np.mean([trend(long_history(s))[1] > 0 for s in slows])
    seen_by_windows = np.mean([robust(history(s[-41:]))[1] > 0 for s in slows])  # two 26-error windows
    assert seen_by_trend > 0.95 and seen_by_windows < 0.5
    noisy = [trend(long_history(rng.uniform(0, 1, 200)))[1] for _ in range(200)]
    assert np.mean([v == 0.0 for v in noisy]) > 0.8
    mastered = TrendLP(z=1.0, optimism=0.04, window=200)
    assert mastered(long_history([0.0] * 199))[1] == pytest.approx(0.04 / 200**0.5)
    assert mastered(ErrorHistory(25, 15, keep=200))[1] == mastered.prior == 0.04


def test_absolute_trend_lp_counts_a_rise_as_well_as_a_fall_and_still_not_noise():
    rng = np.random.default_rng(6)
    fall, rise = TrendLP(z=1.0, optimism=0.0), TrendLP(z=1.0, optimism=0.0, absolute=True)
    rising = long_history(np.linspace(0.2, 0.6, 200) + rng.normal(0, 0.02, 200))
    assert fall(rising)[1] == 0.0 and rise(rising)[1] > 0.3
    falling = long_history(np.linspace(0.6, 0.2, 200) + rng.normal(0, 0.02, 200))
    assert rise(falling)[1] == pytest.approx(fall(falling)[1])
    noisy = [rise(long_history(rng.uniform(0, 1, 200)))[1] for _ in range(200)]
    assert np.mean([v == 0.0 for v in noisy]) > 0.6  # two-sided: a little more noise passes


def test_a_trend_window_below_ten_errors_is_a_config_error():
    with pytest.raises(ConfigError, match=r"\[motivation.progress\] window = 3"):
        TrendProgress(window=3)
    with pytest.raises(ConfigError, match="window = 3"):
        configured(MotivationConfig(), {"progress": "trend", "trend_window": 3})


def test_trend_lp_prefers_the_learnable_over_noise_and_the_mastered():
    # docs/results/three-activity: chosen on seeds 100-109, these are the bench's seeds
    trend = [run(dataclasses.replace(BASE, progress=TrendProgress()), steps=3000, seed=s) for s in (0, 1, 2)]
    assert np.mean([r.shares[2] for r in trend]) >= 0.6
    assert all(r.shares[0] <= 0.15 for r in trend)


def test_an_expert_per_cell_frees_the_learnable_activity_from_a_leaf_that_straddles_its_edge():
    # docs/results/three-activity: the two seeds that made trend LP's mean test error worse than
    # random's. With one expert per leaf, seed 4's mastered cell keeps its early fall (its first
    # neighbours came from the other activities) and takes 98% of the choices; in seed 7 a leaf
    # cut at v = 0.74, not at the activity's edge 2/3, predicts the learnable corner from the
    # mastered activity's outcomes. An expert per (leaf, bin) predicts each from its own.
    trend = dataclasses.replace(BASE, progress=TrendProgress())
    cell = dataclasses.replace(trend, expert="cell")
    for seed in (4, 7):
        leaf_run, cell_run = run(trend, steps=3000, seed=seed), run(cell, steps=3000, seed=seed)
        chance = run(cell, steps=3000, seed=seed, chooser="random")
        assert leaf_run.test_error > 5 * chance.test_error
        assert cell_run.shares[2] >= 0.6 and cell_run.test_error < 1.5 * chance.test_error


def test_the_curious_overlay_prefers_the_learnable_and_learns_it_better_than_chance():
    # deploy/overlays/curious.toml's motivation (trend LP, held histories, an expert per cell),
    # the configuration the results pages reports on the robot too: on the three-activity test
    # the learnable activity takes most of the choices, noise few, and the learnt map's mean
    # test error is below a random chooser's with as many samples (seeds 0-9 of the bench's 0-19)
    cfg = dataclasses.replace(load_run_config(["deploy/overlays/curious.toml"]).motivation, split_threshold=100)
    curious = [run(cfg, steps=3000, seed=s) for s in range(10)]
    chance = [run(cfg, steps=3000, seed=s, chooser="random") for s in range(10)]
    shares = np.mean([r.shares for r in curious], axis=0)
    assert shares[2] >= 0.6 and shares[0] <= 0.15
    assert np.mean([r.test_error for r in curious]) < np.mean([r.test_error for r in chance])


def test_a_progress_measure_added_as_the_guide_walks_it_is_loaded_and_learnt_with(monkeypatch):
    """The guide's walk, "Add a progress measure" (contributing.md): a table of its own in the union of
    ``[motivation.progress]``'s kinds (here patched in, as editing ``ProgressSettings`` would)
    and one row in ``MEASURES``; the loader then takes ``progress = "mine"`` with its settings,
    refuses what it does not take, and the learner values cells with it."""
    import typing
    from dataclasses import dataclass

    from curiobot.services.motivation import progress
    from curiobot.shared import config
    from curiobot.shared.config import check_settings, span

    @dataclass(frozen=True)
    class MineProgress:
        SECTION: ClassVar[str] = "motivation.progress"
        kind: Literal["mine"] = "mine"
        bonus: float = span(0.5, 0.0, 10.0)

        def __post_init__(self) -> None:
            check_settings(self)

    @dataclass(frozen=True)
    class Mine:
        bonus: float
        prior: float = 0.0
        keep: int = 0

        def __call__(self, history: ErrorHistory) -> tuple[float, float]:
            return history.stats()[0], self.bonus

    hints = dict(typing.get_type_hints(MotivationConfig))
    hints["progress"] = hints["progress"] | MineProgress
    monkeypatch.setitem(config._HINTS, MotivationConfig, hints)
    monkeypatch.setitem(progress.MEASURES, MineProgress, lambda s: Mine(s.bonus))
    cfg = load_run_config(settings={"motivation.progress": "mine", "motivation.progress.bonus": 0.25})
    assert cfg.motivation.progress == MineProgress(bonus=0.25)
    with pytest.raises(ConfigError, match="kind 'mine' takes no setting 'z'"):
        load_run_config(settings={"motivation.progress": "mine", "motivation.progress.z": 1.0})
    learner = Learner(3, 2, cfg.motivation, seed=0)
    assert learner.observe([0.1, 0.2, 0.3], [0.5, 0.5]).lp == 0.25
