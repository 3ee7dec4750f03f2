"""One typed, frozen message class per key; every message carries the step ``t``.

Field metadata drives the codec's validation: ``length`` (exact vector length),
``max_length``, ``choices`` (allowed strings), ``nonfinite`` (a float that may be
NaN or infinite; all others must be finite) and ``min``/``max`` (an integer's range).
An integer field without ``min``/``max`` takes its range from ``INT_BOUNDS`` by name
(every step, region, bin and dimension is bounded by the layout), else int64's.
Cross-field rules live in a ``check()`` method that raises ``ValueError``; the codec
calls it on decode (the in-process bus skips it: messages built by cores are trusted).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .layout import GRIPPER_COMMANDS, SENSOR_DIM, SM_DIM

MAX_STEP = 2**30
"""the largest step a message may carry (~3.4 years at 10 steps/s). Far beyond it the
recorder's sim_time in nanoseconds would overflow int64."""
MAX_INDEX = 2**20
"""the largest region id or motor bin a message may carry."""
MAX_BINS = 4096
INT_BOUNDS: dict[str, tuple[int, int]] = {
    "t": (0, MAX_STEP),
    "about": (-1, MAX_STEP),
    "region": (-1, MAX_INDEX),
    "bin": (-1, MAX_INDEX),
    "parent": (0, MAX_INDEX),
    "low": (0, MAX_INDEX),
    "high": (0, MAX_INDEX),
    "region_count": (1, MAX_INDEX),
    "dim": (0, SM_DIM - 1),
    "sm_dim": (SM_DIM, SM_DIM),
    "bins": (1, MAX_BINS),
    "count": (0, 2**53),
    "seen": (0, 2**53),
    "reward": (0, 2**53),
}
"""integer fields by name -> the range the codec accepts (a field's own min/max wins)."""


UNSET_STEP = {"min": -1, "max": MAX_STEP}
"""metadata of a step field that may be -1: the sender does not know the step yet."""

REWARD_KINDS = ("collision", "grip", "fiducial", "tutor")
CONTROL_COMMANDS = ("reset", "pause", "resume", "stop")


def vec(length: int | None = None, max_length: int | None = None, **extra: object) -> Any:
    """A tuple field with an exact or maximal length."""
    meta = {"length": length, "max_length": max_length, **extra}
    return field(default=(), metadata=meta)


def choice(*options: str, default: str | None = None) -> Any:
    """A string field restricted to ``options`` (default: the first)."""
    return field(default=options[0] if default is None else default, metadata={"choices": options})


@dataclass(frozen=True)
class Fiducial:
    """One fiducial detection in the robot frame (m): x = r cos b, y = r sin b."""

    id: int
    x: float
    y: float


@dataclass(frozen=True)
class Blob:
    """One blob of the blob finder: colour name, area (pixels) and image x (pixels)."""

    colour: str
    area: float
    x: float


@dataclass(frozen=True)
class Raw:
    """``world/raw``: the world's raw readings after step t (Stage units)."""

    t: int
    sim_time: float
    sonar: tuple[float, ...] = vec(16)
    """16 sonar ranges in m, 5.0 when nothing is in range."""
    bumpers: tuple[bool, ...] = vec(3)
    """left, right, front: true while that side touches something."""
    beams: tuple[bool, ...] = vec(2)
    """gripper break beams: inner, outer."""
    gripper: float = 0.0
    """paddle closure, 0 open .. 1 closed."""
    gripper_closed: bool = False
    holding: bool = False
    gripped: bool = False
    """a grip happened during this step."""
    stall: bool = False
    contacts: tuple[str, ...] = vec(max_length=8)
    """kinds of what the robot touched this step: wall, obstacle, goal."""
    fiducials: tuple[Fiducial, ...] = vec(max_length=8)
    blobs: tuple[Blob, ...] = vec(max_length=3)
    pose: tuple[float, ...] = vec(3)
    """true pose x, y, heading (logging only; no core may act on it)."""
    goal: tuple[float, ...] = vec(2)
    """true goal-object position (logging only)."""


