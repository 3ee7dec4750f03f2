"""The scripted tutor: a documented model of a person watching the robot.

The person sees the robot and the goal object (the true poses in ``world/raw``). At
each step they are paying attention with probability ``attention``; when they are,
they judge the one step of motion they saw ``delay`` steps ago (their reaction time):
if in that step the robot came closer to the object by more than ``min_progress``
metres they send +``reward``, if it went away by as much they send -``reward``,
otherwise nothing. The reward hub credits it to the region the robot is in when it
arrives, so the longer the delay, the more often the credit lands on the wrong
region, as with a real person. Used by the interactive condition in unattended runs.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from shared.config import TutorConfig
from shared.messages import Raw, TutorReward


class ScriptedTutor:
    def __init__(self, cfg: TutorConfig, seed: int | np.random.SeedSequence = 0, sender: str = "scripted") -> None:
        self.cfg, self.sender = cfg, sender
        self.rng = np.random.default_rng(seed)
        self._distance: deque[float] = deque(maxlen=cfg.delay + 2)
        self._sent = 0

    def on_raw(self, raw: Raw) -> list[TutorReward]:
        x, y, _ = raw.pose
        self._distance.append(math.hypot(raw.goal[0] - x, raw.goal[1] - y))
        watching = self.rng.random() < self.cfg.attention
        if not watching or len(self._distance) < self.cfg.delay + 2:
            return []
        before, seen = self._distance[0], self._distance[1]
        approach = before - seen
        if abs(approach) <= self.cfg.min_progress:
            return []
        self._sent += 1
        value = self.cfg.reward if approach > 0 else -self.cfg.reward
        note = f"{'closer' if approach > 0 else 'further'} by {abs(approach):.2f} m"
        return [TutorReward(t=raw.t, value=value, note=note, sender=self.sender, id=self._sent)]
