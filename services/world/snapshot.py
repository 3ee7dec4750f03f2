"""The world's state after every step, the file a restarted world resumes from (``world.json``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, TextIO

from curiobot.shared.files import replace_atomically


class Checkpoint:
    """The world's state after every step, cheaply: two slots written in turn, in place.

    A rename per step costs about a millisecond here; rewriting an open file costs tens
    of microseconds. A kill during a write can spoil at most the slot being written, so
    ``load`` takes the valid slot with the later step. ``path`` itself always holds the
    latest state, as JSON, when the world stops cleanly (tests and tools read it).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self._slots = [path.with_suffix(".a"), path.with_suffix(".b")]
        self._files: list[TextIO | None] = [None, None]
        self._next = 0
        self._last: str | None = None

    def save(self, text: str) -> None:
        """Write the state, as JSON, into the next slot."""
        i = self._next
        f = self._files[i]
        if f is None:
            f = self._files[i] = open(self._slots[i], "w")
        try:
            f.seek(0)
            f.write(text)
            f.truncate()
            f.flush()
        except OSError as exc:  # a full disk spoils this slot only; the other one holds the step before
            exc.filename = exc.filename or str(self._slots[i])
            raise
        self._next = 1 - i
        self._last = text

    def load(self) -> dict[str, Any] | None:
        best: dict[str, Any] | None = None
        for slot in (*self._slots, self.path):
            try:
                snap = json.loads(slot.read_text())
            except (OSError, ValueError):
                continue
            if best is None or snap["t"] > best["t"]:
                best = snap
        return best

    def close(self) -> None:
        for f in self._files:
            if f is not None:
                f.close()
        if self._last is not None:
            text = self._last
            replace_atomically(self.path, lambda tmp: tmp.write_text(text))  # a full disk keeps the old one
