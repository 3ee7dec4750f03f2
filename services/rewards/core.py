"""The reward hub core: attributes each step's rewards to the (region, bin) of SM(t-1).

Per step t it joins ``percept(t)`` (the events) with ``learning(t)`` (the region and
motor bin of SM(t-1), and any split) and returns ``rewards(t)``: the events earned,
the (region, bin) they went to and the eq.-2 terms that changed. The kinds and the rules
that earn them are the table of ``shared/reward_kinds.py``: collision (a penalty; touching
the goal object is not penalised), grip, fiducial progress (the decrease of the distance
sqrt(x² + y²) between successive sightings by default, or of |x| plus |y| with
``fiducial_reward = "xy"``, the first reading: it pulls a rotating robot toward a bearing of
±90°, the edge of the finder's view) and tutor.

Tutor rewards are checked when they arrive. One that names the step it judged
(``about``) is credited to that step's (region, bin) — to the child holding the
exemplar if that region has split since — stamped with that step, and acknowledged
once credited; one about a step in the future or long past is refused with the
reason. One without ``about`` is folded in at the next step (the old behaviour). On a
split the children inherit the parent's histories, bin by bin.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from curiobot.services.rewards.history import RewardHistory
from curiobot.shared import reward_kinds
from curiobot.shared.config import RewardsConfig, WorldConfig
from curiobot.shared.layout import SM_DIM, normalise_motor
from curiobot.shared.messages import (
    TUTOR_USER,
    Learning,
    Motor,
    Percept,
    RewardEvent,
    Rewards,
    RewardTerm,
    TutorAck,
    TutorReward,
    TutorSeen,
)
from curiobot.shared.regions import Applied, SplitTree
from curiobot.shared.reward_kinds import TUTOR
from curiobot.shared.steps import Answers

Key = tuple[int, int, str]
"""(region, motor bin, reward kind)."""


class RewardsCore:
    def __init__(self, cfg: RewardsConfig, world: WorldConfig | None = None, judged: bool = False) -> None:
        """``judged``: a scripted tutor judges every step (``TutorSeen``); step t is joined only
        with its verdict on raw(t) and the reward that verdict names (zenoh's subscriber
        threads may hand the two over in either order)."""
        self.cfg = cfg
        self.world = world or WorldConfig()
        self.judged = judged
        self._verdicts: dict[int, TutorSeen] = {}
        """step -> the tutor's verdict on it, until the step is joined."""
        self._heard: dict[tuple[str, str], deque[int]] = {}
        """(user, sender) -> the ids of its last rewards (a repeated one is taken once)."""
        self.histories: dict[Key, RewardHistory] = {}
        self._percepts: dict[int, Percept] = {}
        self._learning: dict[int, Learning] = {}
        self._tutor: list[TutorReward] = []
        """tutor rewards with no step named: credited to the next step joined, acknowledged then."""
        self.tutor_counts = {"received": 0, "credited": 0, "refused": 0}
        """the tutor rewards the hub heard (each id once), credited and refused: what its acks say."""
        self._waiting: list[TutorReward] = []
        """tutor rewards about a step the hub has not reached yet."""
        self._credited: list[tuple[int, int, int, float]] = []
        """(about, region, bin, value) credited between steps, reported in the next rewards."""
        self.rules = [(k.name, k.rule(cfg)) for k in reward_kinds.KINDS if k.rule is not None]
        """(kind, rule) of every kind a percept earns (``shared/reward_kinds.py``), in the table's order."""
        self.answers: Answers[Rewards] = Answers()
        """the last step joined and its rewards (``shared/steps.py``)."""
        self.t = -1
        self.region = -1
        self.bin = 0
        self.totals: dict[str, float] = {}
        self._where: dict[int, tuple[int, int]] = {}
        """step k -> (region, bin) of its exemplar SM(k-1), for the last tutor_window steps."""
        self._s: dict[int, tuple[float, ...]] = {}
        self._m: dict[int, tuple[float, float, float]] = {}
        self.tree = SplitTree(SM_DIM)
        """the learner's regions, from its splits (``shared/regions.py``): a tutor reward about
        an earlier step is credited to the leaf that holds that step's exemplar now."""

    # --- inputs --------------------------------------------------------------------
    def on_percept(self, msg: Percept) -> list[Rewards | TutorAck]:
        if self._answered(msg.t):
            return self._join(msg.t)
        self._percepts[msg.t] = msg
        self._s[msg.t] = msg.s
        return self._join(msg.t)

    def on_learning(self, msg: Learning) -> list[Rewards | TutorAck]:
        if not self._answered(msg.t):
            self._learning[msg.t] = msg
        return self._join(msg.t)

    def _answered(self, t: int) -> bool:
        """Whether step t is one this hub has joined: its percept and learning came before
        (one key keeps its order), so another one is a repeat or a forgery and changes
        nothing (``_join`` repeats the answer, or says nothing for an older step)."""
        return self.answers.answered(t)

    def on_motor(self, msg: Motor) -> list[Rewards | TutorAck]:
        """M(t), to know the exemplar SM(t) a later tutor reward may be about."""
        w = self.world
        self._m[msg.t] = normalise_motor(
            msg.translational, msg.rotational, msg.gripper, w.max_translational, w.max_rotational
        )
        return []

    def on_tutor_seen(self, msg: TutorSeen) -> list[Rewards | TutorAck]:
        if not self.judged or self.answers.answered(msg.t):
            return []
        self._verdicts[msg.t] = msg
        return self._join_pending()

    def on_tutor(self, msg: TutorReward) -> list[Rewards | TutorAck]:
        """Check a tutor reward; credit it, queue it, or refuse it with a reason. A reward id
        heard before from the same sender (a repeated answer) is taken once. With a judging
        tutor, the reward may be what a step's join was waiting for."""
        if msg.id > 0:
            heard = self._heard.setdefault((msg.user, msg.sender), deque(maxlen=1024))
            if msg.id in heard:
                return []
            heard.append(msg.id)
        self.tutor_counts["received"] += 1
        acks: list[Rewards | TutorAck] = list(self._check_tutor(msg))
        return [*acks, *self._join_pending()] if self.judged else acks

    def _check_tutor(self, msg: TutorReward) -> list[TutorAck]:
        reason = self.refusal(msg.value) or self._refuse_about(msg.about)
        if reason is not None:
            return [self._ack(msg, reason)]
        if msg.about < 0:
            self._tutor.append(msg)  # acknowledged with the step it is credited to, once joined
            return []
        if msg.about > self.t:
            self._waiting.append(msg)
            return []
        return [self._credit(msg)]

    def refusal(self, value: float) -> str | None:
        if not math.isfinite(value):
            return f"{value} is not a finite number"
        bound = self.cfg.tutor_bound
        if abs(value) > bound:
            return f"{value:g} is outside [-{bound:g}, {bound:g}]"
        return None

    def _refuse_about(self, about: int) -> str | None:
        if about < 0:
            return None
        lead, window = self.cfg.tutor_lead, self.cfg.tutor_window
        if about > self.t + lead:
            return f"step {about} is in the future (the hub is at step {self.t})"
        if about < max(self.t - window, 1):
            return f"step {about} is too old (the hub is at step {self.t}; at most {window} steps back)"
        return None

    def _ack(self, msg: TutorReward, reason: str | None, region: int = -1, about: int = -1, b: int = -1) -> TutorAck:
        self.tutor_counts["refused" if reason else "credited"] += 1
        return TutorAck(
            t=self.t,
            sender=msg.sender,
            user=msg.user,
            id=msg.id,
            accepted=reason is None,
            reason=reason or "",
            value=msg.value,
            region=region,
            about=about,
            bin=b,
        )

    def _credit(self, msg: TutorReward) -> TutorAck:
        where = self._where.get(msg.about)
        if where is None or where[0] < 0:
            return self._ack(msg, f"step {msg.about} taught the robot nothing (no region to credit)")
        region, b = self._leaf_now(msg.about, where[0]), where[1]
        self._history(region, b, TUTOR).add(msg.about, msg.value)
        self._credited.append((msg.about, region, b, msg.value))
        self.totals[TUTOR] = self.totals.get(TUTOR, 0.0) + msg.value
        return self._ack(msg, None, region, msg.about, b)

    def _leaf_now(self, step: int, region: int) -> int:
        """The leaf that holds step ``step``'s exemplar now (its region may have split since)."""
        # SM(k-1) as the learner saw it (float32), built only when a reward needs it
        s, m = self._s.get(step - 1), self._m.get(step - 1)
        sm = np.asarray(s + m, dtype=np.float32) if s is not None and m is not None else None
        return self.tree.follow(region, sm)  # exemplar unknown (its motor never came): the low child

    # --- the step ------------------------------------------------------------------
    def _join(self, t: int) -> list[Rewards | TutorAck]:
        if self.answers.answered(t):  # a re-published input of the step just done: its answer; older: nothing
            return [*self.answers.again(t)]  # (a list of the wider type)
        if t not in self._percepts or t not in self._learning or not self._judged_up_to(t):
            return []
        percept, learning = self._percepts.pop(t), self._learning.pop(t)
        for old in [k for k in self._verdicts if k <= t]:
            del self._verdicts[old]
        for store in (self._percepts, self._learning):
            for old in [k for k in store if k < t]:
                del store[old]
        arrived, self._tutor = self._tutor, []
        out = self.step(percept, learning, [r.value for r in arrived])
        self.answers.said(t, [out])
        acks = [self._credited_on_arrival(r, out) for r in arrived]
        acks += [self._credit(w) for w in self._waiting if w.about <= t]
        self._waiting = [w for w in self._waiting if w.about > t]
        return [out, *acks]

    def _credited_on_arrival(self, msg: TutorReward, out: Rewards) -> TutorAck:
        """The ack of a reward that named no step: it went to the step just joined, its cell."""
        if out.region < 0:
            return self._ack(msg, f"step {out.t} taught the robot nothing (no region to credit)")
        return self._ack(msg, None, out.region, out.t, out.bin)

    def _join_pending(self) -> list[Rewards | TutorAck]:
        """Join the oldest step whose percept and learning are both in (the verdict may have
        been all it lacked)."""
        ready = [t for t in self._percepts if t in self._learning and not self.answers.answered(t)]
        return self._join(min(ready)) if ready else []

    def _judged_up_to(self, t: int) -> bool:
        if not self.judged:
            return True
        v = self._verdicts.get(t)
        # the reward the verdict names is the scripted tutor's own: from its user, whoever else
        # sends a reward under its name and id
        return v is not None and (v.reward == 0 or v.reward in self._heard.get((TUTOR_USER, v.sender), ()))

    def step(self, percept: Percept, learning: Learning, tutor: Sequence[float] = ()) -> Rewards:
        """Step t's rewards: its events (``tutor``: the values of tutor rewards that named no
        step, credited here), credited to the region of SM(t-1), and the terms that changed."""
        t, region, b = percept.t, learning.region, learning.bin
        self._remember(t, region, b)
        events: list[RewardEvent] = []
        for kind, rule in self.rules:
            value = rule(percept)
            if value is not None:
                events.append(RewardEvent(kind, value))
        events.extend(RewardEvent(TUTOR, v) for v in tutor)
        changed: set[tuple[int, int, str]] = set()
        if region >= 0:
            for ev in events:
                self._history(region, b, ev.kind).add(t, ev.value)
                changed.add((region, b, ev.kind))
                self.totals[ev.kind] = self.totals.get(ev.kind, 0.0) + ev.value
        changed |= {(r, cb, TUTOR) for _, r, cb, _ in self._credited}
        self._credited.clear()
        if learning.split is not None and self.tree.apply(learning.split) is Applied.APPLIED:
            changed |= self._inherit(learning.split.parent, (learning.split.low, learning.split.high))
        self.t, self.region, self.bin = t, region, b
        terms = tuple(RewardTerm(r, k, self.histories[(r, cb, k)].value(t), cb) for r, cb, k in sorted(changed))
        return Rewards(t=t, region=region, events=tuple(events), terms=terms, bin=b)

    def _remember(self, t: int, region: int, b: int) -> None:
        """Where step t's exemplar went (S and M of step t-1 stay in _s and _m for splits)."""
        self._where[t] = (region, b)
        keep = self.cfg.tutor_window + self.cfg.tutor_lead + 2
        if t % keep == 0:  # forget what no tutor reward may be about any more (amortised)
            for store in (self._where, self._s, self._m):
                for old in [k for k in store if k < t - keep]:
                    del store[old]

    def _history(self, region: int, b: int, kind: str) -> RewardHistory:
        h = self.histories.get((region, b, kind))
        if h is None:
            h = self.histories[(region, b, kind)] = RewardHistory(self.cfg.history, self.cfg.phi)
        return h

    def _inherit(self, parent: int, children: tuple[int, int]) -> set[tuple[int, int, str]]:
        changed = set()
        for (r, b, kind), h in list(self.histories.items()):
            if r == parent:
                for c in children:
                    self.histories[(c, b, kind)] = h.copy()
                    changed.add((c, b, kind))
        return changed

    def term(self, region: int, kind: str, t: int, b: int = 0) -> float:
        h = self.histories.get((region, b, kind))
        return h.value(t) if h is not None else 0.0
