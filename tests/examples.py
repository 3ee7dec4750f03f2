"""One valid example of every message type (contract tests)."""

from __future__ import annotations

from curiobot.shared import messages as m
from curiobot.shared.layout import SM_DIM

EXAMPLES = [
    m.Raw(
        t=3,
        sim_time=0.3,
        sonar=tuple(0.1 * i for i in range(16)),
        bumpers=(False, True, False),
        beams=(True, False),
        gripper=0.4,
        gripper_closed=False,
        holding=False,
        gripped=False,
        stall=True,
        contacts=("wall",),
        fiducials=(m.Fiducial(1, 2.0, -0.5),),
        blobs=(m.Blob("red", 120.0, 33.5),),
        pose=(1.0, 2.0, 0.5),
        goal=(-2.5, 0.0),
    ),
    m.Percept(
        t=3,
        s=tuple(i / 25 for i in range(25)),
        collision=True,
        collided_with="wall",
        grip=False,
        fiducial_seen=True,
        fiducial_x=2.0,
        fiducial_y=-0.5,
        goal_reached=False,
    ),
    m.Learning(
        t=3,
        region=4,
        error=0.2,
        mean_error=0.25,
        lp=0.01,
        region_count=5,
        split=m.Split(parent=4, dim=7, value=0.31, low=5, high=6),
    ),
    m.Learning(t=4, region=5, error=0.2, mean_error=0.25, lp=-0.01, region_count=5, split=None, seen=12),
    m.RegionTable(
        t=3,
        sm_dim=SM_DIM,
        bins=2,
        regions=(
            m.RegionInfo(
                0,
                (0.0,) * SM_DIM,
                (1.0,) * SM_DIM,
                10,
                0.1,
                0.0,
                bin_mean_error=(0.1, 0.2),
                bin_lp=(0.0, 0.01),
                bin_seen=(4, 6),
            ),
        ),
    ),
    m.Rewards(t=3, region=4, events=(m.RewardEvent("collision", -1.0),), terms=(m.RewardTerm(4, "collision", -1.0),)),
    m.Motor(
        t=3, translational=0.2, rotational=-0.1, gripper="close", region=4, greedy=True, expected=0.5, requested=0.4
    ),
    m.TutorReward(t=3, value=1.0, note="good", sender="ana", id=7),
    m.TutorSeen(t=3, sender="scripted", reward=4),
    m.Recorded(t=3),
    m.TutorAck(t=3, sender="ana", id=7, accepted=False, reason="nan is not a finite number", value=float("nan")),
    m.Control(t=0, command="pause", scenario="full"),
]
