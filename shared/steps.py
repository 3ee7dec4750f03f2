"""A step's answer, said once: the rule every core of the loop keeps, and the join of a step's inputs.

A core answers step t once. An input of a step it has answered is a repeat (the world
re-published raw(t) because a restarted service missed the answer) or a forgery: it changes
nothing, and the core says the answer of the step it answered last again, and nothing for an
older step — one key keeps its order, so every real input of a step arrives before its
answer. ``Answers`` keeps that rule; ``StepJoin`` adds the join of several inputs of one step
(by ``t``, each kind once), dropping the steps the answer leaves behind.
"""

from __future__ import annotations

from typing import Any, Generic, TypeVar

T = TypeVar("T")


class Answers(Generic[T]):
    """The answer of the last step a core answered (see the module)."""

    def __init__(self) -> None:
        self.t = -1
        """the last step answered (-1: none yet)."""
        self.last: list[T] = []
        """what was said for it."""

    def answered(self, t: int) -> bool:
        """Whether step t is one answered already (so an input of it changes nothing)."""
        return 0 <= t <= self.t

    def again(self, t: int) -> list[T]:
        """What to say for an input of an answered step: the last answer for its own step,
        nothing for an older one."""
        return list(self.last) if t == self.t else []

    def said(self, t: int, answer: list[T]) -> list[T]:
        """Record step t's answer; returns it."""
        self.t, self.last = t, list(answer)
        return answer

    @property
    def latest(self) -> T | None:
        """The first message of the last answer (None before any)."""
        return self.last[0] if self.last else None


class StepJoin(Answers[T]):
    """``Answers`` plus the inputs of a step, joined by ``t`` until each of ``kinds`` is in."""

    def __init__(self, kinds: tuple[str, ...]) -> None:
        super().__init__()
        self.kinds = kinds
        self.inputs: dict[int, dict[str, Any]] = {}
        """step -> the inputs of it so far, by kind."""

    def add(self, t: int, kind: str, msg: Any) -> tuple[dict[str, Any] | None, bool]:
        """Keep an input of step t (not answered yet): (every input of step t once all of
        ``kinds`` are in, else None; whether this kind of step t had come before). A complete
        step and the steps before it are forgotten."""
        got = self.inputs.setdefault(t, {})
        repeated = kind in got
        got[kind] = msg
        if len(got) < len(self.kinds):
            return None, repeated
        for old in [k for k in self.inputs if k <= t]:
            del self.inputs[old]
        return got, repeated
