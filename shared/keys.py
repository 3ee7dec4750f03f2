"""Every zenoh key expression curiobot uses, built from one prefix and the robot id.

Nothing else in the code base spells a key: services ask this module, and the message
type of each key is fixed here too (one type per key), so a node can route a message by
its type alone.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import messages as m

PREFIX = "curiobot"

# key suffix -> message type carried on it (one type per key).
TOPICS: dict[str, type] = {
    "world/raw": m.Raw,
    "percept": m.Percept,
    "learning": m.Learning,
    "regions": m.RegionTable,
    "rewards": m.Rewards,
    "motor": m.Motor,
    "tutor/reward": m.TutorReward,
    "tutor/seen": m.TutorSeen,
    "tutor/ack": m.TutorAck,
    "recorded": m.Recorded,
    "control": m.Control,
}
SUFFIX_OF: dict[type, str] = {cls: suffix for suffix, cls in TOPICS.items()}
PER_STEP: tuple[str, ...] = ("world/raw", "percept", "learning", "rewards", "motor", "recorded", "tutor/seen")
"""topics whose publisher puts one message a step: in lock-step never two within
``STEP_LIMIT``'s interval (a set here makes at most ~300 steps a second; a repeated answer
follows a re-published raw, 0.5 s on), so the router of a lock-step set passes at most
``STEP_LIMIT`` messages a second on each from each session (``flood_limits``)."""
STEP_LIMIT = 1000.0
"""messages a second a session may put on a ``PER_STEP`` topic; the router drops the rest.
``bench flood``: 10,000 a second on percepts for 10 s cost a lock-step set 0.64 s at 1,000
(2.29 s at 2,000; without a limit the set froze for the whole flood and ~6 s after). It
holds for composed sets too: each composed service keeps its own session, which puts one
message a step on each of its keys, and a composed lock-step set makes 255-267 steps a second
(``bench zenoh``). A set that ran past ~800 steps a second would need a higher one."""
BY_USER: tuple[str, ...] = ("tutor/reward",)
"""topics whose every key ends with the publishing user (``tutor/reward/person``): in a
secured set only that user may put there, so the key says who sent a message, not a field."""
USER_TYPES: frozenset[type] = frozenset(TOPICS[s] for s in BY_USER)


def user_chunk(user: str) -> str:
    """A user name as a key chunk (one the router's ACL can match: no wildcards, no slash)."""
    if not user or any(c in user for c in "/*$?#@"):
        raise ValueError(f"user {user!r} must be a non-empty key chunk")
    return user


@dataclass(frozen=True)
class Keys:
    """The key expressions of one robot, ``curiobot/<robot>/...``."""

    robot: str = "p2dx"

    def __post_init__(self) -> None:
        if not self.robot or any(c in self.robot for c in "/*$?#"):
            raise ValueError(f"robot id {self.robot!r} must be a non-empty key chunk")

    @property
    def root(self) -> str:
        return f"{PREFIX}/{self.robot}"

    def topic(self, suffix: str) -> str:
        if suffix not in TOPICS:
            raise KeyError(f"unknown topic {suffix!r}")
        return f"{self.root}/{suffix}"

    def for_type(self, cls: type) -> str:
        """The key that carries messages of type ``cls``."""
        return f"{self.root}/{SUFFIX_OF[cls]}"

    def for_message(self, msg: object) -> str:
        return self.for_type(type(msg))

    def publish_key(self, cls: type, user: str) -> str:
        """The key ``user`` puts messages of ``cls`` on (its own under ``BY_USER``)."""
        base = self.for_type(cls)
        return f"{base}/{user_chunk(user)}" if cls in USER_TYPES else base

    def subscribe_key(self, cls: type) -> str:
        """The key expression that receives every message of ``cls`` (from every user)."""
        base = self.for_type(cls)
        return f"{base}/*" if cls in USER_TYPES else base

    def alive(self, service: str) -> str:
        """Liveliness token of one service."""
        return f"{self.root}/alive/{service}"

    @property
    def alive_any(self) -> str:
        return f"{self.root}/alive/*"

    def all_topics(self) -> list[str]:
        return [self.topic(s) for s in TOPICS]


def flood_limits() -> dict[str, float]:
    """Per key expression, the most messages a second the router takes from one session
    (zenoh's downsampling on ingress: a message sooner than 1/limit after the last one
    passed is dropped): a flood on a loop key, from a leaked login or on an open set, reaches
    the services at that rate, not at the flooder's. The tutor's keys are not limited: the
    hub acknowledges several rewards at once."""
    return {f"{PREFIX}/*/{suffix}": STEP_LIMIT for suffix in PER_STEP}
