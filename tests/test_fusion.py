"""Fusion: S(t) in [0,1], 25 named dimensions, documented "nothing seen" encodings, events."""

from __future__ import annotations

import numpy as np
import pytest

from curiobot.services.fusion.core import FusionCore
from curiobot.services.world.core import WorldCore
from curiobot.shared.config import FusionConfig, WorldConfig
from curiobot.shared.layout import INDEX, SENSOR_LAYOUT, SENSOR_NAMES
from curiobot.shared.loading import load_run_config
from curiobot.shared.messages import Blob, Fiducial, Raw


def raw(**kw) -> Raw:
    base = dict(
        t=1,
        sim_time=0.1,
        sonar=(5.0,) * 16,
        bumpers=(False,) * 3,
        beams=(False, False),
        gripper=0.0,
        pose=(0.0, 0.0, 0.0),
        goal=(1.0, 0.0),
    )
    return Raw(**{**base, **kw})


def fusion(goal_event: str = "grip") -> FusionCore:
    return FusionCore(FusionConfig(WorldConfig(), goal_event))


def test_layout_has_25_named_entries():
    assert len(SENSOR_LAYOUT) == 25 and len(set(SENSOR_NAMES)) == 25
    assert INDEX["sonar_0"] == 0 and INDEX["blob_x"] == 24
    assert all(d.meaning for d in SENSOR_LAYOUT)


def test_every_value_is_in_unit_range_over_a_random_run():
    cfg = load_run_config(scenario="full")
    world = WorldCore(cfg.world, cfg.scenario, 0)
    f = fusion()
    rng = np.random.default_rng(0)
    values = [f.fuse(world.reset()).s]
    for _ in range(3000):
        r = world.step(rng.uniform(-0.5, 0.5), rng.uniform(-0.24, 0.24), rng.choice(["open", "close", "none"]))
        values.append(f.fuse(r).s)
    arr = np.array(values)
    assert arr.shape == (3001, 25)
    assert arr.min() >= 0.0 and arr.max() <= 1.0
    assert arr[:, :16].min() < 0.2  # it did get near walls


def test_nothing_seen_is_encoded_as_documented():
    s = fusion().fuse(raw()).s
    assert s[INDEX["fiducial_x"]] == 1.0 and s[INDEX["fiducial_y"]] == 0.5
    assert s[INDEX["blob_area"]] == 0.0 and s[INDEX["blob_x"]] == 0.5
    assert s[:16] == (1.0,) * 16


def test_seen_things_are_normalised():
    p = fusion().fuse(raw(fiducials=(Fiducial(1, 4.0, -4.0),), blobs=(Blob("red", 480.0, 20.0),)))
    assert p.s[INDEX["fiducial_x"]] == pytest.approx(0.5)
    assert p.s[INDEX["fiducial_y"]] == pytest.approx(0.25)
    assert p.s[INDEX["blob_area"]] == pytest.approx(0.1)
    assert p.s[INDEX["blob_x"]] == pytest.approx(0.25)
    assert p.fiducial_seen and (p.fiducial_x, p.fiducial_y) == (4.0, -4.0)


def test_salient_events():
    f = fusion()
    hit = f.fuse(raw(bumpers=(False, False, True), contacts=("goal", "wall")))
    assert hit.collision and hit.collided_with == "wall"
    goal_only = f.fuse(raw(t=2, stall=True, contacts=("goal",)))
    assert goal_only.collided_with == "goal"
    grip = f.fuse(raw(t=3, gripped=True, holding=True, beams=(True, False)))
    assert grip.grip and grip.goal_reached and grip.s[INDEX["gripper_beam"]] == 1.0
    beam = fusion("beam").fuse(raw(beams=(False, True)))
    assert beam.goal_reached and beam.s[INDEX["gripper_beam"]] == 0.5
    assert not fusion().fuse(raw(beams=(False, True))).goal_reached


def test_a_republished_raw_is_not_fused_twice():
    f = fusion()
    first = f.on_raw(raw(t=5))
    assert f.on_raw(raw(t=5)) == first
    assert f.on_raw(raw(t=4)) == []
