"""What the tutor's screen tells a person, from literal messages over LocalBus (no terminal)."""

from __future__ import annotations

import math

import pytest

from curiobot.services.tutor.client import Entry, TutorClient, side
from curiobot.services.tutor.screen import TutorScreen
from curiobot.shared import messages as m
from curiobot.shared.bins import MotorBins
from curiobot.shared.bus import LocalBus


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.mark.parametrize(
    "degrees,word",
    [(0, "ahead"), (10, "ahead"), (45, "ahead-left"), (90, "left"), (140, "behind-left"), (180, "behind")],
)
def test_a_bearing_in_a_persons_words(degrees, word):
    assert side(math.radians(degrees)) == word
    mirrored = {"ahead-left": "ahead-right", "left": "right", "behind-left": "behind-right"}.get(word, word)
    assert side(math.radians(-degrees)) == mirrored


def screen_of(bus: LocalBus, clock: Clock, allowed=(True, True, True)) -> TutorScreen:
    client = TutorClient(bus, "pat", reaction_steps=0, clock=clock, world="world")
    return TutorScreen(client, 10.0, MotorBins(offset=0), allowed=allowed)


def test_the_screen_says_where_the_object_is_when_the_robot_does_not_see_it():
    bus, clock = LocalBus(), Clock()
    screen = screen_of(bus, clock)
    # the robot at the origin facing +x; the object 2.3 m behind it and to its left
    goal = (-2.3 * math.cos(math.radians(30)), 2.3 * math.sin(math.radians(30)))
    bus.publish(m.Raw(t=5, sim_time=0.5, pose=(0.0, 0.0, 0.0), goal=goal))
    bus.process()
    assert "object 2.3 m behind-left (the robot does not see it)" in screen._status()
    bus.publish(m.Percept(t=5, fiducial_seen=True, fiducial_x=1.0, fiducial_y=1.0))
    bus.publish(m.Raw(t=6, sim_time=0.6, pose=(0.0, 0.0, 0.0), goal=goal, beams=(True, False)))
    bus.process()
    text = screen._status()
    assert "object seen at distance 1.41 m, bearing +45° (ahead-left)" in text
    assert "object between the paddles" in text


def test_the_cell_and_the_command_shown_are_of_one_step_and_bins_name_only_what_the_scenario_allows():
    bus, clock = LocalBus(), Clock()
    screen = screen_of(bus, clock, allowed=(False, True, True))  # gripping: v pinned at 0
    bins = MotorBins(offset=0)
    b = 5
    bus.publish(m.Learning(t=7, region=3, error=0.1, mean_error=0.1, bin=b, lp=0.01, region_count=4))
    bus.publish(m.Motor(t=7, translational=0.0, rotational=0.1, gripper="close"))
    bus.publish(
        m.Learning(t=8, region=2, error=0.1, mean_error=0.1, bin=b, lp=0.02, region_count=4)
    )  # its command not in yet
    bus.process()
    text = screen._status()
    name = bins.name(b, (False, True, True))
    assert not name.startswith("v")
    assert f"learning at step 7: region 3, bin {b} ({name})" in text
    assert "last command (step 7) v +0.00 m/s  w +0.100 rad/s  close" in text


def test_the_persons_own_rewards_are_listed_with_where_each_was_credited():
    bus, clock = LocalBus(), Clock()
    screen = screen_of(bus, clock)
    screen.submit(Entry(1.0, "good"))
    bus.publish(m.TutorAck(t=9, sender="pat", id=1, accepted=True, value=1.0, region=4, about=8, bin=6))
    bus.publish(m.TutorAck(t=9, sender="someone else", id=1, accepted=True, value=-1.0, region=4, about=8, bin=6))
    screen._poll()
    text = screen._status()
    assert f"step 8: your +1 -> region 4, bin 6 ({MotorBins(offset=0).name(6)})" in text
    assert "your -1" not in text  # only this person's own


def test_the_run_has_ended_when_the_world_is_gone_for_good_not_when_it_restarts():
    bus, clock = LocalBus(), Clock()
    bus.declare_alive("world")
    screen = screen_of(bus, clock)
    bus.publish(m.Raw(t=40, sim_time=4.0, pose=(0.0, 0.0, 0.0), goal=(1.0, 0.0)))
    bus.process()
    bus.vanish("world")  # killed: the supervisor restarts it within a second or two
    clock.now += 1.5
    assert not screen.client.has_ended and "connected" in screen._status()
    bus.declare_alive("world")
    bus.publish(m.Raw(t=41, sim_time=4.1, pose=(0.0, 0.0, 0.0), goal=(1.0, 0.0)))
    bus.process()
    bus.vanish("world")  # stopped with the set: gone for good
    clock.now += 3.5
    assert "the run has ended at step 41" in screen._status()
    screen._poll()
    assert any(line.startswith("the run has ended at step 41") for line in screen.log)
