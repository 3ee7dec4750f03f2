"""Typed configuration: one frozen dataclass per service's section, and one per table of a
family of variants (a ``kind`` and only the settings that kind takes), each checking its
settings as it is built.

``deploy/curiobot.toml`` holds a section per service; overlay files (``--config``,
e.g. ``deploy/overlays/*.toml``) stack on it, each changing only what it names;
scenario files in ``deploy/scenarios/`` describe a start state, motor restrictions
and overrides of [motivation]. CLI flags are applied last, at the entry point, and
the resulting ``RunConfig`` is passed down explicitly. ``shared/loading.py`` turns the
files into one (``load_run_config``).
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal, TypeVar

# re-exported (``X as X``): every loader's error and the shipped files' lookup are config's API
from .deploy import DEPLOY as DEPLOY
from .deploy import ConfigError as ConfigError
from .deploy import deploy_file as deploy_file
from .deploy import is_path as is_path

Condition = Literal["intrinsic", "extrinsic", "interactive", "random", "max_error"]
CONDITIONS: tuple[str, ...] = typing.get_args(Condition)
"""the reward settings and baselines a run may be under (``--condition``)."""
T = TypeVar("T")


def span(default: Any, low: float, high: float, *, high_open: bool = False) -> Any:
    """A number setting allowed in [low, high] (``high_open``: [low, high)), checked by
    ``check_settings`` and shown on the configuration page."""
    return field(default=default, metadata={"low": low, "high": high, "high_open": high_open})


def above(default: Any, low: float, high: float) -> Any:
    """A number setting allowed in (low, high]."""
    return field(default=default, metadata={"low": low, "high": high, "low_open": True})


def _number(x: float) -> str:
    return f"{int(x):,}" if float(x).is_integer() and abs(x) < 1e15 else repr(x)


def choices(hint: Any) -> tuple[Any, ...]:
    """The values a ``Literal[...]`` setting may take (empty for any other type)."""
    return typing.get_args(hint) if typing.get_origin(hint) is Literal else ()


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    """A config class's resolved type hints (read once per class)."""
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def allowed(f: dataclasses.Field[Any], hint: Any = None) -> str:
    """What a setting may be, as its errors and the configuration page say it: ``(0, 1]``,
    ``'paper', 'robust' or 'trend'`` (a ``Literal`` hint's choices); empty for a setting
    that takes any value of its type (a float any finite one)."""
    m = f.metadata
    if choices(hint):
        names = [repr(c) for c in choices(hint)]
        return ", ".join(names[:-1]) + f" or {names[-1]}" if len(names) > 1 else names[0]
    if "low" in m:
        left, right = "(" if m.get("low_open") else "[", ")" if m.get("high_open") else "]"
        return f"{left}{_number(m['low'])}, {_number(m['high'])}{right}"
    return ""


def check_settings(obj: Any, section: str | None = None) -> None:
    """A ConfigError naming the first setting of ``obj`` outside what it may be: its section
    (``section``, or the class's ``SECTION``) and name, the value and what it may be
    (``[world] dt = 1e+308: must lie in (0, 1]``). A ``Literal`` setting must be one of its
    choices and every float finite."""
    section = section or getattr(obj, "SECTION", type(obj).__name__)
    hints = _hints(type(obj))
    for f in dataclasses.fields(obj):
        value, m, hint = getattr(obj, f.name), f.metadata, hints[f.name]
        if choices(hint):
            if value not in choices(hint):
                raise ConfigError(f"[{section}] {f.name} = {value!r}: must be {allowed(f, hint)}")
        elif "low" in m:
            number = isinstance(value, (int, float)) and not isinstance(value, bool)
            low_ok = number and (value > m["low"] if m.get("low_open") else value >= m["low"])
            high_ok = number and (value < m["high"] if m.get("high_open") else value <= m["high"])
            if not (low_ok and high_ok):  # NaN fails both
                raise ConfigError(f"[{section}] {f.name} = {value!r}: must lie in {allowed(f)}")
        elif isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"[{section}] {f.name} = {value!r}: must be finite")
        elif _tables(hint) and not isinstance(value, _tables(hint)):
            names = " or ".join(t.__name__ for t in _tables(hint))
            raise ConfigError(f"[{section}] {f.name} = {value!r}: must be a table ({names})")


