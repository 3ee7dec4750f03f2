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

import math
from dataclasses import dataclass, field
from typing import Any

from . import reward_kinds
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

REWARD_KINDS = reward_kinds.NAMES
"""the kinds a reward event or term may name: the table's (``shared/reward_kinds.py``)."""
CONTROL_COMMANDS = ("reset", "pause", "resume", "stop")
TUTOR_USER = "tutor"
"""the user the scripted tutor logs in as (its service's name)."""
PERSON_USER = "person"
"""the user a person at ``curiobot tutor`` logs in as: another user than the scripted tutor's,
so that a person's credentials cannot pass for the scripted tutor's verdicts or rewards."""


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
    """the fiducial's id, as the world file gives the goal object's."""
    x: float
    """ahead of the robot, m."""
    y: float
    """to the robot's left, m."""


@dataclass(frozen=True)
class Blob:
    """One blob of the blob finder: colour name, area (pixels) and image x (pixels)."""

    colour: str
    """the colour's name, as the world file gives it."""
    area: float
    """pixels of the blob in the 80 x 60 image."""
    x: float
    """the blob's centre in the image, pixels from the left edge."""


@dataclass(frozen=True)
class Raw:
    """``world/raw``: the world's raw readings after step t (Stage units)."""

    t: int
    """the step these readings follow (0: after reset)."""
    sim_time: float
    """simulated seconds since reset."""
    sonar: tuple[float, ...] = vec(16)
    """16 sonar ranges in m, 5.0 when nothing is in range."""
    bumpers: tuple[bool, ...] = vec(3)
    """left, right, front: true while that side touches something."""
    beams: tuple[bool, ...] = vec(2)
    """gripper break beams: inner, outer."""
    gripper: float = 0.0
    """paddle closure, 0 open .. 1 closed."""
    gripper_closed: bool = False
    """the paddles are fully closed."""
    holding: bool = False
    """the paddles hold the goal object."""
    gripped: bool = False
    """a grip happened during this step."""
    stall: bool = False
    """the robot's move was blocked this step: it came to rest against something."""
    contacts: tuple[str, ...] = vec(max_length=8)
    """kinds of what the robot touched this step: wall, obstacle, goal."""
    fiducials: tuple[Fiducial, ...] = vec(max_length=8)
    """what the fiducial finder sees: the goal object's fiducial when it is in view (180 degrees,
    8 m by default), else nothing."""
    blobs: tuple[Blob, ...] = vec(max_length=3)
    """what the blob finder sees (60 degrees, 12 m by default), largest first."""
    pose: tuple[float, ...] = vec(3)
    """true pose x, y, heading (logging only; no core may act on it)."""
    goal: tuple[float, ...] = vec(2)
    """true goal-object position (logging only)."""


@dataclass(frozen=True)
class Percept:
    """``percept``: S(t) in [0,1] (layout in shared.layout) and salient events."""

    t: int
    """the step of the raw readings this percept fuses."""
    s: tuple[float, ...] = vec(SENSOR_DIM)
    """S(t): the sensor vector, every value in [0, 1]."""
    collision: bool = False
    """a bumper touched something this step."""
    collided_with: str = choice("", "wall", "obstacle", "goal")
    """what was touched: wall, obstacle or goal (empty: nothing)."""
    grip: bool = False
    """a grip of the goal object happened this step."""
    fiducial_seen: bool = False
    """the goal object's fiducial is in view."""
    fiducial_x: float = 0.0
    """the goal's fiducial ahead of the robot, m (0 when not seen)."""
    fiducial_y: float = 0.0
    """the goal's fiducial to the robot's left, m (0 when not seen)."""
    goal_reached: bool = False
    """the scenario's goal event happened this step (a beam broken or a grip)."""

    def check(self) -> None:
        """ValueError unless every value of S(t) lies in [0, 1] (the codec checks on decode)."""
        s = self.s  # C-level passes (a generator over the 25 values cost as much as the rest of a decode)
        if s and not (0.0 <= min(s) and max(s) <= 1.0 and not math.isnan(sum(s))):  # a NaN anywhere makes the sum NaN
            raise ValueError("percept s values must lie in [0, 1]")


