"""Entity paths of a curiobot recording, shared by the recorder and ``curiobot report``.

Service name = entity root (STYLE 9): world/, fusion/ (S(t)), motivation/, rewards/,
action/, tutor/; ``log`` is the text log of splits, tutor rewards and the goal.
"""

from __future__ import annotations

WALLS = "world/walls"
OBSTACLES = "world/obstacles"
WORLD = "world"
"""carries the y-up transform: the 2D view is drawn from "/" so that it applies."""
ROBOT = "world/robot"
HEADING = "world/robot/heading"
BODY = "world/robot/body"
"""per step: the body outline (four segments) at the robot's pose."""
PADDLES = "world/robot/paddles"
"""per step: the two gripper paddles, closer together as the gripper closes."""
CELL = "world/robot/cell"
"""per step: a label beside the robot naming the (region, motor bin) it is learning in."""
PATH = "world/path"
"""the path so far: ``world/path/<k>``, a strip of PATH_CHUNK steps each (sharing their end
points), the newest dark, the one before it lighter, older ones lightest."""
SONAR = "world/sonar"
GOAL = "world/goal"
FIDUCIAL = "world/fiducial"
SENSORS = "fusion/s"
COLLISION = "fusion/collision"
COMMAND = "action/command"
"""per step, three named series: v (m/s), w (rad/s), gripper close (1/0)."""
CHOSEN = "action/region"
"""per step: the region whose (region, bin) cell eq. 3 chose (or the action fell in)."""
LP = "motivation/lp"
"""LP of region n, motor bin b at motivation/lp/<n>/<b>, logged whenever that cell learns."""
ERROR = "motivation/error"
"""mean error of region n, motor bin b at motivation/error/<n>/<b>."""
REGION_COUNT = "motivation/region_count"
SPLITS = "motivation/splits"
"""a point at 0 at each split, shown on the LP plot."""
REWARD_EVENTS = "rewards/events"
"""rewards/events/<kind>: each extrinsic or tutor reward as it is earned."""
TUTOR = "tutor/reward"
LOG = "log"
RUN = "run"
"""static: scenario, condition, seed as text."""

SPLIT_PREFIX = "split"
GOAL_PREFIX = "goal reached"