def _tables(hint: Any) -> tuple[type, ...]:
    """The dataclasses a setting's hint names: a table (``HoldSettings``) or a strategy, one
    table per kind (``PaperProgress | RobustProgress | TrendProgress``); empty for a value."""
    options = typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
    return tuple(t for t in options if dataclasses.is_dataclass(t) and isinstance(t, type))


@dataclass(frozen=True)
class WorldConfig:
    """The simulated Pioneer P2-DX and its sensors (Stage's numbers, DESIGN §4)."""

    SECTION: ClassVar[str] = "world"

    dt: float = above(0.1, 0, 1.0)
    """simulation tick, s (Stage's default interval)."""
    ticks_per_step: int = span(1, 1, 100)
    """world ticks per learning step: a motor command is held for ticks_per_step · dt
    seconds (the control period), sensors are read at its end."""
    sonar_range: float = above(5.0, 0, 100.0)
    """sonar maximum range, m; the reading when nothing is hit."""
    sonar_noise_prop: float = span(0.0, 0.0, 1.0)
    """proportional range noise: r + r·prop·U(-1, 1)."""
    sonar_noise_const: float = span(0.0, 0.0, 10.0)
    """constant range noise, standard deviation of N(0, const), m."""
    fiducial_range: float = above(8.0, 0, 100.0)
    """fiducial finder range, m."""
    fiducial_fov_deg: float = above(180.0, 0, 360.0)
    """fiducial finder field of view, degrees (centred ahead)."""
    blob_range: float = above(12.0, 0, 100.0)
    """blob finder range, m."""
    blob_fov_deg: float = above(60.0, 0, 360.0)
    """blob finder horizontal field of view, degrees."""
    blob_image_width: int = span(80, 1, 4096)
    """blob finder image width, pixels."""
    blob_image_height: int = span(60, 1, 4096)
    """blob finder image height, pixels."""
    max_translational: float = above(0.5, 0, 10.0)
    """|v| bound, m/s."""
    wheel_omega: float = above(24.0, 0, 1000.0)
    """the paper's ω in the rotational bound 0.1·180/(π·ω) rad/s."""
    gripper_steps: int = span(20, 1, 1000)
    """steps for the paddles to open or close fully (2 s at dt = 0.1)."""
    bisect_iterations: int = span(5, 0, 64)
    """on a blocked move, halve the step this often to come to rest near the contact."""
    start_jitter: float = span(0.0, 0.0, 5.0)
    """m: at reset the robot starts up to this far from the scenario's start in x and in y
    (uniform, from the world's seeded generator: the seed decides it); 0: exactly there (the
    paper's runs). A start the world cannot hold is drawn again."""
    heading_jitter: float = span(0.0, 0.0, 180.0)
    """degrees: the start heading varies by up to this much either way (0: the scenario's)."""
    goal_jitter: float = span(0.0, 0.0, 5.0)
    """m: the goal object stands up to this far from the scenario's place in x and in y."""

    def __post_init__(self) -> None:
        check_settings(self)

    @property
    def max_rotational(self) -> float:
        """The top rotational speed, rad/s: the paper's bound 0.1·180/(π·ω), ω = ``wheel_omega``."""
        return 0.1 * 180.0 / (math.pi * self.wheel_omega)


