"""The reward hub core: attributes each step's rewards to the region of SM(t-1).

Per step t it joins ``percept(t)`` (the events) with ``learning(t)`` (the region of
SM(t-1), and any split) and returns ``rewards(t)``: the events earned, the region
they went to and the eq.-2 terms that changed. Kinds: collision (a penalty; touching
the goal object is not penalised), grip, fiducial progress (the decrease of |x| plus
the decrease of |y| between successive sightings) and tutor. Tutor rewards are
checked when they arrive, answered with an ack, and folded in at the next step,
stamped with that step. On a split the children inherit the parent's histories.
"""

from __future__ import annotations

import math

from services.rewards.history import RewardHistory
from shared.config import RewardsConfig
from shared.messages import Learning, Percept, RewardEvent, Rewards, RewardTerm, TutorAck, TutorReward


class RewardsCore:
    def __init__(self, cfg: RewardsConfig) -> None:
        self.cfg = cfg
        self.histories: dict[tuple[int, str], RewardHistory] = {}
        self._percepts: dict[int, Percept] = {}
        self._learning: dict[int, Learning] = {}
        self._tutor: list[float] = []
        self._last_fiducial: tuple[float, float] | None = None
        self._last: Rewards | None = None
        self.t = -1
        self.region = -1
        self.totals: dict[str, float] = {}

    # --- inputs --------------------------------------------------------------------
    def on_percept(self, msg: Percept) -> list[Rewards]:
        self._percepts[msg.t] = msg
        return self._join(msg.t)

    def on_learning(self, msg: Learning) -> list[Rewards]:
        self._learning[msg.t] = msg
        return self._join(msg.t)

    def on_tutor(self, msg: TutorReward) -> list[TutorAck]:
        """Check a tutor reward; queue it for the next step or refuse it with a reason."""
        reason = self.refusal(msg.value)
        if reason is None:
            self._tutor.append(msg.value)
        return [
            TutorAck(
                t=self.t,
                sender=msg.sender,
                id=msg.id,
                accepted=reason is None,
                reason=reason or "",
                value=msg.value,
                region=self.region,
            )
        ]

    def refusal(self, value: float) -> str | None:
        if not math.isfinite(value):
            return f"{value} is not a finite number"
        bound = self.cfg.tutor_bound
        if abs(value) > bound:
            return f"{value:g} is outside [-{bound:g}, {bound:g}]"
        return None

    # --- the step ------------------------------------------------------------------
    def _join(self, t: int) -> list[Rewards]:
        if self._last is not None and t == self._last.t:
            # A re-published input of the step already done: repeat the answer.
            self._percepts.pop(t, None)
            self._learning.pop(t, None)
            return [self._last]
        if t not in self._percepts or t not in self._learning:
            return []
        percept, learning = self._percepts.pop(t), self._learning.pop(t)
        for store in (self._percepts, self._learning):
            for old in [k for k in store if k < t]:
                del store[old]
        out = self.step(percept, learning)
        self._last = out
        return [out]

    def step(self, percept: Percept, learning: Learning) -> Rewards:
        t, region = percept.t, learning.region
        cfg = self.cfg
        events: list[RewardEvent] = []
        if percept.collision and percept.collided_with != "goal":
            events.append(RewardEvent("collision", cfg.collision_penalty))
        if percept.grip:
            events.append(RewardEvent("grip", cfg.grip_reward))
        if percept.fiducial_seen:
            x, y = percept.fiducial_x, percept.fiducial_y
            if self._last_fiducial is not None:
                px, py = self._last_fiducial
                events.append(RewardEvent("fiducial", (abs(px) - abs(x)) + (abs(py) - abs(y))))
            self._last_fiducial = (x, y)
        events.extend(RewardEvent("tutor", v) for v in self._tutor)
        self._tutor.clear()
        changed: set[tuple[int, str]] = set()
        if region >= 0:
            for ev in events:
                self._history(region, ev.kind).add(t, ev.value)
                changed.add((region, ev.kind))
                self.totals[ev.kind] = self.totals.get(ev.kind, 0.0) + ev.value
        if learning.split is not None:
            changed |= self._inherit(learning.split.parent, (learning.split.low, learning.split.high))
        self.t, self.region = t, region
        terms = tuple(RewardTerm(r, k, self.histories[(r, k)].value(t)) for r, k in sorted(changed))
        return Rewards(t=t, region=region, events=tuple(events), terms=terms)

    def _history(self, region: int, kind: str) -> RewardHistory:
        h = self.histories.get((region, kind))
        if h is None:
            h = self.histories[(region, kind)] = RewardHistory(self.cfg.history, self.cfg.phi)
        return h

    def _inherit(self, parent: int, children: tuple[int, int]) -> set[tuple[int, str]]:
        changed = set()
        for (r, kind), h in list(self.histories.items()):
            if r == parent:
                for c in children:
                    self.histories[(c, kind)] = h.copy()
                    changed.add((c, kind))
        return changed

    def term(self, region: int, kind: str, t: int) -> float:
        h = self.histories.get((region, kind))
        return h.value(t) if h is not None else 0.0
