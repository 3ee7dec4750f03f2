"""The hand-off between services composed in one process (``curiobot up --compose``).

Each service of a group keeps its own ``ZenohBus``: its own session (logged in as its own
user, so a secured set's access-control list holds as it does for separate processes), its
handlers, inbox, journal, step window and liveliness token. The hand-off ``carries`` the
loop's per-step messages whose every publisher is in the group: those go to the members that
take them as the objects they are (no decoding, no router), into their inboxes, and are put
on zenoh once, encoded, for everyone outside the process (the recorder, the tutor, ``topic``,
a remote service). A member does not subscribe to a carried type over zenoh at all, so it
never hears one twice, and nothing from outside the group can stand in for a message of its
own group. What it is handed it handles exactly as what comes from the router: through the
step window, the run check and the journal, in the order it was handed over.
"""

from __future__ import annotations

import dataclasses
import threading
from typing import Any, Protocol

from .keys import USER_TYPES


class Member(Protocol):
    """What the hand-off needs of a member's bus (``ZenohBus``)."""

    user: str

    def wants(self, cls: type) -> bool: ...

    def hand(self, msg: object, payload: bytes | None = None) -> None: ...


class Handoff:
    """The members of one composed process, in the order they joined."""

    def __init__(self, carries: frozenset[type]) -> None:
        self.carries = carries
        """the message types that go between the members in-process (and not to them over zenoh)."""
        self.members: list[Member] = []
        self._lock = threading.Lock()

    def join(self, member: Member) -> None:
        with self._lock:
            self.members = [*self.members, member]

    def leave(self, member: Member) -> None:
        with self._lock:
            self.members = [m for m in self.members if m is not member]

    def deliver(self, sender: Member, msg: Any, payload: bytes | None = None) -> int:
        """Hand ``msg`` to every member that takes its type (the sender too), with ``payload``,
        the bytes it was encoded to for zenoh (each member journals them as they are); how
        many. A message that names its sender (``keys.BY_USER``) names the sender's user, as
        the router's key would."""
        cls = type(msg)
        if cls in USER_TYPES and msg.user != sender.user:
            msg, payload = dataclasses.replace(msg, user=sender.user), None
        n = 0
        for member in self.members:  # a snapshot: join and leave replace the list
            if member.wants(cls):
                member.hand(msg, payload)
                n += 1
        return n
