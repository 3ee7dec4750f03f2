"""The one split tree that action selection and the reward hub apply ``Split`` messages to."""

from __future__ import annotations

import numpy as np

from curiobot.services.motivation import Learner
from curiobot.shared.bins import MotorBins
from curiobot.shared.config import MotivationConfig
from curiobot.shared.messages import Split
from curiobot.shared.regions import Applied, SplitTree


def test_the_tree_built_from_the_learners_splits_places_every_point_where_the_learner_does():
    learner = Learner(5, 2, MotivationConfig(split_threshold=20), seed=3, bins=MotorBins(offset=2))
    tree = SplitTree(5)
    rng = np.random.default_rng(5)
    splits = 0
    for x in rng.uniform(0, 1, (600, 5)).astype(np.float32):
        obs = learner.observe(x, np.array([x[0] > 0.4, x[3] * x[4]]))
        if obs.split is not None:
            assert tree.apply(obs.split) is Applied.APPLIED
            splits += 1
    assert splits >= 10 and sorted(tree.ids) == sorted(r.id for r in learner.leaves())
    for p in rng.uniform(0, 1, (500, 5)).astype(np.float32):
        here = learner.region_of(p)
        assert tree.leaf_of(p) == here and tree.follow(0, p) == here  # by box, and down the splits


def test_a_repeat_changes_nothing_and_a_split_that_does_not_fit_is_refused():
    tree = SplitTree(3)
    first = Split(parent=0, dim=1, value=0.5, low=1, high=2)
    assert tree.apply(first) is Applied.APPLIED
    before = (list(tree.ids), tree.lower.copy(), tree.upper.copy())
    assert tree.apply(first) is Applied.REPEAT
    for bad in (
        Split(parent=7, dim=0, value=0.5, low=3, high=4),  # an unknown parent
        Split(parent=1, dim=0, value=0.5, low=2, high=3),  # a child already a leaf
        Split(parent=1, dim=3, value=0.5, low=3, high=4),  # a dimension the space has not
    ):
        assert tree.fits(bad) is tree.apply(bad) is Applied.UNPLACEABLE
    assert tree.ids == before[0] and (tree.lower == before[1]).all() and (tree.upper == before[2]).all()
    assert tree.follow(0, None) == 1  # no point: the low child
    assert tree.leaf_of(np.array([0.2, 0.7, 1.0])) == 2  # the space's upper edge is inside
    tree.load([5], np.zeros((1, 3)), np.ones((1, 3)))  # a restart: a table's leaves, no splits
    assert tree.ids == [5] and tree.follow(0, None) == 0 and tree.splits == {}