@dataclass(frozen=True)
class PaperProgress:
    """``kind = "paper"``: r^l = LP(t) = <e(t - tau)> - <e(t)>, signed, as the paper and IAC
    define it (services/motivation/progress.py, ``PaperLP``)."""

    SECTION: ClassVar[str] = "motivation.progress"
    kind: Literal["paper"] = "paper"
    """the measure."""
    full_windows: bool = False
    """LP 0 until both windows are full (a cell's theta + tau + 1 errors); false: LP from a
    cell's 16th error on, its windows shorter and overlapping until then."""

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class RobustProgress:
    """``kind = "robust"``: LP beyond its standard error, plus an exploration bonus for
    little-tried cells: max(0, LP - z·SE) + optimism / sqrt(1 + n) (``RobustLP``)."""

    SECTION: ClassVar[str] = "motivation.progress"
    kind: Literal["robust"] = "robust"
    """the measure."""
    z: float = span(1.0, 0.0, 10.0)
    """progress counts only beyond z standard errors of the window difference."""
    optimism: float = span(0.01, 0.0, 10.0)
    """the bonus optimism / sqrt(1 + n) of a cell that has seen n errors."""

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class TrendProgress:
    """``kind = "trend"``: the fall of the error's least-squares trend over a cell's last
    ``window`` errors, beyond z standard errors of the slope, plus the robust measure's bonus
    (``TrendLP``)."""

    SECTION: ClassVar[str] = "motivation.progress"
    kind: Literal["trend"] = "trend"
    """the measure."""
    window: int = span(200, 10, 100_000)
    """the errors of a cell the trend is fitted over (its history keeps at least these)."""
    z: float = span(1.0, 0.0, 10.0)
    """progress counts only beyond z standard errors of the slope."""
    optimism: float = span(0.01, 0.0, 10.0)
    """the bonus optimism / sqrt(1 + n) of a cell that has seen n errors."""
    absolute: bool = False
    """a significant rise of a cell's error counts as much as a fall (absolute progress, as
    ALP-GMM and R-IAC take it: new situations are interesting too; noise has no trend and the
    mastered a flat one, so both stay at 0)."""

    def __post_init__(self) -> None:
        check_settings(self)


ProgressSettings = PaperProgress | RobustProgress | TrendProgress
"""``[motivation.progress]``: the measure of learning progress, one table per kind."""


@dataclass(frozen=True)
class ArrivalErrors:
    """``kind = "arrival"``: LP is measured on each exemplar's error when it arrives (IAC's)."""

    SECTION: ClassVar[str] = "motivation.errors"
    kind: Literal["arrival"] = "arrival"
    """the error series."""

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class LeaveOneOutErrors:
    """``kind = "loo"``: after each exemplar, the mean leave-one-out error of the current
    expert on up to ``sample`` of its cell's exemplars: the cell's competence, re-measured on
    the same exemplars, so a fall is what the expert has learnt (services/motivation/learner.py)."""

    SECTION: ClassVar[str] = "motivation.errors"
    kind: Literal["loo"] = "loo"
    """the error series."""
    sample: int = span(32, 2, 10_000)
    """the most exemplars of a cell re-predicted after each exemplar (evenly spaced in its leaf)."""

    def __post_init__(self) -> None:
        check_settings(self)


ErrorSettings = ArrivalErrors | LeaveOneOutErrors
"""``[motivation.errors]``: the error series LP is measured on, one table per kind."""


