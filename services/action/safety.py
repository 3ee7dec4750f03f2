"""The safety filter: no hasty approach to walls (paper §III).

Driving forward, speed is bounded by the clearance the front sonars (±10°, ±30°)
report: bound(d) = max(creep, gain · (d - margin)); backward likewise with the rear
sonars. The creep speed lets the robot still reach the goal object, which a sonar may
see as an obstacle; with ``[action.safety] reverse_creep = "never"`` it applies forward only
(the gripper is at the front, and a P2-DX has no rear bumper), so the backward bound falls to
0 at the margin. With ``forward_creep = "object"`` it applies forward only while the
goal object's fiducial is seen ahead, within ``OBJECT_CONE_DEG`` of the heading: the object
is then what the front sonars see, and elsewhere the forward bound falls to 0 at the margin
too (most stalls left under "restrict" are greedy creeps into a wall or an obstacle).
With ``corner_sonars = true`` the sonars at the body's corners (±50° ahead, ±130°
behind) bound the speed too, where what they see lies within the body's width: the point
each reports, projected on the direction of travel (the stalls left after that were the
body's corners meeting what the ±30° and ±150° cones do not see). With ``creep_gap`` > 0 the
creep stops that far short of what the sonars see instead of going on to contact (forward
toward the goal object seen ahead it still goes on: a grip begins so); a measured ablation
(docs/research-log.md), not the default.

``[action.safety] kind`` says how: "clip" (the paper's filter, the default) chooses a command in
the whole motor space and clips its speed to the bound; "restrict" chooses only among the
commands within the bounds (``allowed_translational``), so the command executed is the one
chosen. Under "clip", where the leaves cut the translational command, a command clipped to
the creep speed lands in another region than the one eq. 3 chose: that region learns, the
chosen one never does, and its value stays what it was when last tried, a choice the robot
repeats (reach_goal, seed 105: 301 of 422 greedy commands learnt elsewhere). And near a wall
every forward command, random ones included, becomes a creep into it. "restrict_greedy" takes
restrict's two halves apart: eq. 3 chooses within the bounds, the random actions (epsilon, the
random condition) are drawn in the whole space and clipped, as under "clip".
"""

from __future__ import annotations

import math
from collections.abc import Callable

from curiobot.shared.config import SafetySettings, WorldConfig
from curiobot.shared.layout import FRONT_SONARS, HALF_W, INDEX, REAR_SONARS, SONAR_ANGLE, SONAR_XY

OBJECT_CONE_DEG = 40.0
"""the goal's fiducial counts as ahead within this bearing: the front sonars' cone (±30°
headings) and half a sonar beam's width."""
FRONT_CORNERS, REAR_CORNERS = (1, 6), (9, 14)
"""the sonars at ±50° and ±130° (``[action.safety] corner_sonars``)."""
CORNER_PAD = 0.03
"""m beside the body within which a corner sonar's point counts as in the way."""
FRONT_LINE, REAR_LINE = float(SONAR_XY[3, 0]), float(SONAR_XY[11, 0])
"""the x (robot frame) the front and rear sonars' ranges are measured from."""


def speed_bound(clearance: float, cfg: SafetySettings, creep: bool = True) -> float:
    slowest = cfg.creep_speed if creep else 0.0
    return max(slowest, cfg.gain * (clearance - cfg.margin))


def bound(
    s: tuple[float, ...], ahead: bool, cfg: SafetySettings, world: WorldConfig, creep: bool = True, gap: float = 0.0
) -> float:
    """The speed bound (m/s, >= 0) ahead (or back) at S(t) (sonar / range), by the front (rear)
    sonars, never below the creep speed if ``creep``; with ``corner_sonars`` the corner
    sonars on that side count too (``corner_clearance``). With ``gap`` > 0 (m) the creep takes
    the robot no nearer than that to what the sonars see in one control period (the cones', and
    the corners' with ``gap_corners``)."""
    cones = min(s[i] for i in (FRONT_SONARS if ahead else REAR_SONARS)) * world.sonar_range
    clearance = min(cones, corner_clearance(s, ahead, world)) if cfg.corner_sonars else cones
    bounded = speed_bound(clearance, cfg, creep)
    if creep and gap > 0.0:  # the creep ends the gap short of what the sonars see
        kept = clearance if cfg.gap_corners else cones
        short = min(cfg.creep_speed, max(0.0, (kept - gap) / (world.dt * world.ticks_per_step)))
        bounded = max(cfg.gain * (clearance - cfg.margin), short)
    return bounded