@dataclass(frozen=True)
class Split:
    """A region split: the low child holds points with x[dim] < value."""

    parent: int
    """the leaf region that split (it stops being a leaf)."""
    dim: int
    """the SM dimension of the cut."""
    value: float
    """the cut, in normalised SM units: the low child holds x[dim] < value."""
    low: int
    """the new low child's region id."""
    high: int
    """the new high child's region id."""
    low_bin_lp: tuple[float, ...] = vec(max_length=4096)
    """the low child's learning progress per motor bin where it differs from the parent's
    (``split_histories = "own"`` or ``"held"``); empty: both children inherit the parent's statistics."""
    low_bin_mean_error: tuple[float, ...] = vec(max_length=4096)
    """the low child's mean error per motor bin (with low_bin_lp)."""
    low_bin_seen: tuple[int, ...] = vec(max_length=4096)
    """errors the low child has seen per motor bin."""
    high_bin_lp: tuple[float, ...] = vec(max_length=4096)
    """the high child's learning progress per motor bin."""
    high_bin_mean_error: tuple[float, ...] = vec(max_length=4096)
    """the high child's mean error per motor bin."""
    high_bin_seen: tuple[int, ...] = vec(max_length=4096)
    """errors the high child has seen per motor bin."""

    def check(self) -> None:
        """ValueError unless the children's per-bin statistics agree in length and no count is negative."""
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
    """the step of S(t), whose arrival completed the exemplar {SM(t-1), S(t)}."""
    region: int
    """leaf region of SM(t-1) when the exemplar arrived."""
    error: float
    """the squared distance between S(t) and the expert's prediction of it, before the exemplar
    is learnt."""
    mean_error: float
    """mean error of that (region, bin) after this error."""
    lp: float
    """learning progress of that (region, bin) after this error."""
    region_count: int
    """leaf regions after this exemplar (and its split, if any)."""
    split: Split | None = None
    """the split this exemplar caused (None: none)."""
    bin: int = 0
    """motor bin of M(t-1) (shared/bins.py)."""
    seen: int = 0
    """errors that (region, bin) has seen, this one included (action's revisit bonus)."""

    def check(self) -> None:
        """ValueError unless a split's parent and children are three different regions."""
        sp = self.split
        if sp is not None and len({sp.parent, sp.low, sp.high}) != 3:
            raise ValueError("a split's parent and children are three different regions")


@dataclass(frozen=True)
class RegionInfo:
    """One leaf region: its box in normalised SM space and its statistics."""

    id: int
    """the region's id (0: the root; children get the next free ids)."""
    lower: tuple[float, ...] = vec()
    """the box's lower corner in normalised SM space, one value a dimension."""
    upper: tuple[float, ...] = vec()
    """the box's upper corner in normalised SM space."""
    count: int = 0
    """exemplars in the region's memory."""
    mean_error: float = 0.0
    """mean error over the region's recent errors, every motor bin together."""
    lp: float = 0.0
    """learning progress over the region's recent errors, every motor bin together."""
    bin_mean_error: tuple[float, ...] = vec(max_length=4096)
    """mean error per motor bin."""
    bin_lp: tuple[float, ...] = vec(max_length=4096)
    """learning progress per motor bin."""
    bin_seen: tuple[int, ...] = vec(max_length=4096)
    """errors seen per motor bin (empty: not known, taken as none)."""

    def check(self) -> None:
        """ValueError unless the box's corners and the per-bin values agree in length and no count is negative."""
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
    """the length of SM(t) (sensors, then motor)."""
    regions: tuple[RegionInfo, ...] = vec()
    """every leaf region."""
    bins: int = 1
    """motor bins per region; every region lists that many bin values."""

    def check(self) -> None:
        """ValueError unless the table holds a region, every box has sm_dim values and every region bins values."""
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
    """one of ``REWARD_KINDS`` (collision, grip, fiducial or tutor)."""
    value: float = 0.0
    """the reward before its weight alpha (e.g. -1 for a collision)."""


