"""``curiobot tutor``: the interactive screen a person uses to reward the robot.

Shows what a person needs to judge the robot: the step and steps/s, the pose and
heading, the last command, the distance and bearing to the object when the fiducial
finder sees it, the bumpers and the gripper, the current region and motor bin with its
learning progress and reward terms, and the recent rewards. Sends rewards: ``g`` good
(+1), ``b`` bad (-1), or type a number with an optional note and press Enter. A reward
is about the step on screen when the key is pressed, minus the reaction time; the
screen says which step, region and bin the hub credited, or that no hub answered
within ``ack_timeout`` seconds. The end of the run is shown with its summary. ``q``
(on an empty line) or Ctrl-C quits.
"""

from __future__ import annotations

import asyncio
import math
import time
from typing import TYPE_CHECKING

from curiobot.shared.lazy import installed, require

if installed("prompt_toolkit") or TYPE_CHECKING:  # the process set's (curiobot[set]): TutorScreen says so when made
    from prompt_toolkit.application import Application
    from prompt_toolkit.buffer import Buffer
    from prompt_toolkit.filters import Condition
    from prompt_toolkit.key_binding import KeyBindings
    from prompt_toolkit.layout import HSplit, Layout, Window
    from prompt_toolkit.layout.controls import BufferControl, FormattedTextControl

from curiobot.services.tutor.client import Entry, TutorClient, TutorInputError, parse_entry, side
from curiobot.shared.bins import MotorBins

GOOD, BAD = 1.0, -1.0