def corner_clearance(s: tuple[float, ...], ahead: bool, world: WorldConfig) -> float:
    """How far the body can go ahead (or back) before it meets what a corner sonar sees within
    its width (``CORNER_PAD`` beside it), measured from the line the front (rear) sonars'
    ranges start at; inf if they see nothing in the way."""
    out = math.inf
    for i in FRONT_CORNERS if ahead else REAR_CORNERS:
        d = s[i] * world.sonar_range
        if d >= world.sonar_range:  # nothing in range
            continue
        x = SONAR_XY[i, 0] + d * math.cos(SONAR_ANGLE[i])
        y = SONAR_XY[i, 1] + d * math.sin(SONAR_ANGLE[i])
        if abs(y) <= HALF_W + CORNER_PAD:
            out = min(out, max(0.0, (x - FRONT_LINE) if ahead else (REAR_LINE - x)))
    return out


def object_ahead(s: tuple[float, ...], world: WorldConfig) -> bool:
    """Whether S(t) sees the goal's fiducial ahead (within ``OBJECT_CONE_DEG`` of the heading)."""
    fx = s[INDEX["fiducial_x"]]
    if fx >= 1.0:  # not seen
        return False
    x = fx * world.fiducial_range
    y = s[INDEX["fiducial_y"]] * 2.0 * world.fiducial_range - world.fiducial_range
    return abs(math.degrees(math.atan2(y, x))) <= OBJECT_CONE_DEG


CREEP_WHERE: dict[str, Callable[[tuple[float, ...], WorldConfig], bool]] = {
    "always": lambda s, world: True,
    "object": object_ahead,
    "never": lambda s, world: False,
}
"""where the creep speed applies, by ``forward_creep`` and ``reverse_creep``: at S(t)."""


def forward_bound(s: tuple[float, ...], cfg: SafetySettings, world: WorldConfig) -> float:
    """The bound towards the front sonars (the creep speed where ``forward_creep`` says)."""
    gap = cfg.creep_gap if cfg.creep_gap > 0.0 and not object_ahead(s, world) else 0.0
    return bound(s, True, cfg, world, creep=CREEP_WHERE[cfg.forward_creep](s, world), gap=gap)


def backward_bound(s: tuple[float, ...], cfg: SafetySettings, world: WorldConfig) -> float:
    """The bound towards the rear sonars (the creep speed where ``reverse_creep`` says)."""
    return bound(s, False, cfg, world, creep=CREEP_WHERE[cfg.reverse_creep](s, world), gap=cfg.creep_gap)


def safe_translational(v: float, s: tuple[float, ...], cfg: SafetySettings, world: WorldConfig) -> float:
    """Clip v (m/s) to the bound of the clearance in its direction; s is S(t) (sonar / range)."""
    if v > 0:
        return min(v, forward_bound(s, cfg, world))
    return max(v, -backward_bound(s, cfg, world))


def allowed_translational(s: tuple[float, ...], cfg: SafetySettings, world: WorldConfig) -> tuple[float, float]:
    """The normalised translational commands within the bounds at S(t): [v_low, v_high] of
    [0, 1] (v = (2·a - 1)·max_translational), never empty: it holds v = 0 (stop), and more
    while a creep speed is allowed."""
    backward, forward = backward_bound(s, cfg, world), forward_bound(s, cfg, world)
    vmax = world.max_translational
    return (1.0 - min(1.0, backward / vmax)) / 2.0, (1.0 + min(1.0, forward / vmax)) / 2.0


RESTRICTED: dict[str, tuple[bool, bool]] = {
    "clip": (False, False),
    "restrict": (True, True),
    "restrict_greedy": (True, False),
}
"""each ``[action.safety] kind``: whether eq. 3's choice, and whether a random one, is made
among the commands within the bounds (else in the whole space, then clipped)."""
