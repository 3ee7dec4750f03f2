"""The Pioneer P2-DX's geometry in its own frame (x forward, y left), Stage's numbers.

Body 0.44 x 0.38 m with Stage's origin offset of -0.04 m (the body, gripper and the 16
sonar poses of ``pioneer.inc`` live in ``curiobot.shared.layout``, which the recorder reads too),
three bumper strips (left, right, front) just outside the body, and a
gripper in front of the body: two paddles 0.10 m either side of the axis and two break
beams (inner, outer) across the gap.
"""

from __future__ import annotations

import math

# re-exported (``X as X``): the world's modules read the geometry here
from curiobot.shared.layout import BODY_LENGTH as BODY_LENGTH
from curiobot.shared.layout import BODY_WIDTH as BODY_WIDTH
from curiobot.shared.layout import FRONT_X as FRONT_X
from curiobot.shared.layout import GRIPPER_TIP_X as GRIPPER_TIP_X
from curiobot.shared.layout import HALF_W as HALF_W
from curiobot.shared.layout import ORIGIN_X as ORIGIN_X
from curiobot.shared.layout import PADDLE_GAP as PADDLE_GAP
from curiobot.shared.layout import REAR_X as REAR_X

BUMPER_DEPTH = 0.01
"""bumper strips reach this far beyond the body: contact within 1 cm presses them."""

BEAM_X = {"inner": FRONT_X + 0.04, "outer": FRONT_X + 0.16}


_M = BUMPER_DEPTH
HULL = (REAR_X, FRONT_X, -HALF_W, HALF_W)
"""the body as (x0, x1, y0, y1) in the robot frame."""
INFLATED = (REAR_X - _M, FRONT_X + _M, -HALF_W - _M, HALF_W + _M)
"""the body grown by the bumper depth: nothing overlaps it = no contact at all."""
BUMPERS = (
    (REAR_X + 0.02, FRONT_X - 0.02, HALF_W, HALF_W + _M),  # left
    (REAR_X + 0.02, FRONT_X - 0.02, -HALF_W - _M, -HALF_W),  # right
    (FRONT_X, FRONT_X + _M, -HALF_W + 0.02, HALF_W - 0.02),  # front
)


def to_robot_frame(x: float, y: float, heading: float, px: float, py: float) -> tuple[float, float]:
    dx, dy = px - x, py - y
    c, s = math.cos(heading), math.sin(heading)
    return dx * c + dy * s, -dx * s + dy * c
