"""The layout of S(t): 25 named dimensions, each normalised to [0, 1] (paper §IV-A).

"Nothing seen" encodings:
- fiducial not seen: ``fiducial_x`` = 1.0 (as far as the finder's range) and
  ``fiducial_y`` = 0.5 (straight ahead), i.e. "nothing near";
- no blob: ``blob_area`` = 0.0 (an area of zero means no blob) and ``blob_x`` = 0.5;
- a sonar with nothing in range reads 5.0 m, i.e. 1.0.
"""

from __future__ import annotations

from dataclasses import dataclass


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

FRONT_SONARS = (2, 3, 4, 5)
"""sonars looking ahead (±10°, ±30°): the safety filter's view of the way forward."""