@dataclass(frozen=True)
class MotivationConfig:
    """The intrinsic motivation system (IAC, DESIGN §6). Two families of variants are tables
    of their own, each with a ``kind`` and only the settings that kind takes:
    ``[motivation.progress]`` (the measure of learning progress) and ``[motivation.errors]``
    (the error series it is measured on). ``progress = "trend"`` is short for
    ``[motivation.progress] kind = "trend"`` with that kind's defaults."""

    SECTION: ClassVar[str] = "motivation"
    split_threshold: int = span(250, 2, 1_000_000)
    """C1: a leaf splits when it holds more than this many exemplars."""
    k: int = span(3, 1, 1000)
    """neighbours of the memory-based expert."""
    distance_weighted: bool = True
    """weight neighbours by 1/distance (else a plain mean)."""
    theta: int = span(25, 1, 10_000)
    """the mean error is taken over the last theta + 1 errors."""
    tau: int = span(15, 1, 10_000)
    """LP = <e(t - tau)> - <e(t)>."""
    min_child_fraction: float = above(0.2, 0, 0.5)
    """C2: each child keeps at least this fraction of the parent's exemplars."""
    bins_translational: int = span(2, 1, 32)
    """motor bins (shared/bins.py): equal-width bins of normalised v; 2 = sign of v."""
    bins_rotational: int = span(2, 1, 32)
    """motor bins: equal-width bins of normalised w; 2 = sign of w."""
    bins_gripper: bool = True
    """motor bins: one per gripper level. 1, 1, false is IAC as published (one value per region)."""
    progress: ProgressSettings = field(default_factory=PaperProgress)
    """the intrinsic reward r^l (services/motivation/progress.py): kind 'paper' (signed LP),
    'robust' (LP beyond its standard error, plus an exploration bonus for little-tried cells)
    or 'trend' (the fall of the error's least-squares trend, plus the same bonus)."""
    errors: ErrorSettings = field(default_factory=ArrivalErrors)
    """the error series LP is measured on: kind 'arrival' (IAC's) or 'loo' (leave-one-out)."""
    split_histories: Literal["held", "own", "parent"] = "held"
    """what a new leaf's error histories are: 'held' (the default: the errors its own
    exemplars arrived with, in arrival order, per motor bin, and each cell worth its parent's
    value until it is tried again; the parent's early errors, and the LP they imply, stay with
    the exemplars they belong to), 'own' (the same without the held value) or 'parent' (IAC
    as published, the default before: a copy of the parent's, so LP runs on across a split;
    deploy/overlays/parent-histories.toml)."""
    learn_command: Literal["executed", "chosen"] = "executed"
    """the translational command in SM(t-1): 'executed' (the default: as the safety filter
    passed it) or 'chosen' (as eq. 3 or the random draw asked for it, the filter being part of
    the body: a command clipped at a wall then learns in the cell it was chosen in, so that
    cell's value follows what choosing it does)."""
    expert: Literal["leaf", "cell"] = "leaf"
    """what a prediction is made from: 'leaf' (IAC's: the k nearest of the leaf's exemplars)
    or 'cell' (the k nearest of those of the query's motor bin in the leaf, the whole leaf
    while the bin holds fewer than k: a leaf whose split did not fall on a bin's edge then
    predicts each bin from its own outcomes, not its neighbour's). Not with errors 'loo'."""
    split_on_change: bool = False
    """C2 on the change S(t) - S(t-1) instead of S(t) (the first s_dim inputs of SM(t-1)
    being S(t-1)). With S(t) ~ S(t-1) the plain criterion cuts sensor dimensions only,
    so no region ever offers action selection a motor choice (see docs/results, ablations)."""

    def __post_init__(self) -> None:
        check_settings(self)
        if self.expert == "cell" and isinstance(self.errors, LeaveOneOutErrors):
            raise ConfigError("[motivation] expert 'cell' does not go with errors 'loo' (leave-one-out is per leaf)")


