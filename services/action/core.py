"""The action core: joins percept(t), learning(t) and rewards(t), returns motor(t).

Greedy with probability 1 - epsilon: eq. 3 by ``select_exact`` under the run's
condition; otherwise (and always in the random baseline) a uniform allowed action. With
``[action.hold] steps = k`` a command is kept for up to k steps while the filter passes it as is;
with ``[action] persist`` eq. 3 keeps its last command while that command's cell is still
among the best (a tie broken toward it).
With ``[action.horizon] gamma`` > 0 a cell is also worth gamma · its continuation: each step
the cell executed last is moved toward eq. 3's best value at the new S(t) (Q-learning's
target over cells, at ``rate``), so the valuation looks one choice past the next step.
The translational command then passes the safety filter (under ``[action.safety] kind =
"restrict"`` both choices are made among the commands within its bounds already; under
"restrict_greedy" only eq. 3's).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from curiobot.services.action.conditions import Valuation
from curiobot.services.action.mirror import RegionMirror
from curiobot.services.action.safety import RESTRICTED, allowed_translational, safe_translational
from curiobot.services.action.select import MotorSpace, best_value, select_exact
from curiobot.shared.bins import MotorBins
from curiobot.shared.config import ActionConfig, Scenario, WorldConfig
from curiobot.shared.layout import denormalise_motor, normalise_motor
from curiobot.shared.messages import Learning, Motor, Percept, RegionTable, Rewards
from curiobot.shared.steps import StepJoin


class ActionCore:
    def __init__(
        self,
        cfg: ActionConfig,
        world: WorldConfig,
        scenario: Scenario,
        valuation: Valuation,
        seed: int | np.random.SeedSequence = 0,
        bins: MotorBins | None = None,
        prior: float = 0.0,
    ) -> None:
        self.cfg, self.world, self.valuation = cfg, world, valuation
        self.motor_space = MotorSpace(scenario.translational, scenario.rotational, scenario.gripper)
        self.rng = np.random.default_rng(seed)
        self.mirror = RegionMirror(bins=bins, prior=prior, horizon=cfg.horizon.gamma if valuation.greedy else 0.0)
        self.steps: StepJoin[Motor] = StepJoin(("percept", "learning", "rewards"))
        """step t's three inputs, joined, and the last command (``shared/steps.py``)."""
        # the command being held (``[action.hold]``): its normalised action, whether eq. 3 chose it
        self._held: tuple[np.ndarray, bool] | None = None
        self._hold_left = 0
        self._restrict_greedy, self._restrict_random = RESTRICTED[cfg.safety.kind]
        self._executed: np.ndarray | None = None
        """SM of the last command as the filter passed it (normalised), while a horizon is on."""

    def on_percept(self, msg: Percept) -> list[Motor]:
        return self._join(msg.t, "percept", msg)

    def on_learning(self, msg: Learning) -> list[Motor]:
        if not self._answered(msg.t):
            self.mirror.on_learning(msg)
        return self._join(msg.t, "learning", msg)

    def on_rewards(self, msg: Rewards) -> list[Motor]:
        if not self._answered(msg.t):
            self.mirror.on_rewards(msg)
        return self._join(msg.t, "rewards", msg)

    def _answered(self, t: int) -> bool:
        """Whether step t is one this core has answered: another input of it is a repeat or
        a forgery and changes nothing (``_join`` repeats the answer; ``shared/steps.py``)."""
        return self.steps.answered(t)

    def on_regions(self, table: RegionTable) -> list[Motor]:
        self.mirror.load(table)
        return []

    def _join(self, t: int, kind: str, msg: Any) -> list[Motor]:
        steps = self.steps
        if steps.answered(t):
            return steps.again(t)  # a re-published input: repeat the command
        got, repeated = steps.add(t, kind, msg)
        if got is None:
            # An input of step t again: the world re-published raw(t), so step t is stuck, maybe
            # because a restarted service never got motor(t-1). Say it again (all take it once).
            last = steps.latest
            return [last] if repeated and last is not None and last.t == t - 1 else []
        percept = got["percept"]
        return steps.said(t, [self.decide(t, percept.s, blocked=percept.collision)])

    def decide(self, t: int, s: tuple[float, ...], blocked: bool = False) -> Motor:
        """motor(t) at S(t); ``blocked``: the robot collided in the step that led to S(t)."""
        space = greedy_space = self.motor_space
        if self._restrict_greedy and space.translational:
            v_low, v_high = allowed_translational(s, self.cfg.safety, self.world)
            greedy_space = dataclasses.replace(space, v_low=v_low, v_high=v_high)
            if self._restrict_random:
                space = greedy_space
        if self.mirror.horizon:
            self._learn_continuation(t, s, greedy_space)
        released = blocked and self.cfg.hold.release_on_collision
        if self._hold_left > 0 and self._held is not None and not released:
            held = self._keep(t, s, *self._held)
            if held is not None:
                self._hold_left -= 1
                return held
        explore = self.rng.random() < self.cfg.epsilon
        choice = None
        if self.valuation.greedy and not explore:
            keep = self._persisting(s, blocked)
            choice = select_exact(self.mirror, np.asarray(s), t, self.valuation, greedy_space, self.rng, keep)
        if choice is None:
            action = space.sample(self.rng)
            region, b = self.mirror.cell_of(np.concatenate([s, action]))
            expected, greedy = self.valuation.value(self.mirror, region, b, t), False
        else:
            action, region, b, expected, greedy = choice.action, choice.region, choice.bin, choice.value, True
        self._held, self._hold_left = (action, greedy), self.cfg.hold.steps - 1
        return self._motor(t, s, action, region, b, expected, greedy)

    def _persisting(self, s: tuple[float, ...], blocked: bool) -> np.ndarray | None:
        """The command to keep if its cell is still among the best (``[action] persist``): the
        last one chosen, unless the robot was blocked or the filter would cut its speed."""
        if not self.cfg.persist or self._held is None or blocked:
            return None
        action = self._held[0]
        return action if self._passes_filter(action, s) else None

    def _passes_filter(self, action: np.ndarray, s: tuple[float, ...]) -> bool:
        """Whether the safety filter at S(t) leaves the normalised ``action``'s speed as it is."""
        v = denormalise_motor(action, self.world.max_translational, self.world.max_rotational)[0]
        return safe_translational(v, s, self.cfg.safety, self.world) == v

    def _learn_continuation(self, t: int, s: tuple[float, ...], space: MotorSpace) -> None:
        """Move the continuation of the cell executed last toward eq. 3's best value at S(t)."""
        if self._executed is None:
            return
        best = best_value(self.mirror, np.asarray(s), t, self.valuation, space)
        cell = self.mirror.cell_of(self._executed)
        if best is None or cell[0] < 0:
            return
        c = self.mirror.continuation.get(cell, 0.0)
        self.mirror.continuation[cell] = c + self.cfg.horizon.rate * (best - c)

    def _keep(self, t: int, s: tuple[float, ...], action: np.ndarray, greedy: bool) -> Motor | None:
        """The held command again at S(t), valued in the cell it now falls in; None if the
        safety filter would cut its speed (then a new choice is made)."""
        if not self._passes_filter(action, s):
            return None
        region, b = self.mirror.cell_of(np.concatenate([s, action]))
        return self._motor(t, s, action, region, b, self.valuation.value(self.mirror, region, b, t), greedy)

    def _motor(
        self, t: int, s: tuple[float, ...], action: np.ndarray, region: int, b: int, expected: float, greedy: bool
    ) -> Motor:
        """motor(t): the normalised ``action`` in m/s and rad/s, its speed through the safety filter."""
        w = self.world
        v, rot, gripper = denormalise_motor(action, w.max_translational, w.max_rotational)
        safe = safe_translational(v, s, self.cfg.safety, w)
        if self.mirror.horizon:  # the SM this step's command makes, as executed
            executed = action.copy()
            if safe != v:
                executed[0] = normalise_motor(safe, rot, gripper, w.max_translational, w.max_rotational)[0]
            self._executed = np.concatenate([s, executed])
        return Motor(
            t=t,
            translational=float(safe),
            rotational=float(rot),
            gripper=gripper,
            region=int(region),
            greedy=greedy,
            expected=float(expected),
            bin=int(b),
            requested=None if safe == v else float(v),
        )
