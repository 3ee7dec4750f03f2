"""Configuration: overlays stack on deploy/curiobot.toml; bad files are one-line errors."""

from __future__ import annotations

import dataclasses

import pytest

from curiobot.shared.config import ConfigError
from curiobot.shared.loading import load_run_config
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
    from curiobot.shared.config import ActionConfig, ConfigError, SafetySettings
    from curiobot.shared.loading import configured

    with pytest.raises(
        ConfigError, match=r"\[action.safety\] kind = 'off': must be 'clip', 'restrict' or 'restrict_greedy'"
    ):
        SafetySettings(kind="off")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="kind = 'off'"):
        configured(ActionConfig(), {"safety": "off"})
    with pytest.raises(ConfigError, match=r"\[action.safety\] creep_speed = 0.0"):
        SafetySettings(creep_speed=0.0)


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
    todo = [*(typing.get_type_hints(config.RunConfig)[s] for s in config.SECTIONS), config.Scenario]
    seen = 0
    while todo:  # every section and every table in one
        cls = todo.pop()
        seen += 1
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            hint = hints[f.name]
            if hint in (int, float):
                assert "low" in f.metadata, f"{cls.__name__}.{f.name} has no range"
            elif hint is str:  # a word is a Literal of its choices, checked by the loader
                assert (cls.__name__, f.name) in free, f"{cls.__name__}.{f.name} has no choices"
            elif config.choices(hint):
                assert getattr(cls(), f.name) in config.choices(hint)  # the default itself is allowed
            todo += config._tables(hint)
        config.check_settings(cls(), "default")
    assert seen == 14  # 6 sections, the scenario, 3 progress kinds, 2 error series, safety, hold, horizon


def test_a_range_refuses_just_outside_and_takes_its_edges():
    from curiobot.shared.config import ActionConfig, ConfigError, WorldConfig

    assert WorldConfig(dt=1.0).dt == 1.0 and WorldConfig(ticks_per_step=100).ticks_per_step == 100
    from curiobot.shared.config import HorizonSettings

    assert HorizonSettings(gamma=0.0).gamma == 0.0
    for bad in ({"dt": 0.0}, {"dt": 1.0000001}, {"ticks_per_step": 101}, {"dt": float("nan")}):
        with pytest.raises(ConfigError):
            WorldConfig(**bad)
    with pytest.raises(ConfigError, match=r"\[action.horizon\] gamma = 1.0: must lie in \[0, 1\)"):
        ActionConfig(horizon=HorizonSettings(gamma=1.0))
    with pytest.raises(ConfigError, match="must be finite"):
        from curiobot.shared.config import Scenario

        Scenario(robot=(float("inf"), 0.0, 0.0))


OLD_CURIOUS = """
[motivation]
progress = "trend"
trend_window = 200
lp_z = 1.0
optimism = 0.01
expert = "cell"

[action]
safety = "restrict"
reverse_creep = false
hold = 3
release_on_collision = true
forward_creep = "object"
corner_sonars = true
"""


def test_a_file_of_the_old_flat_form_loads_as_its_tables_say(tmp_path):
    """Issue 30: configuration files from before the tables still load, each old setting moved
    into its table (docs/configuration.md lists them)."""
    old = tmp_path / "old-curious.toml"
    old.write_text(OLD_CURIOUS)
    assert load_run_config([old]) == load_run_config([ROOT / "deploy" / "overlays" / "curious.toml"])
    cfg = load_run_config(settings={"motivation.lp_errors": "loo", "motivation.loo_sample": 8, "action.horizon": 0.5})
    assert cfg.motivation.errors.kind == "loo" and cfg.motivation.errors.sample == 8  # type: ignore[union-attr]
    assert cfg.action.horizon.gamma == 0.5


def test_a_strategy_table_merges_within_its_kind_and_is_replaced_by_another_kind(tmp_path):
    from curiobot.shared.config import PaperProgress, TrendProgress

    trend = tmp_path / "trend.toml"
    trend.write_text('[motivation.progress]\nkind = "trend"\nwindow = 400\n')
    z = tmp_path / "z.toml"
    z.write_text("[motivation.progress]\nz = 2.0\n")  # no kind: the kind below it
    assert load_run_config([trend, z]).motivation.progress == TrendProgress(window=400, z=2.0)
    paper = tmp_path / "paper.toml"
    paper.write_text('[motivation]\nprogress = "paper"\n')  # another kind: trend's settings go
    assert load_run_config([trend, paper]).motivation.progress == PaperProgress()
    with pytest.raises(ConfigError, match=r"\[motivation.progress\] kind 'paper' takes no setting 'z'"):
        load_run_config([z])
    # a table of one class keeps what a file below set when the kind changes
    margin = tmp_path / "margin.toml"
    margin.write_text("[action.safety]\nmargin = 0.3\n")
    restrict = tmp_path / "restrict.toml"
    restrict.write_text('[action]\nsafety = "restrict"\n')
    safety = load_run_config([margin, restrict]).action.safety
    assert (safety.kind, safety.margin) == ("restrict", 0.3)


def test_set_reaches_into_a_table_and_a_word_for_a_table_is_its_kind():
    cfg = load_run_config(settings={"motivation.progress": "trend", "motivation.progress.window": 50})
    assert (cfg.motivation.progress.kind, cfg.motivation.progress.window) == ("trend", 50)  # type: ignore[union-attr]
    cfg = load_run_config(settings={"action.safety.kind": "restrict", "action.hold.steps": 4})
    assert cfg.action.safety.kind == "restrict" and cfg.action.hold.steps == 4
    with pytest.raises(ConfigError, match=r"\[action.safety\] kind = \[1, 2\]: must be"):
        load_run_config(settings={"action.safety": [1, 2]})


def test_a_learner_file_of_the_old_flat_form_loads_and_continues(tmp_path):
    import json
    import zipfile

    import numpy as np

    from curiobot.services.motivation import Learner
    from curiobot.shared.config import MotivationConfig, TrendProgress

    cfg = MotivationConfig(split_threshold=30, progress=TrendProgress(window=50, z=0.5))
    learner = Learner(3, 2, cfg, seed=4)
    rng = np.random.default_rng(0)
    data = [(x, x[:2] * 0.7) for x in rng.uniform(0, 1, (120, 3))]
    for x, y in data[:80]:
        learner.observe(x, y)
    learner.save(tmp_path / "new.npz")
    with np.load(tmp_path / "new.npz") as f:
        arrays = {k: f[k] for k in f.files}
    header = json.loads(bytes(arrays["header"]).decode())
    flat = {k: v for k, v in header["config"].items() if k not in ("progress", "errors")}
    header["config"] = flat | {"progress": "trend", "trend_window": 50, "lp_z": 0.5, "optimism": 0.01}
    header["config"] |= {"lp_errors": "arrival"}  # as 0.x wrote it
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / "old.npz", **arrays)
    assert zipfile.is_zipfile(tmp_path / "old.npz")
    old = Learner.load(tmp_path / "old.npz")
    assert old.cfg == cfg
    for x, y in data[80:]:
        assert old.observe(x, y) == learner.observe(x, y)