@dataclass(frozen=True)
class RewardsConfig:
    """Extrinsic and tutor rewards (eq. 1-2, DESIGN §7)."""

    SECTION: ClassVar[str] = "rewards"

    history: int = span(15, 1, 10_000)
    """events kept per region and kind."""
    phi: float = above(0.99, 0, 1.0)
    """eq. 2 discount per step."""
    collision_penalty: float = span(-1.0, -100.0, 0.0)
    """K of a collision event (eq. 2)."""
    grip_reward: float = span(1.0, 0.0, 100.0)
    """K of a grip event (eq. 2)."""
    tutor_bound: float = above(10.0, 0, 1000.0)
    """tutor rewards outside [-bound, bound] are refused."""
    alpha_lp: float = span(1.0, 0.0, 100.0)
    """eq. 1 weight of learning progress r^l."""
    alpha_collision: float = span(0.3, 0.0, 100.0)
    """collisions weigh less than the other terms (the paper's choice)."""
    alpha_grip: float = span(1.0, 0.0, 100.0)
    """eq. 1 weight of the grip term r^g."""
    alpha_fiducial: float = span(1.0, 0.0, 100.0)
    """eq. 1 weight of the fiducial-progress term r^f."""
    alpha_tutor: float = span(1.0, 0.0, 100.0)
    """eq. 1 weight of the tutor term r^int."""
    revisit: float = span(0.0, 0.0, 100.0)
    """beta of the revisit bonus beta · sqrt(ln(1 + t) / (1 + n)) added to r^l of a (region,
    bin) cell that has seen n errors, valued at step t (UCB1's exploration term): a cell not
    tried for long regains value while the others are tried, so no choice is frozen at the
    value it had when last tried. 0: off (the paper)."""
    fiducial_reward: Literal["distance", "xy"] = "distance"
    """r^f: 'distance' (decrease of sqrt(x² + y²) between sightings) or 'xy' (decrease of
    |x| plus decrease of |y|, which pulls a rotating robot to the edge of the view)."""
    tutor_window: int = span(50, 0, 100_000)
    """a tutor reward may be about a step at most this many steps before the hub's."""
    tutor_lead: int = span(2, 0, 1000)
    """... or at most this many after it (the screen may see raw(t) before the hub is at t)."""

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class SafetySettings:
    """``[action.safety]``: the safety filter's bounds and how they act (services/action/safety.py).
    Driving forward, speed is bounded by the front sonars' clearance d: max(creep, gain · (d -
    margin)); backward likewise by the rear sonars."""

    SECTION: ClassVar[str] = "action.safety"
    kind: Literal["clip", "restrict", "restrict_greedy"] = "clip"
    """how the bounds act: "clip" (the paper: any command is chosen, its speed clipped to the
    bound), "restrict" (only commands within the bounds are chosen, so the command executed
    is the command chosen and its region learns) or "restrict_greedy" (eq. 3 chooses within
    the bounds, random actions are drawn in the whole space and clipped: restrict's two
    halves apart)."""
    margin: float = span(0.1, 0.0, 5.0)
    """m: at this clearance the bound reaches the creep speed."""
    gain: float = span(0.5, 0.0, 100.0)
    """1/s: bound = gain · (clearance - margin), above the creep speed."""
    creep_speed: float = above(0.05, 0, 1.0)
    """m/s allowed where the creep applies, at any clearance, so the robot can still reach the
    goal object (which the sonars see as an obstacle)."""
    forward_creep: Literal["always", "object"] = "always"
    """where the creep speed is allowed forward: "always" (at any clearance) or "object" (only
    while the goal object's fiducial is seen ahead, within the front sonars' cone: elsewhere
    the bound falls to 0 at the margin, so the robot no longer creeps into walls)."""
    reverse_creep: Literal["always", "object", "never"] = "always"
    """where it is allowed backward: "always", "object" (only while the goal object is seen
    ahead, so the robot may back off it to come at it again but not creep back into a wall)
    or "never" (the backward bound falls to 0 at the rear margin)."""
    creep_gap: float = span(0.0, 0.0, 1.0)
    """m: where the creep applies, it goes no nearer than this to what the sonars see: in one
    step the robot creeps at most (clearance - creep_gap) / the control period, so it comes to
    rest this far short instead of pushing into it; forward while the goal object is seen
    ahead it still creeps to contact (how a grip begins). 0: the creep goes on to contact
    (the paper's filter)."""
    gap_corners: bool = True
    """with ``corner_sonars`` and a ``creep_gap``: the creep keeps the gap from what the corner
    sonars see in the body's way too; false: from what the ±10°, ±30° (±150°, ±170°) cones
    see only, so a corner may still creep on to contact."""
    corner_sonars: bool = False
    """the sonars at the body's corners (±50° ahead, ±130° behind) bound the speed as well,
    where what they see lies within the body's width (projected on the direction of travel);
    false: only the ±10°, ±30° sonars ahead and ±150°, ±170° behind."""

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class HoldSettings:
    """``[action.hold]``: how long a chosen command is kept (services/action/core.py)."""

    SECTION: ClassVar[str] = "action.hold"
    steps: int = span(1, 1, 1000)
    """steps a chosen command is kept (eq. 3's and the random ones alike): 1 chooses every
    step (the paper); k > 1 keeps M(t) for up to k steps while the safety filter passes it
    unchanged, then chooses again (a command the filter would cut ends the hold)."""
    release_on_collision: bool = False
    """a held command also ends when the robot collided in the step it drove (a bumper
    pressed or a stall in percept(t)), so a command that has met something is not pushed on;
    false: only the filter ends a hold."""

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class HorizonSettings:
    """``[action.horizon]``: a value that looks past the next step (services/action/core.py)."""

    SECTION: ClassVar[str] = "action.horizon"
    gamma: float = span(0.0, 0.0, 1.0, high_open=True)
    """0 values a cell by eq. 1 alone, the reward expected of the next step (the paper);
    0 < gamma < 1 adds gamma · C(cell), C the best value eq. 3 found at the S(t+1) each time
    after the cell was executed (a running mean at ``rate``), so a cell is also worth where
    it leads: Q-learning's target over the (leaf, bin) cells."""
    rate: float = above(0.1, 0, 1.0)
    """the rate of that running mean, in (0, 1]."""

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class ActionConfig:
    """Action selection (eq. 3, DESIGN §8). The body's safety filter, the hold of a chosen
    command and the horizon of a value are tables of their own: ``[action.safety]``,
    ``[action.hold]``, ``[action.horizon]`` (``safety = "restrict"`` is short for
    ``[action.safety] kind = "restrict"``, ``hold = 3`` for ``[action.hold] steps = 3``)."""

    SECTION: ClassVar[str] = "action"
    epsilon: float = span(0.3, 0.0, 1.0)
    """probability of a uniformly random action."""
    oracle_candidates: int = span(100_000, 1, 10_000_000)
    """candidate actions of the literal sampled selector (the test oracle)."""
    safety: SafetySettings = field(default_factory=SafetySettings)
    """the safety filter: its bounds and how they act."""
    hold: HoldSettings = field(default_factory=HoldSettings)
    """how long a chosen command is kept."""
    horizon: HorizonSettings = field(default_factory=HorizonSettings)
    """how far past the next step a cell's value looks."""
    persist: bool = False
    """eq. 3's tie broken toward the command it chose last: true keeps that command while its
    cell at S(t) is still among the best, the safety filter passes it unchanged and the robot
    is not blocked (no collision in percept(t)), so a choice changes only when the values
    say so (persistence as in ethological action selection; services/action/select.py);
    false (the paper): a uniform command in the best cells every step."""

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class TutorConfig:
    """The scripted tutor: a model of a person watching the robot."""

    SECTION: ClassVar[str] = "tutor"

    scripted: bool = True
    """interactive condition: the scripted tutor judges every step and the reward hub joins
    step t only with its verdict on it (deterministic); false: a person at ``curiobot tutor``
    (``up --tutor person`` sets it), whose rewards the hub takes as they come."""
    attention: float = span(0.3, 0.0, 1.0)
    """probability that the tutor is watching at a given step."""
    delay: int = span(2, 0, 1000)
    """reaction delay, steps (0.2 s at dt = 0.1)."""
    reward: float = span(0.5, 0.0, 100.0)
    """value sent for progress toward the goal (its negative for moving away)."""
    min_progress: float = span(0.01, 0.0, 10.0)
    """m of approach (or retreat) in one step that the tutor notices (0.1 m/s)."""
    reaction_time: float = span(0.5, 0.0, 60.0)
    """s between what a person saw and their key press: the tutor screen's reward is about
    the step on screen minus this (in control periods)."""
    credit_step: bool = True
    """name the step judged in each reward (``about``), so the hub credits that step's
    region and bin; false: the hub credits wherever the robot is when it arrives."""
    rich: bool = False
    """the rich tutor: also rewards grips, closing on the object and turning toward it
    (services/tutor/scripted.py); false: approach/retreat only."""
    stand_in: bool = False
    """with a person at ``curiobot tutor`` (``scripted = false``): the scripted tutor still
    runs and rewards until the first reward from anyone else, then falls silent for the rest
    of the run (``up``'s real-time demo: a grip within minutes with no one at the keyboard)."""
    turn_reward: float = span(0.25, 0.0, 100.0)
    """rich tutor: value for turning toward the object (its negative for away)."""
    min_turn_deg: float = span(2.0, 0.0, 180.0)
    """rich tutor: change of bearing to the object, degrees in one step, that it notices."""

    def __post_init__(self) -> None:
        check_settings(self)


