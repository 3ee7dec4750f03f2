"""The motivation core: joins percept(t) with S(t-1) and motor(t-1), learns, reports.

Each step it forms the exemplar {SM(t-1), S(t)}, lets the learner predict then learn,
and returns ``learning(t)``: the region of SM(t-1), the error, the mean error, the
region's signed learning progress, the region count and any split. ``learning(t)``
is returned for every percept, also when there is nothing to learn yet (region -1),
because the reward hub and action selection wait for it in lock-step.
"""

from __future__ import annotations

import numpy as np

from curiobot.services.motivation.learner import Learner
from curiobot.shared import codec
from curiobot.shared.bins import motor_bins
from curiobot.shared.config import MotivationConfig, WorldConfig
from curiobot.shared.layout import SENSOR_DIM, SM_DIM, normalise_motor
from curiobot.shared.messages import Learning, Motor, Percept, RegionTable
from curiobot.shared.steps import Answers


class MotivationCore:
    def __init__(self, cfg: MotivationConfig, world: WorldConfig, seed: int = 0) -> None:
        self.cfg, self.world = cfg, world
        self.learner = Learner(SM_DIM, SENSOR_DIM, cfg, seed, motor_bins(cfg))
        self._prev_s: tuple[float, ...] | None = None
        self._prev_t = -1
        self._motors: dict[int, tuple[float, float, float]] = {}
        self.answers: Answers[Learning] = Answers()
        """the last percept learnt from and its learning (``shared/steps.py``)."""
        self._pending: Percept | None = None
        self._learnt_command = {"executed": _executed, "chosen": _chosen}[cfg.learn_command]
        """the translational command SM(t-1) holds (``[motivation] learn_command``)."""

    def on_motor(self, msg: Motor) -> list[Learning]:
        w = self.world
        v = self._learnt_command(msg)
        self._motors[msg.t] = normalise_motor(v, msg.rotational, msg.gripper, w.max_translational, w.max_rotational)
        pending = self._pending
        if pending is not None and pending.t == msg.t + 1:
            self._pending = None
            return self._learn(pending)
        return []

    def on_percept(self, msg: Percept) -> list[Learning]:
        """Learn {SM(t-1), S(t)}; over a network motor(t-1) may arrive after percept(t): wait for it."""
        if self.answers.answered(msg.t):  # a re-published percept: repeat the answer, learn nothing twice
            return self.answers.again(msg.t)
        out: list[Learning] = []
        if self._pending is not None and self._pending.t < msg.t:
            out += self._learn(self._pending)  # its motor never came (real time): no exemplar
            self._pending = None
        if msg.t > 0 and msg.t - 1 not in self._motors and self._prev_t == msg.t - 1:
            self._pending = msg
            return out
        return out + self._learn(msg)

    def _learn(self, msg: Percept) -> list[Learning]:
        motor = self._motors.pop(msg.t - 1, None)
        for old in [t for t in self._motors if t < msg.t - 1]:
            del self._motors[old]
        if self._prev_s is not None and self._prev_t == msg.t - 1 and motor is not None:
            sm = np.array(self._prev_s + motor)
            obs = self.learner.observe(sm, msg.s)
            out = Learning(
                t=msg.t,
                region=obs.region,
                error=obs.error,
                mean_error=obs.mean_error,
                lp=obs.lp,
                region_count=self.learner.region_count,
                split=obs.split,
                bin=obs.bin,
                seen=obs.seen,
            )
        else:
            out = Learning(
                t=msg.t, region=-1, error=0.0, mean_error=0.0, lp=0.0, region_count=self.learner.region_count
            )
        self._prev_s, self._prev_t = msg.s, msg.t
        return self.answers.said(msg.t, [out])

    def snapshot(self) -> dict[str, object]:
        """What the core holds beside its learner (the step being joined), as JSON: with the
        learner file it is the whole state, so a journal may start afresh after it."""

        def enc(msg: object) -> str | None:
            return None if msg is None else codec.encode(msg).hex()

        return {
            "prev_s": None if self._prev_s is None else list(self._prev_s),
            "prev_t": self._prev_t,
            "motors": [[t, list(v)] for t, v in self._motors.items()],
            "last": enc(self.answers.latest),
            "pending": enc(self._pending),
        }

    def restore(self, snap: dict[str, object]) -> None:
        prev_s, motors, last, pending = snap["prev_s"], snap["motors"], snap["last"], snap["pending"]
        assert isinstance(motors, list)
        self._prev_s = None if prev_s is None else tuple(prev_s)  # type: ignore[arg-type]
        self._prev_t = int(snap["prev_t"])  # type: ignore[call-overload]
        self._motors = {int(t): (float(v[0]), float(v[1]), float(v[2])) for t, v in motors}
        self.answers = Answers()
        if last is not None:
            learning = codec.decode(Learning, bytes.fromhex(str(last)))
            self.answers.said(learning.t, [learning])
        self._pending = None if pending is None else codec.decode(Percept, bytes.fromhex(str(pending)))

    def region_table(self) -> RegionTable:
        t = self.answers.t
        return RegionTable(t=t, sm_dim=SM_DIM, regions=tuple(self.learner.regions()), bins=self.learner.bins.count)


def _executed(msg: Motor) -> float:
    """The command as the safety filter passed it."""
    return msg.translational


def _chosen(msg: Motor) -> float:
    """The command as chosen, before the safety filter cut it."""
    return msg.translational if msg.requested is None else msg.requested
