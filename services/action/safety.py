"""The safety filter: no hasty approach to walls (paper §III).

Driving forward, speed is bounded by the clearance the front sonars (±10°, ±30°)
report: bound(d) = max(creep, gain · (d - margin)); backward likewise with the rear
sonars. The creep speed lets the robot still reach the goal object, which a sonar may
see as an obstacle.
"""

from __future__ import annotations

from curiobot.shared.config import ActionConfig, WorldConfig
from curiobot.shared.layout import FRONT_SONARS, REAR_SONARS


def speed_bound(clearance: float, cfg: ActionConfig) -> float:
    return max(cfg.creep_speed, cfg.safety_gain * (clearance - cfg.safety_margin))


def safe_translational(v: float, s: tuple[float, ...], cfg: ActionConfig, world: WorldConfig) -> float:
    """Clip v (m/s) to the bound of the clearance in its direction; s is S(t) (sonar / range)."""
    sonars = FRONT_SONARS if v > 0 else REAR_SONARS
    clearance = min(s[i] for i in sonars) * world.sonar_range
    bound = speed_bound(clearance, cfg)
    return min(v, bound) if v > 0 else max(v, -bound)
