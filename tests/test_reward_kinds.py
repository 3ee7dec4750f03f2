"""The reward-kind table: every part that knows a kind reads it, so a new kind is one row and
its weight. A kind added in a fixture flows to the hub, action selection, a run and the recorder."""

from __future__ import annotations

import dataclasses

import pytest

from curiobot.runner import run
from curiobot.services.action.conditions import condition
from curiobot.services.recorder.recorder import Recorder
from curiobot.services.rewards.core import RewardsCore
from curiobot.shared import messages as m
from curiobot.shared import reward_kinds
from curiobot.shared.config import RewardsConfig
from curiobot.shared.loading import load_run_config
from curiobot.shared.reward_kinds import RewardKind


def test_every_kind_has_its_weight_setting_and_the_messages_accept_exactly_the_tables_names():
    cfg = RewardsConfig()
    for kind in reward_kinds.KINDS:
        assert isinstance(kind.alpha(cfg), float)
        assert f"alpha_{kind.name}" in {f.name for f in dataclasses.fields(RewardsConfig)}
    assert m.REWARD_KINDS == tuple(k.name for k in reward_kinds.KINDS)
    assert reward_kinds.extrinsic() == ("collision", "grip", "fiducial")


@dataclasses.dataclass(frozen=True)
class BumpRewards(RewardsConfig):
    """The new kind's settings, as they would be added to ``RewardsConfig``."""

    alpha_bump: float = 2.0
    bump_value: float = 0.5


@dataclasses.dataclass(frozen=True)
class Bump:
    """Any contact at all, the goal object's too."""

    value: float

    def __call__(self, percept: m.Percept) -> float | None:
        return self.value if percept.collision else None


@pytest.fixture
def bump(monkeypatch):
    row = RewardKind("bump", True, (1, 2, 3), lambda cfg: Bump(cfg.bump_value))
    monkeypatch.setattr(reward_kinds, "KINDS", (*reward_kinds.KINDS, row))
    return row


def test_a_kind_added_to_the_table_reaches_the_hub_action_selection_and_the_recorder(bump, tmp_path):
    cfg = BumpRewards()
    hub = RewardsCore(cfg)
    assert hub.on_percept(m.Percept(t=1, s=(0.5,) * 25, collision=True, collided_with="goal")) == []
    learning = m.Learning(t=1, region=0, error=0.1, mean_error=0.1, lp=0.0, region_count=1)
    out = hub.on_learning(learning)[0]
    assert [(e.kind, e.value) for e in out.events] == [("bump", 0.5)]  # the goal is no collision
    assert [(term.kind, term.region) for term in out.terms] == [("bump", 0)]
    assert ("bump", 2.0) in condition("extrinsic", cfg).alphas  # type: ignore[attr-defined]
    assert ("bump", 2.0) in condition("interactive", cfg).alphas  # type: ignore[attr-defined]
    assert condition("intrinsic", cfg).alphas == ()  # type: ignore[attr-defined]
    run_cfg = dataclasses.replace(load_run_config(scenario="reach_goal", condition="extrinsic"), rewards=cfg)
    recorder = Recorder(run_cfg, tmp_path / "r.rrd")
    assert recorder._colours["bump"] == (1, 2, 3)
    recorder.close()


def test_a_run_earns_and_weighs_the_new_kind(bump):
    cfg = load_run_config(scenario="full", condition="extrinsic", seed=0)
    result = run(dataclasses.replace(cfg, rewards=BumpRewards(**dataclasses.asdict(cfg.rewards))), steps=1500)
    hub = result.services["rewards"].core
    collisions = hub.totals.get("collision", 0.0) / cfg.rewards.collision_penalty
    assert hub.totals.get("bump", 0.0) >= 0.5 * collisions > 0  # every collision bumped, the goal's too
    assert any(kind == "bump" for _, _, kind in hub.histories)
