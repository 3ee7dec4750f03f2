"""The scripted tutor: a documented model of a person watching the robot.

The person sees the robot and the goal object (the true poses in ``world/raw``). At
each step they are paying attention with probability ``attention``; when they are,
they judge the one step of motion they saw ``delay`` steps ago (their reaction time),
and name that step in the reward (``about``, unless ``credit_step`` is off), so the hub
credits the region and motor bin the robot was in then.

The plain tutor rewards approach only: if in the judged step the robot came closer to
the object by more than ``min_progress`` metres they send +``reward``, if it went away
by as much they send -``reward``, otherwise nothing.

The rich tutor (``rich``) is a model of one plausible person who also cares how the
robot handles the object. For the judged step, the first rule that applies sends one
reward:
1. a grip happened: +2 ``reward``;
2. the paddles closed while the object was between them (a beam broken): +``reward``;
3. approach / retreat, as the plain tutor;
4. farther than 0.3 m from the object, the robot turned toward it (the bearing to the
   object shrank by more than ``min_turn_deg``): +``turn_reward``; away: -``turn_reward``.
In the gripping scenario the distance never changes, so the plain tutor is silent
there; the rich one is not.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from curiobot.shared.config import TutorConfig
from curiobot.shared.messages import TUTOR_USER, Raw, TutorReward, TutorSeen
from curiobot.shared.steps import Answers

NEAR = 0.3
"""m: closer than this, turning is not judged (the object is in reach)."""


@dataclass(frozen=True)
class Seen:
    """What the person took in of one step."""

    t: int
    distance: float
    bearing: float
    """|angle| of the object off the robot's heading, radians."""
    closure: float
    between: bool
    """the object breaks a gripper beam."""
    gripped: bool


def seen(raw: Raw) -> Seen:
    x, y, h = raw.pose
    dx, dy = raw.goal[0] - x, raw.goal[1] - y
    bearing = abs(math.remainder(math.atan2(dy, dx) - h, math.tau))
    return Seen(raw.t, math.hypot(dx, dy), bearing, raw.gripper, any(raw.beams), raw.gripped)


class ScriptedTutor:
    def __init__(self, cfg: TutorConfig, seed: int | np.random.SeedSequence = 0, sender: str = "scripted") -> None:
        self.cfg, self.sender = cfg, sender
        self.rng = np.random.default_rng(seed)
        self._seen: deque[Seen] = deque(maxlen=cfg.delay + 2)
        self.answers: Answers[TutorReward | TutorSeen] = Answers()
        """the last step judged and what was said of it (``shared/steps.py``)."""
        self.stood_aside_at: int | None = None
        """stand-in: the step at which someone else's first reward came (silent from then on)."""

    def on_raw(self, raw: Raw) -> list[TutorReward | TutorSeen]:
        """This step's reward (if the tutor is watching and something happened), then the
        verdict ``TutorSeen(t)``. A re-published raw(t) is not judged twice: the same answer is
        repeated (a restarted hub may be waiting for it; the hub takes a reward id once). A
        reward's id is its step + 1, so a restarted tutor sends no id twice for two rewards."""
        if self.stood_aside_at is not None:
            return []
        if self.answers.answered(raw.t):
            return self.answers.again(raw.t)
        rewards = self._judge_step(raw)
        return self.answers.said(raw.t, [*rewards, TutorSeen(raw.t, self.sender, rewards[0].id if rewards else 0)])

    def on_tutor(self, msg: TutorReward) -> list[TutorReward | TutorSeen]:
        """Stand-in: another tutor's first reward (a person's key press) silences this one."""
        if self.cfg.stand_in and (msg.user, msg.sender) != (TUTOR_USER, self.sender) and self.stood_aside_at is None:
            self.stood_aside_at = max(self.answers.t, 0)
        return []

    def _judge_step(self, raw: Raw) -> list[TutorReward]:
        self._seen.append(seen(raw))
        watching = self.rng.random() < self.cfg.attention
        if not watching or len(self._seen) < self.cfg.delay + 2:
            return []
        before, now = self._seen[0], self._seen[1]
        judged = self.judge(before, now)
        if judged is None:
            return []
        value, note = judged
        about = now.t if self.cfg.credit_step else -1
        return [TutorReward(t=raw.t, value=value, note=note, sender=self.sender, id=raw.t + 1, about=about)]

    def judge(self, before: Seen, now: Seen) -> tuple[float, str] | None:
        """The reward for the motion from ``before`` to ``now`` (one step), or None."""
        cfg = self.cfg
        if cfg.rich and now.gripped:
            return 2 * cfg.reward, "grip"
        if cfg.rich and before.between and now.closure > before.closure:
            return cfg.reward, "closing on the object"
        approach = before.distance - now.distance
        if abs(approach) > cfg.min_progress:
            value = cfg.reward if approach > 0 else -cfg.reward
            return value, f"{'closer' if approach > 0 else 'further'} by {abs(approach):.2f} m"
        turn = before.bearing - now.bearing
        if cfg.rich and now.distance > NEAR and abs(turn) > math.radians(cfg.min_turn_deg):
            value = cfg.turn_reward if turn > 0 else -cfg.turn_reward
            return value, f"turned {'toward' if turn > 0 else 'away from'} the object by {math.degrees(abs(turn)):.0f}°"
        return None
