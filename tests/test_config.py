"""Configuration: overlays stack on deploy/curiobot.toml; bad files are one-line errors."""

from __future__ import annotations

import dataclasses

import pytest

from curiobot.shared.config import ConfigError, load_run_config
from tests.conftest import ROOT


def test_an_overlay_changes_only_what_it_names(tmp_path):
    base = load_run_config()
    overlay = tmp_path / "k5.toml"
    overlay.write_text("[motivation]\nk = 5\n")
    got = load_run_config(overlay)
    assert got.motivation.k == 5
    assert got.world == base.world and got.rewards == base.rewards  # ticks_per_step = 5 kept from the default file
    assert got.motivation.theta == base.motivation.theta


def test_overlays_stack_in_order_the_later_wins(tmp_path):
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text("[action]\nepsilon = 0.1\n[rewards]\nphi = 0.9\n")
    b.write_text("[action]\nepsilon = 0.2\n")
    got = load_run_config([a, b])
    assert got.action.epsilon == 0.2 and got.rewards.phi == 0.9


def test_the_shipped_ablation_overlay_is_the_default_plus_one_setting():
    base = load_run_config()
    got = load_run_config("deploy/overlays/split-on-change.toml")
    assert got.motivation.split_on_change and not base.motivation.split_on_change
    assert got.motivation.__class__(**{**vars(got.motivation), "split_on_change": False}) == base.motivation


@pytest.mark.parametrize(
    "text, complaint",
    [
        ("[wrold]\ndt = 0.1\n", "unknown section [wrold]"),
        ("[world]\ndtt = 0.1\n", "unknown setting 'dtt'"),
        ("[run]\nsede = 1\n", "unknown setting 'sede'"),
        ("[world]\ndt = 'fast'\n", "expected float"),
        ("[world\n", "toml"),
    ],
)
def test_bad_files_are_one_line_errors(tmp_path, text, complaint):
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_run_config(bad)
    assert complaint.lower() in str(err.value).lower() and "\n" not in str(err.value)


def test_a_negative_revisit_bonus_is_a_config_error():
    from curiobot.shared.config import ConfigError, RewardsConfig

    with pytest.raises(ConfigError, match="revisit"):
        RewardsConfig(revisit=-0.1)


def test_an_unknown_safety_mode_or_no_creep_speed_is_a_config_error():
    from curiobot.shared.config import ActionConfig, ConfigError

    with pytest.raises(ConfigError, match="safety"):
        ActionConfig(safety="off")
    with pytest.raises(ConfigError, match="creep_speed"):
        ActionConfig(creep_speed=0.0)


@pytest.mark.parametrize(
    "overlay",
    sorted(str(p.relative_to(ROOT / "deploy" / "overlays")) for p in (ROOT / "deploy" / "overlays").rglob("*.toml")),
)
def test_every_shipped_overlay_loads_and_changes_something(overlay):
    assert load_run_config(str(ROOT / "deploy" / "overlays" / overlay)) != load_run_config()


def test_every_number_setting_has_its_range_and_every_word_its_choices():
    import typing

    from curiobot.shared import config

    free = {("Scenario", "name"), ("Scenario", "world"), ("Scenario", "source")}  # names and paths
    for cls in (*(typing.get_type_hints(config.RunConfig)[s] for s in config.SECTIONS), config.Scenario):
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            if hints[f.name] in (int, float):
                assert "low" in f.metadata, f"{cls.__name__}.{f.name} has no range"
            elif hints[f.name] is str and (cls.__name__, f.name) not in free:
                assert "choices" in f.metadata, f"{cls.__name__}.{f.name} has no choices"
            if config.allowed(f):  # the default itself is allowed
                config.check_settings(cls(), "default")


def test_a_range_refuses_just_outside_and_takes_its_edges():
    from curiobot.shared.config import ActionConfig, ConfigError, WorldConfig

    assert WorldConfig(dt=1.0).dt == 1.0 and WorldConfig(ticks_per_step=100).ticks_per_step == 100
    assert ActionConfig(horizon=0.0).horizon == 0.0
    for bad in ({"dt": 0.0}, {"dt": 1.0000001}, {"ticks_per_step": 101}, {"dt": float("nan")}):
        with pytest.raises(ConfigError):
            WorldConfig(**bad)
    with pytest.raises(ConfigError, match=r"horizon = 1.0: must lie in \[0, 1\)"):
        ActionConfig(horizon=1.0)
    with pytest.raises(ConfigError, match="must be finite"):
        from curiobot.shared.config import Scenario

        Scenario(robot=(float("inf"), 0.0, 0.0))