@dataclass(frozen=True)
class Percept:
    """``percept``: S(t) in [0,1] (layout in shared.layout) and salient events."""

    t: int
    s: tuple[float, ...] = vec(SENSOR_DIM)
    collision: bool = False
    collided_with: str = choice("", "wall", "obstacle", "goal")
    grip: bool = False
    fiducial_seen: bool = False
    fiducial_x: float = 0.0
    fiducial_y: float = 0.0
    goal_reached: bool = False

    def check(self) -> None:
        if any(not 0.0 <= v <= 1.0 for v in self.s):
            raise ValueError("percept s values must lie in [0, 1]")


@dataclass(frozen=True)
class Split:
    """A region split: the low child holds points with x[dim] < value."""

    parent: int
    dim: int
    value: float
    low: int
    high: int
    low_bin_lp: tuple[float, ...] = vec(max_length=4096)
    """the low child's learning progress per motor bin where it differs from the parent's
    (``split_histories = "own"`` or ``"held"``); empty: both children inherit the parent's statistics."""
    low_bin_mean_error: tuple[float, ...] = vec(max_length=4096)
    low_bin_seen: tuple[int, ...] = vec(max_length=4096)
    high_bin_lp: tuple[float, ...] = vec(max_length=4096)
    high_bin_mean_error: tuple[float, ...] = vec(max_length=4096)
    high_bin_seen: tuple[int, ...] = vec(max_length=4096)

    def check(self) -> None:
        n = len(self.low_bin_lp)
        lengths = (self.low_bin_mean_error, self.low_bin_seen, self.high_bin_lp, self.high_bin_mean_error)
        if any(len(v) != n for v in (*lengths, self.high_bin_seen)):
            raise ValueError("split: the children's per-bin statistics differ in length")
        if any(c < 0 for c in (*self.low_bin_seen, *self.high_bin_seen)):
            raise ValueError("split: a child's bin_seen holds a negative count")

    @property
    def carries_children(self) -> bool:
        """the children's own statistics ride along (else they inherit the parent's)."""
        return bool(self.low_bin_lp)


@dataclass(frozen=True)
class Learning:
    """``learning``: what the motivation system learnt from {SM(t-1), S(t)}."""

    t: int
    region: int
    """leaf region of SM(t-1) when the exemplar arrived."""
    error: float
    mean_error: float
    """mean error of that (region, bin) after this error."""
    lp: float
    """learning progress of that (region, bin) after this error."""
    region_count: int
    split: Split | None = None
    bin: int = 0
    """motor bin of M(t-1) (shared/bins.py)."""
    seen: int = 0
    """errors that (region, bin) has seen, this one included (action's revisit bonus)."""

    def check(self) -> None:
        sp = self.split
        if sp is not None and len({sp.parent, sp.low, sp.high}) != 3:
            raise ValueError("a split's parent and children are three different regions")


@dataclass(frozen=True)
class RegionInfo:
    """One leaf region: its box in normalised SM space and its statistics."""

    id: int
    lower: tuple[float, ...] = vec()
    upper: tuple[float, ...] = vec()
    count: int = 0
    mean_error: float = 0.0
    lp: float = 0.0
    bin_mean_error: tuple[float, ...] = vec(max_length=4096)
    """mean error per motor bin."""
    bin_lp: tuple[float, ...] = vec(max_length=4096)
    """learning progress per motor bin."""
    bin_seen: tuple[int, ...] = vec(max_length=4096)
    """errors seen per motor bin (empty: not known, taken as none)."""

    def check(self) -> None:
        if len(self.lower) != len(self.upper):
            raise ValueError("region lower and upper bounds differ in length")
        if len(self.bin_lp) != len(self.bin_mean_error):
            raise ValueError("region bin_lp and bin_mean_error differ in length")
        if self.bin_seen and len(self.bin_seen) != len(self.bin_lp):
            raise ValueError("region bin_seen and bin_lp differ in length")
        if any(n < 0 for n in self.bin_seen):
            raise ValueError("region bin_seen holds a negative count")