@dataclass(frozen=True)
class RewardTerm:
    """Eq. 2's r_n^i of one (region, motor bin) and kind, valued at the message's step t."""

    region: int
    """the leaf region whose history the reward went to."""
    kind: str = choice(*REWARD_KINDS)
    """one of ``REWARD_KINDS`` (collision, grip, fiducial or tutor)."""
    value: float = 0.0
    """eq. 2's discounted sum of that history at step t."""
    bin: int = 0
    """the motor bin of that (region, bin)."""


@dataclass(frozen=True)
class Rewards:
    """``rewards``: events of step t, the (region, bin) they went to, and changed terms."""

    t: int
    """the step whose events these are."""
    region: int
    """the leaf region of SM(t-1), where this step's rewards went."""
    events: tuple[RewardEvent, ...] = vec(max_length=64)
    """the rewards earned during step t."""
    terms: tuple[RewardTerm, ...] = vec()
    """the terms that changed at step t (every other term is as it was)."""
    bin: int = 0
    """the motor bin of M(t-1)."""


@dataclass(frozen=True)
class Motor:
    """``motor``: M(t) and how it was chosen."""

    t: int
    """the step of the percept S(t) it was chosen at; the world carries it out in its next step."""
    translational: float
    """m/s."""
    rotational: float
    """rad/s."""
    gripper: str = choice(*GRIPPER_COMMANDS, default="none")
    """none, open or close."""
    region: int = -1
    """the leaf region of SM(t) = {S(t), M(t)}, random commands included (-1: not known)."""
    greedy: bool = False
    """eq. 3 chose it (else a random draw, probability epsilon)."""
    expected: float = 0.0
    """eq. 3's value of the command's (region, bin), random commands included."""
    bin: int = -1
    """the motor bin of the command's (region, bin) (-1: not known)."""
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
    """the reward; the hub refuses one outside +-tutor_bound or not finite."""
    note: str = ""
    """free text shown beside the reward in the recording."""
    sender: str = "tutor"
    """who sent it (a person's name, or scripted)."""
    id: int = 0
    """a number the sender gives the reward, so that the hub's ack names it."""
    about: int = -1
    """the step the tutor judged (its reward goes to that step's region and bin); -1: the
    step the hub is at when the reward arrives."""
    user: str = TUTOR_USER
    """who the router let publish it: over zenoh, the last chunk of the key it came on
    (``tutor/reward/<user>``, which only that user may put on in a secured set), set by the
    receiving bus over whatever the sender wrote; in one process, the scripted tutor's."""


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
    """the step whose raw readings the scripted tutor judged."""
    sender: str = "scripted"
    """the scripted tutor's name."""
    reward: int = 0
    """the id of the reward it sent about step t (0: it sent none)."""


@dataclass(frozen=True)
class TutorAck:
    """``tutor/ack``: the reward hub's answer to one tutor reward."""

    t: int = field(metadata=UNSET_STEP)
    """the hub's step (-1: it has joined none yet)."""
    sender: str
    """the sender of the reward this answers."""
    id: int
    """the reward's id, as its sender numbered it."""
    accepted: bool
    """the reward was credited (else refused, with a reason)."""
    reason: str = ""
    """why it was refused (empty when accepted)."""
    value: float = field(default=0.0, metadata={"nonfinite": True})
    """the reward's value as received."""
    region: int = -1
    """the region the reward was credited to."""
    about: int = -1
    """the step it was credited for."""
    bin: int = -1
    """the motor bin it was credited to."""
    user: str = TUTOR_USER
    """the user the answered reward came from (its ``user``)."""


@dataclass(frozen=True)
class Recorded:
    """``recorded``: the recorder holds every message of step t (journalled on arrival). In
    lock-step the world steps past t only once it has this too, so a killed recorder loses
    no step."""

    t: int
    """the step every message of which the recorder holds."""


@dataclass(frozen=True)
class Control:
    """``control``: commands from the CLI to every service."""

    t: int
    """the step the command is for."""
    command: str = choice(*CONTROL_COMMANDS)
    """reset, pause, resume or stop."""
    scenario: str = ""
    """the scenario to reset to (reset only; empty: the current one)."""
    run: str = ""
    """the run the command is for: the token ``up`` made for this run (``run.json``'s
    ``run_id``), written by the sending bus. A service of a run refuses a command for
    another (a stale stop from an earlier run on the same port, a forgery that does not know
    it); empty: a run with no token (in one process)."""
