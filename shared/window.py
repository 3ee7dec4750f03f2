"""The step window: which steps a service's bus lets through (``ZenohBus``'s third room).

A service's inputs are about steps of the loop. One far ahead of the newest step it has
handled (a forgery, a stray value) would make it drop every real step as stale until the
world got there; one long behind would change state about a step long done. The window
refuses both, and follows the loop when the loop moved on while the service was away (a
restart, a gap): a run of the loop's own clock (``CLOCKS``) beyond it. Pure: no zenoh, no
logging; the bus counts and logs what it refuses.
"""

from __future__ import annotations

from . import messages as m

STEP_WINDOW = {"lockstep": 2, "realtime": 200}
"""how far ahead of a service's newest step a message may be, by world clock: in lock-step
nothing is ever more than one step ahead; in real time a slow consumer whose inbox overflowed
may see a gap. Further ahead, a message is refused (it would make the service drop every real
step as stale until the world got there)."""

RESYNC = 8
"""refused steps in a row, each a little after the one before, after which the window follows them."""

SHED_AHEAD = 10_000
"""steps ahead of a service's newest beyond which a message is dropped as it arrives
(``StepWindow.shed``): further than the loop can move while a service is away (in real
time, 83 minutes), so the window's resync rule (``RESYNC``) never needed such a run."""

CLOCKS: tuple[type, ...] = (m.Raw, m.Percept)
"""the messages whose steps are the loop's clock: only a run of these (the world's readings,
and fusion's percepts of them) can make the window follow the loop (``RESYNC``); no run of
another type, nor the same step repeated, can move it."""

UNWINDOWED: tuple[type, ...] = (m.TutorReward, m.TutorAck)
"""steps that are not the loop's: a tutor's reward carries the step on the sender's screen,
which may lag by any amount (the reward hub judges it, and answers)."""

Refusal = tuple[str, str]
"""(reason, detail) of a refused step: ``("step_ahead", "step 9 is more than 2 steps ahead of step 5")``."""


class StepWindow:
    """The newest step delivered and what may come next (``ahead`` None: everything)."""

    def __init__(self, ahead: int | None = None) -> None:
        self.ahead = ahead
        """refuse a message whose step is more than this many steps ahead of the newest step
        delivered (None: no window; a service's, see ``STEP_WINDOW``)."""
        self.newest = -1
        """the newest step delivered (-1: none yet); the window's anchor."""
        self._runs: dict[type, list[int]] = {}
        self.followed: tuple[int, int] | None = None
        """the last run of steps the window followed (``RESYNC``), for the bus to log."""

    def resume(self, t: int) -> None:
        """A restarted service's newest step from its checkpoint."""
        self.newest = max(self.newest, t)

    def shed(self, cls: type, t: int) -> Refusal | None:
        """Whether to drop a message as it arrives, before it is journalled or queued: a step
        that the window refuses whatever happens meanwhile (long past, or more than
        ``SHED_AHEAD`` steps ahead). Runs on zenoh's threads: it reads, never moves, the window."""
        newest, ahead = self.newest, self.ahead
        if ahead is None or newest < 0 or cls in UNWINDOWED or newest - ahead <= t <= newest + SHED_AHEAD:
            return None
        if t < newest:
            return "step_stale", f"step {t} is more than {ahead} steps before step {newest}"
        return "step_ahead", f"step {t} is more than {SHED_AHEAD} steps ahead of step {newest}"

    def admit(self, cls: type, t: int) -> Refusal | None:
        """Whether a message of step ``t`` may reach the handlers (None: yes, and the newest
        step moves to it), else why not."""
        newest, ahead = self.newest, self.ahead
        if ahead is not None and newest >= 0 and t > newest + ahead and not self._moved_on(t, cls):
            return "step_ahead", f"step {t} is more than {ahead} steps ahead of step {newest}"
        if ahead is not None and 0 <= t < self.newest - ahead and cls not in UNWINDOWED:
            # a step long handled: nothing about it may change state now (a stop at step 0, a
            # learning or reward message naming today's regions at an old step)
            return "step_stale", f"step {t} is more than {ahead} steps before step {self.newest}"
        if t > self.newest:
            self.newest = t
        return None

    def _moved_on(self, t: int, cls: type) -> bool:
        """Whether the loop moved on while this service was away (a restart, a gap): RESYNC
        refused ``CLOCKS`` messages in a row, each a step or a few after the one before, are the
        loop going on, not a stray absurd value; the window then follows them. Other types,
        and a step repeated, never count."""
        if cls not in CLOCKS:
            return False
        run = self._runs.setdefault(cls, [])  # one run a clock: raw and percept share steps
        if run and run[-1] < t <= run[-1] + (self.ahead or 0):
            run.append(t)
        else:
            run[:] = [t]
        if len(run) < RESYNC:
            return False
        self.followed = (run[0], t)
        self.newest = min(run)
        run.clear()
        return True