@dataclass(frozen=True)
class Scenario:
    """A start state, what the robot may do and when the run ends."""

    name: str = "full"
    """the scenario's name (its file name in deploy/scenarios/)."""
    world: str = "two_rooms"
    """the world file in deploy/worlds/ (without .toml)."""
    robot: tuple[float, float, float] = (3.0, 0.0, 180.0)
    """start pose x, y (m), heading (degrees)."""
    goal: tuple[float, float] = (-2.5, 0.0)
    """where the goal object stands, x, y (m)."""
    translational: bool = True
    """the robot may translate (else v is pinned at 0)."""
    rotational: bool = True
    """the robot may rotate (else w is pinned at 0)."""
    gripper: bool = True
    """the robot may use its gripper (else the command is "none")."""
    goal_event: Literal["grip", "beam"] = "grip"
    """what ends the run: 'grip' (object held) or 'beam' (object between the paddles)."""
    end_at_goal: bool = True
    """stop the run at the goal event (else run to step_limit, counting goal events)."""
    step_limit: int = span(6000, 1, 10_000_000)
    """learning steps after which the run ends."""
    motivation: dict[str, Any] = field(default_factory=dict)
    """overrides of the [motivation] section for this scenario."""
    source: str = ""
    """the file it came from when not one of deploy/scenarios (services are handed this path)."""

    def __post_init__(self) -> None:
        check_settings(self, f"scenario {self.name}")
        if not all(math.isfinite(v) for v in (*self.robot, *self.goal)):
            raise ConfigError(f"[scenario {self.name}] robot and goal must be finite, not {self.robot} and {self.goal}")