class TutorScreen:
    def __init__(
        self,
        client: TutorClient,
        bound: float,
        bins: MotorBins | None = None,
        ack_timeout: float = 3.0,
        allowed: tuple[bool, bool, bool] = (True, True, True),
    ) -> None:
        """``allowed``: which of v, w and the gripper the run's scenario lets the robot use
        (bins are named by those only)."""
        require("prompt_toolkit")
        self.client, self.bound = client, bound
        self.bins = bins or MotorBins(offset=0)
        self.allowed = allowed
        self.ack_timeout = ack_timeout
        self.log: list[str] = []
        self.pending: dict[int, tuple[Entry, float]] = {}
        self._ended_shown = False
        self.input = Buffer(multiline=False, accept_handler=self._accept)
        empty = Condition(lambda: self.input.text == "")
        keys = KeyBindings()

        @keys.add("g", filter=empty)
        def _good(event) -> None:
            self.submit(Entry(GOOD, "good"))

        @keys.add("b", filter=empty)
        def _bad(event) -> None:
            self.submit(Entry(BAD, "bad"))

        @keys.add("q", filter=empty)
        @keys.add("c-c")
        def _quit(event) -> None:
            event.app.exit()

        body = HSplit(
            [
                Window(FormattedTextControl(self._status), height=15),
                Window(height=1, char="─"),
                Window(FormattedTextControl(self._log_text)),
                Window(height=1, char="─"),
                Window(FormattedTextControl("reward> "), height=1, dont_extend_width=True),
                Window(BufferControl(self.input), height=1),
            ]
        )
        self.app: Application[None] = Application(
            layout=Layout(body, focused_element=self.input), key_bindings=keys, full_screen=True
        )

    def bin_name(self, b: int) -> str:
        return self.bins.name(b, self.allowed)

    def _status(self) -> str:
        c = self.client
        if c.has_ended and c.ended is not None:
            state = f"the run has ended at step {c.ended.steps}"
        else:
            state = "connected" if c.connected else "waiting for the robot..."
        rate = c.steps_per_second
        x, y, h = c.pose
        bumpers = ", ".join(n for n, on in zip(("left", "right", "front"), c.bumpers) if on) or "none"
        terms = "  ".join(f"{k} {v:+.3f}" for k, v in sorted(c.terms.items())) or "none"
        recent = "\n".join("  " + r for r in self._recent()) or "  (none yet)"
        return (
            f" curiobot tutor — {state}\n"
            f" step {c.step}   {f'{rate:.1f} steps/s' if rate is not None else '- steps/s'}   regions {c.region_count}\n"
            f" pose x {x:+.2f} m  y {y:+.2f} m  heading {math.degrees(h):+.0f}°\n"
            f" {self._object()}\n"
            f" bumpers {bumpers}   gripper {self._gripper()}\n"
            f"{self._step_lines()}"
            f" reward terms {terms}\n"
            f" recent rewards:\n{recent}\n"
            f" keys: g good (+1)  b bad (-1)  or type a number [note] + Enter   q quit"
        )

    def _object(self) -> str:
        """Where the object is: as the robot's fiducial finder sees it, and as the world has it
        when the robot does not (the person watches the world)."""
        c = self.client
        if c.object is not None:
            d, b = c.object
            return f"object seen at distance {d:.2f} m, bearing {math.degrees(b):+.0f}° ({side(b)})"
        if c.truth is None:
            return "object: not known yet"
        d, b = c.truth
        return f"object {d:.1f} m {side(b)} (the robot does not see it)"

    def _gripper(self) -> str:
        c = self.client
        if c.holding:
            return "holding the object"
        inner, outer = (*c.beams, False, False)[:2]
        where = (
            "object between the paddles"
            if inner
            else "object at the paddles' tips"
            if outer
            else "nothing between the paddles"
        )
        return f"closure {c.closure:.2f}, {where}"

    def _step_lines(self) -> str:
        """The cell and the command of one step, with that step's number."""
        view = self.client.newest_step
        if view is None:
            return " learning at step -: no cell and command yet\n last command -\n"
        cmd = view.command
        return (
            f" learning at step {view.t}: region {view.region}, bin {view.bin} ({self.bin_name(view.bin)})"
            f"   learning progress {view.lp:+.5f}\n"
            f" last command (step {view.t}) v {cmd.translational:+.2f} m/s  w {cmd.rotational:+.3f} rad/s  {cmd.gripper}\n"
        )

    def _recent(self) -> list[str]:
        """The hub's reward events and this person's own rewards, where each was credited."""
        own = [
            f"step {a.about}: your {a.value:+g} -> region {a.region}, bin {a.bin} ({self.bin_name(a.bin)})"
            if a.accepted
            else f"your {a.value:+g} refused: {a.reason}"
            for a in self.client.own
        ]
        return [*self.client.recent[-2:], *own[-2:]]

    def _log_text(self) -> str:
        return "\n".join(self.log[-12:])

    def _accept(self, buf: Buffer) -> bool:
        try:
            self.submit(parse_entry(buf.text, self.bound))
        except TutorInputError as exc:
            self.log.append(f"error: {exc} — nothing sent")
        return False  # clear the line

    def submit(self, entry: Entry) -> None:
        rid = self.client.send(entry)
        self.pending[rid] = (entry, time.monotonic())
        note = f" ({entry.note})" if entry.note else ""
        c = self.client
        about = f"about step {max(c.step - c.reaction_steps, 0)}" if c.step >= 0 else "for the hub's next step"
        self.log.append(f"sent {entry.value:+g}{note} {about} ...")

    def _poll(self) -> None:
        c = self.client
        c.bus.process(timeout=0)
        now = time.monotonic()
        for rid, (entry, sent_at) in list(self.pending.items()):
            ack = c.acks.get(rid)
            if ack is None:
                if now - sent_at > self.ack_timeout:
                    del self.pending[rid]
                    self.log.append(
                        f"reward {entry.value:+g}: no answer from the reward hub within "
                        f"{self.ack_timeout:g} s — is the process set running?"
                    )
                continue
            del self.pending[rid]
            if ack.accepted:
                where = (
                    f"region {ack.region}, bin {ack.bin} ({self.bin_name(ack.bin)})"
                    if ack.bin >= 0
                    else f"region {ack.region}"
                )
                self.log.append(f"reward {entry.value:+g} credited to step {ack.about}, {where}")
            else:
                self.log.append(f"reward {entry.value:+g} refused by the hub: {ack.reason}")
        if c.has_ended and c.ended is not None and not self._ended_shown:
            self._ended_shown = True
            e = c.ended
            goal = f"goal reached at step {e.goal_step}" if e.goal_step is not None else "goal not reached"
            self.log.append(f"the run has ended at step {e.steps}: {goal}, {e.grips} grips, {e.collisions} collisions")

    async def _pump(self) -> None:
        while True:
            self._poll()
            self.app.invalidate()
            await asyncio.sleep(0.1)

    def run(self) -> None:
        async def main() -> None:
            task = asyncio.ensure_future(self._pump())
            try:
                await self.app.run_async()
            finally:
                task.cancel()

        asyncio.run(main())
