"""Action selection: the exact eq.-3 selector against the sampled oracle, safety, restrictions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from curiobot.services.action.conditions import condition
from curiobot.services.action.core import ActionCore
from curiobot.services.action.mirror import RegionMirror
from curiobot.services.action.safety import safe_translational, speed_bound
from curiobot.services.action.select import MotorSpace, select_exact, select_sampled
from curiobot.shared.bins import MotorBins
from curiobot.shared.config import ActionConfig, ConfigError, HoldSettings, HorizonSettings, SafetySettings, WorldConfig
from curiobot.shared.layout import FRONT_SONARS as FRONT
from curiobot.shared.layout import INDEX, REAR_SONARS
from curiobot.shared.loading import configured, load_run_config
from curiobot.shared.messages import Learning, Percept, Rewards, RewardTerm, Split
from tests.conftest import world_with


@dataclass
class Fixed:
    """A valuation with literal values per region."""

    values: dict
    """region -> value, or (region, bin) -> value."""
    greedy: bool = True
    name: str = "fixed"

    def value(self, mirror, rid, b, t):
        return self.values.get((rid, b), self.values.get(rid, 0.0))


def mirror_with_splits(bins: MotorBins | None = None) -> RegionMirror:
    """Leaves: 1 (v < .5), 3 (v >= .5, s0 < .3), 5 (v >= .5, s0 >= .3, gripper < .75), 6 (... >= .75)."""
    mirror = RegionMirror(bins=bins)
    for t, (parent, dim, value, low, high) in enumerate([(0, 25, 0.5, 1, 2), (2, 0, 0.3, 3, 4), (4, 27, 0.75, 5, 6)]):
        mirror.on_learning(
            Learning(
                t=t,
                region=parent,
                error=0,
                mean_error=0,
                lp=0,
                region_count=0,
                split=Split(parent=parent, dim=dim, value=value, low=low, high=high),
            )
        )
    return mirror


S = np.full(25, 0.5)


def test_mirror_follows_splits():
    mirror = mirror_with_splits()
    assert sorted(mirror.ids) == [1, 3, 5, 6]
    assert sorted(mirror.ids[i] for i in mirror.containing(S)) == [1, 5, 6]
    assert mirror.leaf_of(np.concatenate([S, [0.7, 0.5, 1.0]])) == 6


def test_mirror_flags_what_it_cannot_place_and_a_table_clears_it():
    from curiobot.shared.messages import RegionInfo, RegionTable

    mirror = mirror_with_splits()
    again = Learning(
        t=9,
        region=-1,
        error=0,
        mean_error=0,
        lp=0,
        region_count=0,
        split=Split(parent=4, dim=27, value=0.75, low=5, high=6),
    )
    mirror.on_learning(again)  # a repeated split: harmless
    assert not mirror.stale
    mirror.on_learning(Learning(t=10, region=42, error=0, mean_error=0, lp=0, region_count=0))
    assert mirror.stale  # region 42 is unknown here
    info = RegionInfo(42, (0.0,) * 28, (1.0,) * 28, 5, 0.1, 0.2, bin_mean_error=(0.1,), bin_lp=(0.2,))
    mirror.load(RegionTable(t=10, sm_dim=28, regions=(info,)))
    assert not mirror.stale and mirror.ids == [42] and mirror.lp[(42, 0)] == 0.2
    conflicting = Split(parent=7, dim=1, value=0.5, low=42, high=43)  # parent unknown, child exists
    mirror.on_learning(Learning(t=11, region=-1, error=0, mean_error=0, lp=0, region_count=0, split=conflicting))
    assert mirror.stale


def test_exact_selector_matches_the_oracle_when_values_are_distinct():
    mirror = mirror_with_splits()
    rng = np.random.default_rng(0)
    for values in ({1: 0.1, 3: 9.0, 5: 0.3, 6: 0.2}, {1: 0.5, 5: -1.0, 6: 0.2}, {1: -0.5, 5: -0.1, 6: -0.2}):
        val = Fixed(values)
        exact = select_exact(mirror, S, 0, val, MotorSpace(), rng)
        oracle = select_sampled(mirror, S, 0, val, MotorSpace(), rng, candidates=100_000)
        assert exact.region == oracle.region
        assert exact.value == oracle.value
        assert mirror.leaf_of(np.concatenate([S, exact.action])) == exact.region


def test_exact_selector_matches_oracle_frequencies_when_values_tie():
    mirror = mirror_with_splits()
    val = Fixed({})  # every region worth 0: a three-way tie
    rng = np.random.default_rng(1)
    trials = 1500
    exact = [select_exact(mirror, S, 0, val, MotorSpace(), rng).region for _ in range(trials)]
    oracle = [select_sampled(mirror, S, 0, val, MotorSpace(), rng, candidates=200).region for _ in range(trials)]
    # measures of box ∩ allowed: region 1: 0.5; 5: 0.5 · 2/3; 6: 0.5 · 1/3
    expected = {1: 0.5, 5: 1 / 3, 6: 1 / 6}
    for rid, p in expected.items():
        sigma = np.sqrt(p * (1 - p) / trials)
        fe, fo = exact.count(rid) / trials, oracle.count(rid) / trials
        assert abs(fe - p) < 4 * sigma and abs(fo - p) < 4 * sigma
        assert abs(fe - fo) < 4 * np.sqrt(2) * sigma


BINS = MotorBins(offset=25)  # sign v x sign w x gripper level: 12 bins


def test_exact_selector_matches_the_oracle_over_leaf_and_bin_cells():
    mirror = mirror_with_splits(BINS)
    rng = np.random.default_rng(5)
    for _ in range(6):
        values = {(rid, b): float(v) for rid in (1, 3, 5, 6) for b, v in enumerate(rng.normal(size=12))}
        val = Fixed(values)
        exact = select_exact(mirror, S, 0, val, MotorSpace(), rng)
        oracle = select_sampled(mirror, S, 0, val, MotorSpace(), rng, candidates=100_000)
        assert (exact.region, exact.bin, exact.value) == (oracle.region, oracle.bin, oracle.value)
        sm = np.concatenate([S, exact.action])
        assert mirror.cell_of(sm) == (exact.region, exact.bin)  # the action lies in the chosen cell


def test_exact_selector_shares_ties_between_cells_in_proportion_to_volume_like_the_oracle():
    mirror = mirror_with_splits(BINS)
    # ties between region 1's cells with v- (volume 0.5·0.5·1/3 each) and region 6's v+ cells
    val = Fixed({(1, b): 1.0 for b in range(12)} | {(6, b): 1.0 for b in range(6, 12)})
    rng = np.random.default_rng(6)
    trials = 1200
    exact = [select_exact(mirror, S, 0, val, MotorSpace(), rng) for _ in range(trials)]
    oracle = [select_sampled(mirror, S, 0, val, MotorSpace(), rng, candidates=400) for _ in range(trials)]
    # region 1 (v < .5): measure 0.5; region 6 (v >= .5, gripper close): 0.5 · 1/3
    p1 = 0.5 / (0.5 + 0.5 / 3)
    sigma = np.sqrt(p1 * (1 - p1) / trials)
    for picks in (exact, oracle):
        assert abs(sum(c.region == 1 for c in picks) / trials - p1) < 4 * sigma
        assert all(c.bin < 6 for c in picks if c.region == 1)  # v- bins only inside v < .5
        assert all(c.bin % 3 == 2 for c in picks if c.region == 6)  # gripper close


def test_one_bin_is_iac_as_published():
    mirror = mirror_with_splits()
    assert mirror.bins.count == 1
    choice = select_exact(mirror, S, 0, Fixed({5: 2.0}), MotorSpace(), np.random.default_rng(0))
    assert (choice.region, choice.bin) == (5, 0)


def test_motor_restrictions_exclude_regions_and_pin_dimensions():
    mirror = mirror_with_splits()
    no_gripper = MotorSpace(translational=True, rotational=True, gripper=False)  # gripper pinned at 0.5
    val = Fixed({6: 5.0, 5: 1.0})
    choice = select_exact(mirror, S, 0, val, no_gripper, np.random.default_rng(2))
    assert choice.region == 5 and choice.action[2] == 0.5  # region 6 needs gripper >= .75
    pinned = MotorSpace(translational=False, rotational=True, gripper=True)  # v pinned at 0.5 (v = 0)
    choice = select_exact(mirror, S, 0, Fixed({1: 3.0, 5: 1.0}), pinned, np.random.default_rng(3))
    assert choice.region == 5 and choice.action[0] == 0.5


def test_safety_filter_bounds_forward_and_backward_speed():
    cfg, world = SafetySettings(), WorldConfig()
    rng = np.random.default_rng(4)
    for _ in range(2000):
        s = tuple(rng.uniform(0, 1, 25))
        v = rng.uniform(-0.5, 0.5)
        out = safe_translational(v, s, cfg, world)
        front = min(s[i] for i in FRONT) * 5.0
        if v > 0:
            assert 0 <= out <= min(v, speed_bound(front, cfg)) + 1e-12
        else:
            assert v <= out <= 0


def test_safety_filter_in_closed_loop_never_approaches_a_wall_faster_than_its_bound():
    from curiobot.services.fusion.core import FusionCore
    from curiobot.shared.config import FusionConfig

    world = world_with(walls=[(3.0, -3.0, 3.0, 3.0)])
    fusion = FusionCore(FusionConfig(world.cfg))
    cfg = SafetySettings()
    p = fusion.fuse(world.reset())
    for _ in range(200):
        clearance = min(p.s[i] for i in FRONT) * 5.0
        v = safe_translational(0.5, p.s, cfg, world.cfg)
        x_before = world.x
        p = fusion.fuse(world.step(v, 0.0))
        approach = (world.x - x_before) / world.cfg.dt
        assert approach <= speed_bound(clearance, cfg) + 1e-9
    assert world.x + 0.18 > 2.9  # it did arrive, slowly


def _drive(core: ActionCore, steps: int) -> list:
    out = []
    for t in range(steps):
        core.on_percept(Percept(t=t, s=(0.9,) * 25))
        core.on_learning(Learning(t=t, region=0, error=0.1, mean_error=0.1, lp=0.0, region_count=1))
        out += core.on_rewards(Rewards(t=t, region=0))
    return out


@pytest.mark.parametrize("scenario", ["reach_goal", "gripping"])
def test_scenario_restrictions_reach_the_motor_commands(scenario):
    cfg = load_run_config(scenario=scenario, condition="intrinsic")
    core = ActionCore(cfg.action, cfg.world, cfg.scenario, condition("intrinsic", cfg.rewards), 0)
    motors = _drive(core, 300)
    assert len(motors) == 300
    if scenario == "reach_goal":
        assert all(m.rotational == 0.0 and m.gripper == "none" for m in motors)
        assert len({round(m.translational, 6) for m in motors}) > 100
    else:
        assert all(m.translational == 0.0 for m in motors)
        assert {m.gripper for m in motors} == {"open", "none", "close"}


def test_epsilon_greedy_explores_about_30_percent():
    cfg = load_run_config(condition="intrinsic")
    core = ActionCore(cfg.action, cfg.world, cfg.scenario, condition("intrinsic", cfg.rewards), 5)
    motors = _drive(core, 2000)
    explored = sum(not m.greedy for m in motors) / 2000
    assert abs(explored - 0.3) < 0.04


def test_the_extrinsic_condition_values_reward_terms_and_intrinsic_ignores_them():
    cfg = load_run_config()
    mirror = RegionMirror()
    mirror.on_rewards(Rewards(t=10, region=0, terms=(RewardTerm(0, "fiducial", 2.0), RewardTerm(0, "tutor", 1.0))))
    mirror.lp[(0, 0)] = 0.25
    assert condition("intrinsic", cfg.rewards).value(mirror, 0, 0, 12) == pytest.approx(0.25)
    assert condition("extrinsic", cfg.rewards).value(mirror, 0, 0, 12) == pytest.approx(0.25 + 2.0 * 0.99**2)
    assert condition("interactive", cfg.rewards).value(mirror, 0, 0, 12) == pytest.approx(0.25 + 3.0 * 0.99**2)
    mirror.mean_error[(0, 0)] = 0.7
    assert condition("max_error", cfg.rewards).value(mirror, 0, 0, 12) == 0.7
    assert not condition("random", cfg.rewards).greedy


def test_the_revisit_bonus_is_ucb1s_term_and_off_by_default():
    from curiobot.shared.config import RewardsConfig

    mirror = mirror_with_splits(BINS)
    mirror.on_learning(Learning(t=20, region=5, error=0.1, mean_error=0.1, lp=0.02, region_count=4, bin=3, seen=24))
    plain = condition("intrinsic", RewardsConfig())
    revisit = condition("intrinsic", RewardsConfig(revisit=0.05))
    t = 99
    assert plain.value(mirror, 5, 3, t) == 0.02  # the paper's LP, nothing added
    assert revisit.value(mirror, 5, 3, t) == pytest.approx(0.02 + 0.05 * np.sqrt(np.log(1 + t) / 25))
    assert revisit.value(mirror, 5, 4, t) == pytest.approx(0.05 * np.sqrt(np.log(1 + t)))  # never tried
    assert revisit.value(mirror, 5, 3, 10 * t) > revisit.value(mirror, 5, 3, t)  # it grows while untried


def test_the_exact_selector_matches_the_oracle_with_the_revisit_bonus():
    from curiobot.shared.config import RewardsConfig

    mirror = mirror_with_splits(BINS)
    rng = np.random.default_rng(8)
    for b, n in enumerate(rng.integers(0, 50, 12).tolist()):
        for rid in (1, 5, 6):
            mirror.on_learning(Learning(t=3, region=rid, error=0, mean_error=0, lp=0.0, region_count=4, bin=b, seen=n))
    val = condition("intrinsic", RewardsConfig(revisit=0.05))
    for t in (10, 500):
        exact = select_exact(mirror, S, t, val, MotorSpace(), rng)
        oracle = select_sampled(mirror, S, t, val, MotorSpace(), rng, candidates=100_000)
        assert (exact.region, exact.bin, exact.value) == (oracle.region, oracle.bin, oracle.value)


def test_a_mirror_keeps_each_cells_count_across_splits_and_from_a_table():
    from curiobot.shared.messages import RegionInfo, RegionTable

    mirror = RegionMirror(bins=BINS)
    mirror.on_learning(Learning(t=1, region=0, error=0, mean_error=0, lp=0, region_count=1, bin=2, seen=7))
    split = Split(parent=0, dim=0, value=0.5, low=1, high=2)
    mirror.on_learning(Learning(t=2, region=0, error=0, mean_error=0, lp=0, region_count=2, bin=2, seen=8, split=split))
    assert mirror.seen[(1, 2)] == mirror.seen[(2, 2)] == 8  # the children inherit the parent's
    info = RegionInfo(4, (0.0,) * 28, (1.0,) * 28, 5, 0.1, 0.2, (0.1,) * 12, (0.2,) * 12, tuple(range(12)))
    mirror.load(RegionTable(t=10, sm_dim=28, regions=(info,), bins=12))
    assert mirror.seen[(4, 11)] == 11


def test_allowed_translational_is_the_safety_filters_bounds_in_normalised_commands():
    from curiobot.services.action.safety import allowed_translational

    cfg, world = SafetySettings(), WorldConfig()
    assert allowed_translational((1.0,) * 25, cfg, world) == (0.0, 1.0)  # clear all round
    near = [1.0] * 25
    for i in FRONT:
        near[i] = 0.0  # a wall touching the front
    low, high = allowed_translational(tuple(near), cfg, world)
    assert low == 0.0 and high == pytest.approx((1 + cfg.creep_speed / world.max_translational) / 2)


def test_the_exact_selector_matches_the_oracle_within_a_restricted_translational_range():
    mirror = mirror_with_splits(BINS)
    rng = np.random.default_rng(11)
    space = MotorSpace(v_low=0.3, v_high=0.55)  # leaf 1 (v < .5) and the v >= .5 leaves both reachable
    for _ in range(6):
        values = {(rid, b): float(v) for rid in (1, 3, 5, 6) for b, v in enumerate(rng.normal(size=12))}
        exact = select_exact(mirror, S, 0, Fixed(values), space, rng)
        oracle = select_sampled(mirror, S, 0, Fixed(values), space, rng, candidates=100_000)
        assert (exact.region, exact.bin, exact.value) == (oracle.region, oracle.bin, oracle.value)
        assert 0.3 <= exact.action[0] <= 0.55
    only_low = MotorSpace(v_low=0.1, v_high=0.4)  # region 1 only: the v >= .5 leaves are out of reach
    best = Fixed({(6, b): 9.0 for b in range(12)} | {(1, b): 1.0 for b in range(12)})
    assert select_exact(mirror, S, 0, best, only_low, rng).region == 1


@pytest.mark.parametrize("safety", ["clip", "restrict", "restrict_greedy", "clip, learning the chosen command"])
def test_under_restrict_the_cell_that_learns_is_the_cell_eq_3_chose(safety):
    import dataclasses

    from curiobot.runner import run
    from curiobot.shared import messages as m

    # reach_goal splits every 8 exemplars, so its leaves soon cut the translational command;
    # with copied histories (as measured, the results pages) the robot fails and runs all 600 steps
    settings = {"motivation.split_histories": "parent"}
    if safety.endswith("chosen command"):  # the filter part of the body: SM(t-1) holds the command chosen
        safety, settings["motivation.learn_command"] = "clip", "chosen"
    cfg = load_run_config(scenario="reach_goal", condition="intrinsic", seed=105, settings=settings)
    cfg = dataclasses.replace(cfg, action=configured(cfg.action, {"safety": safety}))
    chosen, learnt = {}, {}

    def observe(bus):
        bus.subscribe(m.Motor, lambda msg: msg.greedy and chosen.__setitem__(msg.t, (msg.region, msg.bin)))
        bus.subscribe(m.Learning, lambda msg: learnt.__setitem__(msg.t - 1, (msg.region, msg.bin)))

    run(cfg, 600, observers=(observe,))
    compared = [t for t in chosen if t in learnt]
    elsewhere = sum(learnt[t] != chosen[t] for t in compared)
    chosen_learnt = cfg.motivation.learn_command == "chosen"
    assert len(compared) > (300 if safety == "clip" and not chosen_learnt else 20)  # the others reach the goal sooner
    if safety != "clip" or chosen_learnt:
        assert elsewhere == 0
    else:  # the paper's clipping: a clipped command learns in another region than the one chosen
        assert elsewhere > len(compared) // 2


def test_restrict_greedy_draws_random_actions_as_clip_does():
    import dataclasses

    from curiobot.runner import run

    def summary(condition: str, safety: str) -> dict:
        cfg = load_run_config(scenario="full", condition=condition, seed=3)
        cfg = dataclasses.replace(cfg, action=configured(cfg.action, {"safety": safety}))
        out = run(cfg, 400).summary()
        return {k: v for k, v in out.items() if k not in ("wall_seconds", "steps_per_second")}

    # the random condition never calls eq. 3: restrict_greedy is clip there, restrict is not
    assert summary("random", "restrict_greedy") == summary("random", "clip")
    assert summary("random", "restrict")["final_pose"] != summary("random", "clip")["final_pose"]
    # with eq. 3 in the loop the greedy half differs
    assert summary("intrinsic", "restrict_greedy")["final_pose"] != summary("intrinsic", "clip")["final_pose"]


def _spells(condition: str, hold: int, steps: int = 600) -> list[int]:
    """The lengths of the runs of identical consecutive motor commands in a full run."""
    import dataclasses

    from curiobot.runner import run
    from curiobot.shared import messages as m

    cfg = load_run_config(scenario="full", condition=condition, seed=4)
    cfg = dataclasses.replace(cfg, action=configured(cfg.action, {"hold": hold}))
    motors: list[m.Motor] = []
    run(cfg, steps, observers=(lambda bus: bus.subscribe(m.Motor, motors.append),))
    commands = [(x.translational, x.rotational, x.gripper) for x in motors]
    spells, n = [], 1
    for before, now in zip(commands, commands[1:]):
        if now == before:
            n += 1
        else:
            spells.append(n)
            n = 1
    return spells + [n]


@pytest.mark.parametrize("condition", ["intrinsic", "random"])
def test_hold_keeps_a_command_for_up_to_k_steps_while_the_filter_passes_it(condition):
    assert max(_spells(condition, 1)) == 1  # the paper: a new command every step
    held = _spells(condition, 3)
    assert max(held) == 3 and held.count(3) > 50  # held, eq. 3's and random ones, never longer than k
    assert held.count(1) + held.count(2) > 10  # and cut short where the filter would clip it


def test_hold_below_one_step_is_a_config_error():
    from curiobot.shared.config import ActionConfig, ConfigError

    with pytest.raises(ConfigError, match=r"\[action.hold\] steps = 0"):
        HoldSettings(steps=0)
    with pytest.raises(ConfigError, match="steps = 0"):  # the short form, as --set action.hold=0 gives it
        configured(ActionConfig(), {"hold": 0})


def _horizon_core(horizon: float, condition_name: str = "intrinsic", safety: str = "clip") -> ActionCore:
    cfg = load_run_config(condition=condition_name)
    action = ActionConfig(epsilon=0.0, horizon=HorizonSettings(horizon, 0.25), safety=SafetySettings(kind=safety))
    return ActionCore(action, cfg.world, cfg.scenario, condition(condition_name, cfg.rewards), 3, bins=BINS)


def test_a_horizon_moves_the_executed_cells_continuation_toward_eq_3s_best_value_after_it():
    core = _horizon_core(0.5)
    rng = np.random.default_rng(2)
    for b in range(BINS.count):
        core.mirror.lp[(0, b)] = float(rng.normal(0.0, 0.1))
    s1, s2 = (0.9,) * 25, (0.8,) * 25
    first = core.decide(0, s1)
    assert core.mirror.continuation == {}  # nothing executed before the first step
    cell = (first.region, first.bin)
    best = max(core.valuation.value(core.mirror, 0, b, 1) for b in range(BINS.count))  # all 0 continuations yet
    second = core.decide(1, s2)
    assert core.mirror.continuation == {cell: pytest.approx(0.25 * best)}
    # the next step moves the cell executed at step 1 the same way, and eq. 1 gains gamma · C
    third_best = max(core.valuation.value(core.mirror, 0, b, 2) for b in range(BINS.count))
    before = core.mirror.continuation.get((second.region, second.bin), 0.0)
    core.decide(2, s1)
    moved = core.mirror.continuation[(second.region, second.bin)]
    assert moved == pytest.approx(before + 0.25 * (third_best - before))
    lp = core.mirror.lp[(0, second.bin)]
    assert core.valuation.value(core.mirror, 0, second.bin, 3) == pytest.approx(lp + 0.5 * moved)


def test_a_clipped_command_moves_the_cell_it_was_executed_in():
    core = _horizon_core(0.9)
    wall = [1.0] * 25
    for i in FRONT:
        wall[i] = 0.0  # every forward command is clipped to the creep speed
    split = Split(parent=0, dim=25, value=0.6, low=1, high=2)  # v >= .6 (0.1 m/s) is faster than the creep
    core.on_learning(Learning(t=0, region=0, error=0, mean_error=0, lp=0, region_count=2, split=split))
    core.mirror.lp = {(2, b): 1.0 for b in range(BINS.count)}  # eq. 3 wants to drive on
    chosen = core.decide(1, tuple(wall))
    assert chosen.region == 2 and 0 < chosen.translational <= SafetySettings().creep_speed + 1e-12
    core.decide(2, tuple(wall))
    assert set(core.mirror.continuation) == {(1, chosen.bin)}  # the creep's cell, not the chosen one


def test_a_splits_children_start_from_their_parents_continuation_and_a_table_clears_it():
    from curiobot.shared.messages import RegionInfo, RegionTable

    mirror = RegionMirror(bins=BINS, horizon=0.5)
    mirror.continuation[(0, 3)] = 0.2
    split = Split(parent=0, dim=0, value=0.5, low=1, high=2)
    mirror.on_learning(Learning(t=2, region=0, error=0, mean_error=0, lp=0, region_count=2, bin=3, split=split))
    assert mirror.continuation == {(1, 3): 0.2, (2, 3): 0.2}
    info = RegionInfo(4, (0.0,) * 28, (1.0,) * 28, 5, 0.1, 0.2, (0.1,) * 12, (0.2,) * 12, tuple(range(12)))
    mirror.load(RegionTable(t=10, sm_dim=28, regions=(info,), bins=12))
    assert mirror.continuation == {}  # another learner's ids may name other boxes


def test_the_exact_selector_matches_the_oracle_with_a_horizon():
    from curiobot.shared.config import RewardsConfig

    mirror = mirror_with_splits(BINS)
    mirror.horizon = 0.9
    rng = np.random.default_rng(12)
    val = condition("intrinsic", RewardsConfig())
    for _ in range(4):
        for rid in (1, 3, 5, 6):
            for b in range(BINS.count):
                mirror.lp[(rid, b)] = float(rng.normal(0.0, 0.01))
                mirror.continuation[(rid, b)] = float(rng.normal(0.0, 0.1))
        exact = select_exact(mirror, S, 7, val, MotorSpace(), rng)
        oracle = select_sampled(mirror, S, 7, val, MotorSpace(), rng, candidates=100_000)
        assert (exact.region, exact.bin, exact.value) == (oracle.region, oracle.bin, oracle.value)


def test_no_horizon_by_default_and_none_for_the_random_condition():
    from curiobot.runner import run
    from curiobot.shared.config import ConfigError

    assert ActionConfig().horizon.gamma == 0.0
    assert _horizon_core(0.9, "random").mirror.horizon == 0.0  # random never values a cell
    summaries = []
    for horizon in (0.0, 0.9):
        cfg = load_run_config(scenario="full", condition="intrinsic", seed=6, settings={"action.horizon": horizon})
        out = run(cfg, 300).summary()
        summaries.append({k: v for k, v in out.items() if k not in ("wall_seconds", "steps_per_second")})
    assert summaries[0]["final_pose"] != summaries[1]["final_pose"]  # it steers
    for bad in ({"gamma": 1.0}, {"gamma": -0.1}, {"rate": 0.0}, {"rate": 1.5}):
        with pytest.raises(ConfigError, match=r"\[action.horizon\]"):
            HorizonSettings(**bad)


def test_keep_breaks_eq_3s_tie_toward_the_kept_action_and_only_among_the_best():
    mirror = mirror_with_splits(BINS)
    val = Fixed({(1, b): 1.0 for b in range(12)} | {(6, b): 1.0 for b in range(6, 12)})
    rng = np.random.default_rng(7)
    kept = np.array([0.2, 0.8, 0.5])  # in region 1, a best cell
    state = rng.bit_generator.state
    choice = select_exact(mirror, S, 0, val, MotorSpace(), rng, keep=kept)
    assert choice.action.tolist() == kept.tolist() and (choice.region, choice.bin) == mirror.cell_of(
        np.concatenate([S, kept])
    )
    assert choice.value == 1.0 and rng.bit_generator.state == state  # a maximiser, and no draw
    # an action outside the best cells (region 5: v >= .5, gripper none) is not kept
    other = np.array([0.7, 0.8, 0.5])
    assert val.value(mirror, *mirror.cell_of(np.concatenate([S, other])), 0) == 0.0
    again = select_exact(mirror, S, 0, val, MotorSpace(), np.random.default_rng(7), keep=other)
    plain = select_exact(mirror, S, 0, val, MotorSpace(), np.random.default_rng(7))
    assert again.action.tolist() == plain.action.tolist() and again.value == 1.0
    # nor one the space cannot choose (v outside a restriction, a pinned dimension moved)
    narrow = MotorSpace(v_low=0.3, v_high=0.7)
    assert select_exact(mirror, S, 0, val, narrow, np.random.default_rng(7), keep=kept).action.tolist() != kept.tolist()
    pinned = MotorSpace(rotational=False)
    assert select_exact(mirror, S, 0, val, pinned, np.random.default_rng(7), keep=kept).action[1] == 0.5


def _persist_core(persist: bool, seed: int = 3) -> ActionCore:
    cfg = load_run_config(condition="intrinsic")
    action = ActionConfig(epsilon=0.0, persist=persist)
    return ActionCore(action, cfg.world, cfg.scenario, condition("intrinsic", cfg.rewards), seed, bins=BINS)


def test_persist_keeps_the_command_while_its_cell_is_best_unblocked_and_unclipped():
    open_space = (1.0,) * 25
    core = _persist_core(True)  # one leaf, every cell worth 0: each step a tie of all of them
    first = core.decide(0, open_space)
    kept = [core.decide(t, open_space) for t in range(1, 6)]
    assert all(
        (m.translational, m.rotational, m.gripper) == (first.translational, first.rotational, first.gripper)
        for m in kept
    )
    # a collision ends it, and so does a cell that is no longer among the best
    bumped = core.decide(6, open_space, blocked=True)
    assert (bumped.translational, bumped.rotational) != (first.translational, first.rotational)
    core.mirror.lp[(0, bumped.bin)] = -1.0
    moved = core.decide(7, open_space)
    assert moved.bin != bumped.bin
    # without persist (the paper) a tie is drawn anew every step
    plain = _persist_core(False)
    commands = {(m.translational, m.rotational) for m in (plain.decide(t, open_space) for t in range(6))}
    assert len(commands) == 6


def test_persist_ends_where_the_safety_filter_would_cut_the_command():
    from curiobot.shared.layout import REAR_SONARS

    open_space = (1.0,) * 25
    for seed in range(20):  # a first command fast enough for the filter to cut near a wall
        core = _persist_core(True, seed)
        first = core.decide(0, open_space)
        if abs(first.translational) > 2 * SafetySettings().creep_speed:
            break
    assert core.decide(1, open_space).translational == first.translational  # kept in the open
    near = list(open_space)
    for i in FRONT if first.translational > 0 else REAR_SONARS:
        near[i] = 0.01  # 5 cm from a wall in the way
    cut = core.decide(2, tuple(near))
    assert (cut.translational, cut.rotational) != (first.translational, first.rotational)


@pytest.mark.parametrize("release", [False, True])
def test_release_on_collision_ends_a_hold_when_the_robot_met_something(release):
    cfg = load_run_config(condition="random")
    action = ActionConfig(hold=HoldSettings(steps=3, release_on_collision=release))
    core = ActionCore(action, cfg.world, cfg.scenario, condition("random", cfg.rewards), 4, bins=BINS)
    open_space = (1.0,) * 25
    first = core.decide(0, open_space)
    after = core.decide(1, open_space, blocked=True)
    same = (after.translational, after.rotational, after.gripper) == (
        first.translational,
        first.rotational,
        first.gripper,
    )
    assert same is not release  # released: a new command; not: the hold goes on


def test_without_reverse_creep_the_robot_never_backs_into_what_its_rear_sonars_see():
    from curiobot.services.action.safety import allowed_translational
    from curiobot.shared.layout import REAR_SONARS

    world = WorldConfig()
    s = [1.0] * 25
    for i in REAR_SONARS + tuple(FRONT):
        s[i] = 0.01  # 5 cm: inside the margin ahead and behind
    creeping, strict = SafetySettings(), SafetySettings(reverse_creep="never")
    assert safe_translational(-0.3, tuple(s), creeping, world) == -creeping.creep_speed
    assert safe_translational(-0.3, tuple(s), strict, world) == 0.0
    assert safe_translational(0.3, tuple(s), strict, world) == strict.creep_speed  # forward as before
    assert allowed_translational(tuple(s), strict, world)[0] == 0.5  # v = 0 the slowest allowed
    far = [1.0] * 25  # in the open the two are the same
    assert safe_translational(-0.3, tuple(far), strict, world) == safe_translational(-0.3, tuple(far), creeping, world)


def _seen(s: list[float], x: float, y: float, world: WorldConfig) -> list[float]:
    """S(t) with the goal's fiducial at (x, y) m in the robot frame (fusion's encoding)."""
    s[INDEX["fiducial_x"]] = x / world.fiducial_range
    s[INDEX["fiducial_y"]] = (y + world.fiducial_range) / (2 * world.fiducial_range)
    return s


def test_with_forward_creep_on_the_object_the_robot_creeps_only_towards_the_object():
    from curiobot.services.action.safety import allowed_translational, object_ahead

    world = WorldConfig()
    wall = [1.0] * 25
    for i in FRONT:
        wall[i] = 0.01  # 5 cm ahead: inside the margin
    always, strict = SafetySettings(), SafetySettings(forward_creep="object")
    assert safe_translational(0.3, tuple(wall), always, world) == always.creep_speed
    assert safe_translational(0.3, tuple(wall), strict, world) == 0.0  # a wall: no creep into it
    assert allowed_translational(tuple(wall), strict, world)[1] == 0.5  # forward, only v = 0 is left
    ahead = _seen(list(wall), 0.3, 0.05, world)  # the object just ahead: creep as before
    assert object_ahead(tuple(ahead), world)
    assert safe_translational(0.3, tuple(ahead), strict, world) == strict.creep_speed
    aside = _seen(list(wall), 0.3, 0.6, world)  # seen 63° to the left: the wall is what is ahead
    assert not object_ahead(tuple(aside), world)
    assert safe_translational(0.3, tuple(aside), strict, world) == 0.0
    assert safe_translational(-0.3, tuple(wall), strict, world) == -0.3  # backward unchanged
    far = [1.0] * 25  # in the open the two are the same
    assert safe_translational(0.3, tuple(far), strict, world) == safe_translational(0.3, tuple(far), always, world)
    with pytest.raises(ConfigError, match=r"\[action.safety\] forward_creep = 'never': must be 'always' or 'object'"):
        SafetySettings(forward_creep="never")  # type: ignore[arg-type]


def test_with_reverse_creep_on_the_object_the_robot_backs_off_only_the_object():
    world = WorldConfig()
    behind = [1.0] * 25
    for i in REAR_SONARS:
        behind[i] = 0.01  # 5 cm behind: inside the margin
    always, strict = SafetySettings(), SafetySettings(reverse_creep="object")
    assert safe_translational(-0.3, tuple(behind), always, world) == -always.creep_speed
    assert safe_translational(-0.3, tuple(behind), strict, world) == 0.0  # no creep back into the wall
    facing = _seen(list(behind), 0.3, 0.05, world)  # the object just ahead: it may back off it
    assert safe_translational(-0.3, tuple(facing), strict, world) == -strict.creep_speed
    off = SafetySettings(reverse_creep="never")
    assert safe_translational(-0.3, tuple(facing), off, world) == 0.0
    with pytest.raises(ConfigError, match="reverse_creep = 'sometimes'"):
        SafetySettings(reverse_creep="sometimes")  # type: ignore[arg-type]
    # the old flat form: reverse_creep = false wins over where, true takes where's place
    old = {"reverse_creep": False, "reverse_creep_where": "object"}
    assert configured(ActionConfig(), old).safety.reverse_creep == "never"
    assert configured(ActionConfig(), {"reverse_creep_where": "object"}).safety.reverse_creep == "object"
    assert configured(ActionConfig(), {"reverse_creep": True}).safety.reverse_creep == "always"


def test_with_corner_sonars_what_a_corner_sees_in_the_bodys_way_bounds_the_speed():
    from curiobot.services.action.safety import FRONT_CORNERS, REAR_CORNERS, corner_clearance

    world = WorldConfig()
    plain, corners = SafetySettings(), SafetySettings(corner_sonars=True)
    for ahead, sonars, v in ((True, FRONT_CORNERS, 0.3), (False, REAR_CORNERS, -0.3)):
        for i in sonars:
            s = [1.0] * 25
            s[i] = 0.05 / world.sonar_range  # 5 cm off a corner: in the body's way
            assert corner_clearance(tuple(s), ahead, world) < 0.05
            assert safe_translational(v, tuple(s), plain, world) == v  # the cones do not see it
            assert abs(safe_translational(v, tuple(s), corners, world)) == corners.creep_speed
            assert corner_clearance(tuple(s), not ahead, world) == float("inf")  # the other way is free
            s[i] = 0.3 / world.sonar_range  # 30 cm along a 50° beam: beside the body, not in its way
            assert corner_clearance(tuple(s), ahead, world) == float("inf")
            assert safe_translational(v, tuple(s), corners, world) == v


def test_with_a_creep_gap_the_robot_comes_to_rest_short_of_a_wall_but_creeps_on_to_the_object():
    from curiobot.services.action.safety import allowed_translational

    world = WorldConfig(ticks_per_step=5)  # the shipped 0.5 s control period
    period = world.dt * world.ticks_per_step
    gapped, plain = SafetySettings(creep_gap=0.04), SafetySettings()
    for clearance, v, sonars in ((0.05, 0.3, FRONT), (0.05, -0.3, REAR_SONARS), (0.03, 0.3, FRONT)):
        s = [1.0] * 25
        for i in sonars:
            s[i] = clearance / world.sonar_range
        assert abs(safe_translational(v, tuple(s), plain, world)) == plain.creep_speed  # on to contact
        moved = abs(safe_translational(v, tuple(s), gapped, world)) * period  # m in one control period
        assert moved == pytest.approx(max(0.0, clearance - gapped.creep_gap))  # to the gap, no nearer
        assert clearance - moved >= min(clearance, gapped.creep_gap) - 1e-12  # never nearer
        if v > 0:  # what is allowed is the same bound
            assert allowed_translational(tuple(s), gapped, world)[1] == pytest.approx(
                (1 + moved / period / world.max_translational) / 2
            )
    wall = [1.0] * 25
    for i in FRONT:
        wall[i] = 0.03 / world.sonar_range
    ahead = _seen(list(wall), 0.3, 0.05, world)  # the goal object just ahead: creep to contact (a grip)
    assert safe_translational(0.3, tuple(ahead), gapped, world) == gapped.creep_speed
    far = [1.0] * 25  # in the open, and beyond the margin, the gap changes nothing
    assert safe_translational(0.3, tuple(far), gapped, world) == safe_translational(0.3, tuple(far), plain, world)
    behind = [1.0] * 25
    for i in REAR_SONARS:
        behind[i] = 0.05 / world.sonar_range
    never = SafetySettings(creep_gap=0.04, reverse_creep="never")  # no creep, nothing to shorten
    assert safe_translational(-0.3, tuple(behind), never, world) == 0.0
    with pytest.raises(ConfigError, match="creep_gap"):
        SafetySettings(creep_gap=-0.01)


def test_a_creep_gap_is_kept_from_what_a_corner_sonar_sees_unless_gap_corners_is_off():
    from curiobot.services.action.safety import FRONT_CORNERS, corner_clearance

    world = WorldConfig(ticks_per_step=5)
    corner = [1.0] * 25
    corner[FRONT_CORNERS[0]] = 0.05 / world.sonar_range  # 5 cm off the front-left corner, in the way
    near = corner_clearance(tuple(corner), True, world)
    assert near < 0.05
    kept = SafetySettings(corner_sonars=True, creep_gap=0.04)
    cones_only = SafetySettings(corner_sonars=True, creep_gap=0.04, gap_corners=False)
    period = world.dt * world.ticks_per_step
    assert safe_translational(0.3, tuple(corner), kept, world) == pytest.approx(max(0.0, near - 0.04) / period)
    assert safe_translational(0.3, tuple(corner), cones_only, world) == cones_only.creep_speed  # on to contact


def test_an_input_of_a_step_already_answered_changes_nothing_and_gets_the_same_answer():
    """Issue 33: a learning or reward message about a step action has answered (a repeat, or
    a forgery inside the bus's window) is not taken into the mirror."""
    cfg = load_run_config(scenario="gripping", condition="extrinsic")
    core = ActionCore(cfg.action, cfg.world, cfg.scenario, condition("extrinsic", cfg.rewards), 0)
    answered = _drive(core, 5)[-1]
    lp, terms = dict(core.mirror.lp), dict(core.mirror.terms)
    for t in (3, 4):
        forged = Learning(t=t, region=0, error=9.0, mean_error=9.0, lp=9.0, region_count=1)
        said = core.on_learning(forged) + core.on_rewards(Rewards(t=t, region=0, terms=(RewardTerm(0, "grip", 9.0),)))
        assert said == ([answered, answered] if t == 4 else [])
    assert core.mirror.lp == lp and core.mirror.terms == terms
