"""The sensorimotor layout every service agrees on: S(t), M(t) and the sonar ring.

S(t) has 25 named dimensions, each normalised to [0, 1] (paper §IV-A). "Nothing seen"
encodings:
- fiducial not seen: ``fiducial_x`` = 1.0 (as far as the finder's range) and
  ``fiducial_y`` = 0.5 (straight ahead), i.e. "nothing near";
- no blob: ``blob_area`` = 0.0 (an area of zero means no blob) and ``blob_x`` = 0.5;
- a sonar with nothing in range reads 5.0 m, i.e. 1.0.

M(t) normalised: v from [-vmax, vmax] and w from [-wmax, wmax] to [0, 1], the gripper
one of three levels (open 0, none 0.5, close 1). Fusion, motivation, action and the
recorder all read these names from here, never from one another.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SENSOR_DIM = 25
MOTOR_DIM = 3
SM_DIM = SENSOR_DIM + MOTOR_DIM
GRIPPER_COMMANDS = ("open", "none", "close")


@dataclass(frozen=True)
class Dim:
    name: str
    meaning: str


SENSOR_LAYOUT: tuple[Dim, ...] = (
    *(Dim(f"sonar_{i}", f"sonar {i} range / 5 m") for i in range(16)),
    Dim("bumper_left", "1 while the left bumper touches something"),
    Dim("bumper_right", "1 while the right bumper touches something"),
    Dim("bumper_front", "1 while the front bumper touches something"),
    Dim("gripper_beam", "0 no beam broken, 0.5 outer beam only, 1 inner beam (touch)"),
    Dim("gripper_closure", "paddle closure, 0 open .. 1 closed"),
    Dim("fiducial_x", "goal fiducial x / 8 m (robot frame, ahead); 1 when not seen"),
    Dim("fiducial_y", "(goal fiducial y + 8 m) / 16 m (robot frame, left); 0.5 when not seen"),
    Dim("blob_area", "largest blob's area / image area; 0 when no blob"),
    Dim("blob_x", "largest blob's image x / image width; 0.5 when no blob"),
)
SENSOR_NAMES: tuple[str, ...] = tuple(d.name for d in SENSOR_LAYOUT)
INDEX: dict[str, int] = {name: i for i, name in enumerate(SENSOR_NAMES)}

MOTOR_NAMES: tuple[str, ...] = ("translational", "rotational", "gripper")
"""M(t) normalised: v from [-vmax, vmax], w from [-wmax, wmax], gripper open 0, none 0.5, close 1."""
SM_NAMES: tuple[str, ...] = SENSOR_NAMES + MOTOR_NAMES

GRIPPER_LEVEL: dict[str, float] = {"open": 0.0, "none": 0.5, "close": 1.0}
"""the gripper command as a normalised motor coordinate."""
GRIPPER_OF_LEVEL: dict[float, str] = {level: name for name, level in GRIPPER_LEVEL.items()}
LEVELS: tuple[float, ...] = (0.0, 0.5, 1.0)
"""the gripper's three levels, each a third of that dimension's measure."""


def normalise_motor(
    translational: float, rotational: float, gripper: str, max_translational: float, max_rotational: float
) -> tuple[float, float, float]:
    """M(t) in [0,1]³: v and w from their symmetric bounds, gripper open 0 / none 0.5 / close 1."""
    v = (translational / max_translational + 1.0) / 2.0
    w = (rotational / max_rotational + 1.0) / 2.0
    return (min(1.0, max(0.0, v)), min(1.0, max(0.0, w)), GRIPPER_LEVEL[gripper])


def denormalise_motor(
    action: np.ndarray | tuple[float, float, float], max_translational: float, max_rotational: float
) -> tuple[float, float, str]:
    """The inverse of ``normalise_motor``: (v m/s, w rad/s, gripper command)."""
    v = (2.0 * float(action[0]) - 1.0) * max_translational
    w = (2.0 * float(action[1]) - 1.0) * max_rotational
    return v, w, GRIPPER_OF_LEVEL[float(action[2])]


SONAR_POSES = np.array(
    [
        (0.075, 0.130, 90),
        (0.115, 0.115, 50),
        (0.150, 0.080, 30),
        (0.170, 0.025, 10),
        (0.170, -0.025, -10),
        (0.150, -0.080, -30),
        (0.115, -0.115, -50),
        (0.075, -0.130, -90),
        (-0.155, -0.130, -90),
        (-0.195, -0.115, -130),
        (-0.230, -0.080, -150),
        (-0.250, -0.025, -170),
        (-0.250, 0.025, 170),
        (-0.230, 0.080, 150),
        (-0.195, 0.115, 130),
        (-0.155, 0.130, 90),
    ],
    dtype=float,
)
"""the 16 sonar poses (x m, y m, heading °) in the robot frame, Stage's ``pioneer.inc``."""
SONAR_XY = SONAR_POSES[:, :2].copy()
SONAR_ANGLE = np.radians(SONAR_POSES[:, 2])
FRONT_SONARS = (2, 3, 4, 5)
"""sonars looking ahead (±10°, ±30°): the safety filter's view of the way forward."""
REAR_SONARS = (10, 11, 12, 13)
"""sonars looking back (±150°, ±170°)."""


# The body and gripper in the robot frame (x forward, y left), Stage's numbers: the world
# simulates them (services/world/robot.py), the recorder draws them.
BODY_LENGTH, BODY_WIDTH, ORIGIN_X = 0.44, 0.38, -0.04
"""the P2-DX body, 0.44 x 0.38 m, its centre 0.04 m behind the origin (Stage's offset)."""
FRONT_X = ORIGIN_X + BODY_LENGTH / 2  # 0.18
REAR_X = ORIGIN_X - BODY_LENGTH / 2  # -0.26
HALF_W = BODY_WIDTH / 2
GRIPPER_TIP_X = FRONT_X + 0.22
PADDLE_GAP = 0.10
"""half the distance between the open paddles."""
