"""``curiobot tutor``: the interactive screen a person uses to reward the robot.

Shows the live state (step, current region and its learning progress, recent rewards,
whether the robot is connected) and sends rewards: ``g`` good (+1), ``b`` bad (-1),
or type a number with an optional note and press Enter. Every reward is confirmed
with the reward hub's answer. ``q`` (on an empty line) or Ctrl-C quits.
"""

from __future__ import annotations

import asyncio

from prompt_toolkit.application import Application
from prompt_toolkit.buffer import Buffer
from prompt_toolkit.filters import Condition
from prompt_toolkit.key_binding import KeyBindings
from prompt_toolkit.layout import HSplit, Layout, Window
from prompt_toolkit.layout.controls import BufferControl, FormattedTextControl

from services.tutor.client import Entry, TutorClient, TutorInputError, parse_entry

GOOD, BAD = 1.0, -1.0


class TutorScreen:
    def __init__(self, client: TutorClient, bound: float) -> None:
        self.client, self.bound = client, bound
        self.log: list[str] = []
        self.pending: dict[int, Entry] = {}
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
                Window(FormattedTextControl(self._status), height=8),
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

    def _status(self) -> str:
        c = self.client
        state = "connected" if c.connected else "waiting for the robot..."
        recent = "\n".join("  " + r for r in c.recent[-3:]) or "  (none yet)"
        return (
            f" curiobot tutor — {state}\n"
            f" step {c.step}   region {c.region}   learning progress {c.lp:+.5f}   regions {c.region_count}\n"
            f" recent rewards:\n{recent}\n"
            f" keys: g good (+1)  b bad (-1)  or type a number [note] + Enter   q quit"
        )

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
        self.pending[rid] = entry
        self.log.append(f"sent {entry.value:+g}" + (f" ({entry.note})" if entry.note else "") + " ...")

    def _poll(self) -> None:
        self.client.bus.process(timeout=0)
        for rid in [r for r in self.pending if r in self.client.acks]:
            ack, entry = self.client.acks[rid], self.pending.pop(rid)
            if ack.accepted:
                self.log.append(f"reward {entry.value:+g} received by the hub at step {ack.t} (region {ack.region})")
            else:
                self.log.append(f"reward {entry.value:+g} refused by the hub: {ack.reason}")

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