@dataclass(frozen=True)
class RunConfig:
    """Everything one run needs."""

    seed: int = 0
    """run seed: every random draw derives from it."""
    robot: str = "p2dx"
    """robot id, the key segment after curiobot/."""
    condition: Condition = "intrinsic"
    """reward setting or baseline (CONDITIONS)."""
    scenario: Scenario = field(default_factory=Scenario)
    """start state, motor restrictions, end of the run."""
    world: WorldConfig = field(default_factory=WorldConfig)
    """the [world] section."""
    motivation: MotivationConfig = field(default_factory=MotivationConfig)
    """the [motivation] section (with the scenario's overrides)."""
    rewards: RewardsConfig = field(default_factory=RewardsConfig)
    """the [rewards] section."""
    action: ActionConfig = field(default_factory=ActionConfig)
    """the [action] section."""
    tutor: TutorConfig = field(default_factory=TutorConfig)
    """the [tutor] section."""

    def __post_init__(self) -> None:
        check_settings(self, "run")

    @property
    def tutored(self) -> bool:
        """Whether a tutor takes part (the interactive condition)."""
        return self.condition == "interactive"

    @property
    def judged(self) -> bool:
        """Whether the scripted tutor judges every step, so the hub joins each step with its
        verdict (a tutored run with ``[tutor] scripted``)."""
        return self.tutored and self.tutor.scripted


@dataclass(frozen=True)
class FusionConfig:
    """What fusion needs to know of the world and the scenario (no section of its own)."""

    world: WorldConfig
    goal_event: str = "grip"
    """'grip' (the object is gripped) or 'beam' (the object breaks a gripper beam)."""

    @classmethod
    def of(cls, cfg: RunConfig) -> FusionConfig:
        """A run's: its world and its scenario's goal event."""
        return cls(cfg.world, cfg.scenario.goal_event)


SECTIONS: tuple[str, ...] = tuple(
    name
    for name, hint in typing.get_type_hints(RunConfig).items()
    if dataclasses.is_dataclass(hint) and hint is not Scenario
)
"""the TOML sections: one per config dataclass of RunConfig (a scenario has its own files)."""