@dataclass(frozen=True)
class RegionTable:
    """``regions``: the whole leaf table (answer to a query; for late joiners)."""

    t: int = field(metadata=UNSET_STEP)
    """the learner's step (-1: before its first exemplar)."""
    sm_dim: int
    regions: tuple[RegionInfo, ...] = vec()
    bins: int = 1
    """motor bins per region; every region lists that many bin values."""

    def check(self) -> None:
        if not self.regions:
            raise ValueError("a region table holds at least one region (the root)")
        if any(len(r.lower) != self.sm_dim for r in self.regions):
            raise ValueError("region box length differs from sm_dim")
        if any(len(r.bin_lp) != self.bins for r in self.regions):
            raise ValueError("region bin values differ from the table's bin count")


@dataclass(frozen=True)
class RewardEvent:
    """An extrinsic reward earned during step t (before weighting)."""

    kind: str = choice(*REWARD_KINDS)
    value: float = 0.0


@dataclass(frozen=True)
class RewardTerm:
    """Eq. 2's r_n^i of one (region, motor bin) and kind, valued at the message's step t."""

    region: int
    kind: str = choice(*REWARD_KINDS)
    value: float = 0.0
    bin: int = 0


@dataclass(frozen=True)
class Rewards:
    """``rewards``: events of step t, the (region, bin) they went to, and changed terms."""

    t: int
    region: int
    events: tuple[RewardEvent, ...] = vec(max_length=64)
    terms: tuple[RewardTerm, ...] = vec()
    bin: int = 0


@dataclass(frozen=True)
class Motor:
    """``motor``: M(t) and how it was chosen."""

    t: int
    translational: float
    """m/s."""
    rotational: float
    """rad/s."""
    gripper: str = choice(*GRIPPER_COMMANDS, default="none")
    region: int = -1
    greedy: bool = False
    expected: float = 0.0
    bin: int = -1
    """the motor bin of the chosen (region, bin) (-1: not chosen by eq. 3)."""
    requested: float | None = None
    """m/s asked for before the safety filter cut it (None: the filter passed it as is)."""


@dataclass(frozen=True)
class TutorReward:
    """``tutor/reward``: a reward from a person or the scripted tutor.

    ``value`` may arrive non-finite so the reward hub can refuse it with a reason.
    """

    t: int = field(metadata=UNSET_STEP)
    """the step on the sender's screen (-1: it has seen none yet)."""
    value: float = field(metadata={"nonfinite": True})
    note: str = ""
    sender: str = "tutor"
    id: int = 0
    about: int = -1
    """the step the tutor judged (its reward goes to that step's region and bin); -1: the
    step the hub is at when the reward arrives."""


@dataclass(frozen=True)
class TutorSeen:
    """``tutor/seen``: the scripted tutor has judged raw(t); ``reward`` is the id of the reward
    it sent on that step (0: none).

    With a scripted tutor in the loop the hub joins step t only once it has this verdict and
    that reward (zenoh may hand the two over in either order), so a process set credits every
    reward at the same step as the in-process loop (same seed, same run); a person's rewards
    come as they come.
    """

    t: int
    sender: str = "scripted"
    reward: int = 0


@dataclass(frozen=True)
class TutorAck:
    """``tutor/ack``: the reward hub's answer to one tutor reward."""

    t: int = field(metadata=UNSET_STEP)
    """the hub's step (-1: it has joined none yet)."""
    sender: str
    id: int
    accepted: bool
    reason: str = ""
    value: float = field(default=0.0, metadata={"nonfinite": True})
    region: int = -1
    """the region the reward was credited to."""
    about: int = -1
    """the step it was credited for."""
    bin: int = -1
    """the motor bin it was credited to."""


@dataclass(frozen=True)
class Recorded:
    """``recorded``: the recorder holds every message of step t (journalled on arrival). In
    lock-step the world steps past t only once it has this too, so a killed recorder loses
    no step."""

    t: int


@dataclass(frozen=True)
class Control:
    """``control``: commands from the CLI to every service."""

    t: int
    command: str = choice(*CONTROL_COMMANDS)
    scenario: str = ""
