"""The world against geometry computed by hand (DESIGN §4)."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from curiobot.services.world import robot as rb
from curiobot.services.world.arena import build_space, ray_segments
from curiobot.services.world.collide import Collider, PymunkCollider
from curiobot.services.world.raycast import RayCaster, cast_numpy
from curiobot.shared.config import WorldConfig
from curiobot.shared.worlds import arena_from_dict, load_arena
from tests.conftest import world_with


def test_sonar_facing_a_wall_reads_its_distance_within_1cm():
    # Wall centre line at x = 2.0, 0.1 m thick: its face is at x = 1.95.
    world = world_with(walls=[(2.0, -3.0, 2.0, 3.0)])
    raw = world.reset()
    # sonars 3 and 4 sit at x = 0.170 and look ±10° off the axis.
    expected = (1.95 - 0.170) / math.cos(math.radians(10))
    assert raw.sonar[3] == pytest.approx(expected, abs=0.01)
    assert raw.sonar[4] == pytest.approx(expected, abs=0.01)
    # sonar 0 looks straight left (90°) with nothing there.
    assert raw.sonar[0] == 5.0


def test_sonar_reads_5_with_nothing_in_range():
    raw = world_with(walls=[(20.0, -3.0, 20.0, 3.0)]).reset()
    assert raw.sonar == (5.0,) * 16


def test_sonar_sees_the_goal_object():
    a = math.radians(10)
    # the object's centre 1 m along sonar 3's ray (from (0.170, 0.025), at 10°)
    world = world_with(goal=(0.170 + math.cos(a), 0.025 + math.sin(a)))
    assert world.reset().sonar[3] == pytest.approx(1.0 - 0.04, abs=1e-6)


@pytest.mark.parametrize(
    "side,wall,index",
    [
        ("left", (-2.0, 0.245, 2.0, 0.245), 0),
        ("right", (-2.0, -0.245, 2.0, -0.245), 1),
        ("front", (0.235, -2.0, 0.235, 2.0), 2),
    ],
)
def test_a_bumper_fires_on_contact_on_its_side(side, wall, index):
    # Walls whose faces are 5 mm from the body's side (half width 0.19; front edge 0.18).
    raw = world_with(walls=[wall]).step(0.0, 0.0)
    pressed = [i for i, b in enumerate(raw.bumpers) if b]
    assert pressed == [index], side
    assert raw.contacts == ("wall",)


def test_no_bumper_without_contact():
    raw = world_with(walls=[(3.0, -2.0, 3.0, 2.0)]).step(0.0, 0.0)
    assert raw.bumpers == (False, False, False)
    assert raw.contacts == ()


def test_driving_into_a_wall_stalls_without_passing_through():
    world = world_with(walls=[(1.0, -2.0, 1.0, 2.0)])
    world.reset()
    stalled = False
    for _ in range(60):
        raw = world.step(0.5, 0.0)
        stalled |= raw.stall
    assert stalled and raw.stall
    # front edge (x + 0.18) rests before the wall's face at 0.95, within the bumper depth
    front = raw.pose[0] + rb.FRONT_X
    assert 0.95 - rb.BUMPER_DEPTH <= front <= 0.95
    assert raw.bumpers[2]


def test_full_speed_into_a_thin_wall_does_not_tunnel():
    from curiobot.services.world.core import WorldCore

    cfg = WorldConfig(dt=0.5)  # 0.25 m per step against a wall 1 cm thick
    data_world = world_with(cfg=cfg)
    thin = arena_from_dict(
        {
            "wall_thickness": 0.01,
            "walls": [{"from": [1.0, -2.0], "to": [1.0, 2.0]}],
            "goal": {"radius": 0.04, "height": 0.2, "colour": "red", "fiducial_id": 1},
        }
    )
    world = WorldCore(cfg, data_world.scenario, 0, arena=thin)
    for _ in range(40):
        raw = world.step(0.5, 0.0)
    assert raw.pose[0] + rb.FRONT_X <= 0.995
    assert raw.stall


def test_gripper_closes_on_the_object_and_carries_it():
    # Object centred between the paddles, across the outer beam.
    gx = rb.BEAM_X["outer"]
    world = world_with(goal=(gx, 0.0))
    raw = world.reset()
    assert raw.beams == (False, True)
    gripped_at = None
    for i in range(rb_steps := 25):
        raw = world.step(0.0, 0.0, "close")
        if raw.gripped:
            gripped_at = i
    assert gripped_at is not None and raw.holding and raw.gripper_closed
    assert raw.gripper == pytest.approx(1.0 - 0.04 / rb.PADDLE_GAP)
    for _ in range(20):
        raw = world.step(0.5, 0.0)
    # carried: the object moved with the robot, still at the same place in its frame
    assert raw.goal[0] == pytest.approx(raw.pose[0] + gx, abs=1e-6)
    assert raw.goal[0] > gx + 0.4
    raw = world.step(0.0, 0.0, "open")
    assert not raw.holding
    assert rb_steps == 25


def test_gripper_closing_on_nothing_grips_nothing():
    world = world_with()
    for _ in range(25):
        raw = world.step(0.0, 0.0, "close")
    assert raw.gripper_closed and not raw.holding and not raw.gripped


def test_fiducial_in_view_reports_robot_frame_xy():
    world = world_with(goal=(2.0, 1.0))
    fid = world.reset().fiducials
    assert len(fid) == 1 and fid[0].x == pytest.approx(2.0) and fid[0].y == pytest.approx(1.0)


def test_fiducial_not_reported_out_of_its_field_of_view():
    assert world_with(goal=(-2.0, 0.3)).reset().fiducials == ()  # behind the robot (180° fov)
    assert world_with(goal=(8.5, 0.0)).reset().fiducials == ()  # beyond 8 m


def test_fiducial_not_reported_behind_an_obstacle():
    box = {"name": "box", "center": [1.0, 0.0], "size": [0.3, 0.3], "colour": "green"}
    assert world_with(goal=(2.0, 0.0), obstacles=[box]).reset().fiducials == ()
    assert world_with(goal=(2.0, 1.5), obstacles=[box]).reset().fiducials != ()


def test_blobs_appear_for_coloured_objects_in_view():
    boxes = [
        {"name": "a", "center": [2.0, 0.3], "size": [0.4, 0.4], "colour": "green"},
        {"name": "b", "center": [-2.0, 0.0], "size": [0.4, 0.4], "colour": "blue"},
    ]  # behind
    raw = world_with(goal=(1.0, -0.2), obstacles=boxes).reset()
    colours = {b.colour for b in raw.blobs}
    assert colours == {"green", "red"}
    green = next(b for b in raw.blobs if b.colour == "green")
    red = next(b for b in raw.blobs if b.colour == "red")
    assert green.x < 40 < red.x  # left of centre is small image x
    assert all(b.area > 0 for b in raw.blobs)


def test_same_seed_same_trajectory_with_noise():
    cfg = WorldConfig(sonar_noise_prop=0.05, sonar_noise_const=0.01)
    runs = []
    for _ in range(2):
        w = world_with(walls=[(2.0, -3, 2.0, 3)], cfg=cfg)
        w.reset(123)
        runs.append([w.step(0.3, 0.1).sonar for _ in range(50)])
    assert runs[0] == runs[1]
    w = world_with(walls=[(2.0, -3, 2.0, 3)], cfg=cfg)
    w.reset(124)
    assert [w.step(0.3, 0.1).sonar for _ in range(50)] != runs[0]


def test_native_ray_caster_matches_numpy_and_pymunk():
    arena = load_arena("two_rooms")
    segments, ids = ray_segments(arena)
    caster = RayCaster(segments, ids)
    space, _ = build_space(arena, (-2.5, 0.0))
    rng = np.random.default_rng(0)
    angles = rng.uniform(-math.pi, math.pi, 200)
    origins = np.column_stack([rng.uniform(-3.8, 3.8, 200), rng.uniform(-2.3, 2.3, 200)])
    rays = np.column_stack([origins, np.cos(angles), np.sin(angles)])
    circles, cids = np.array([[-2.5, 0.0, 0.04]]), np.array([len(arena.boxes)])
    d_native, id_native = (a.copy() for a in caster.cast(rays, 5.0, circles, cids))
    d_numpy, id_numpy = cast_numpy(rays, segments, ids, circles, cids, 5.0)
    np.testing.assert_allclose(d_native, d_numpy, atol=1e-9)
    np.testing.assert_array_equal(id_native, id_numpy)
    everything = pymunk.ShapeFilter()
    checked = 0
    for (ox, oy, ux, uy), d in zip(rays, d_native):
        if space.point_query_nearest((ox, oy), 0.0, everything) is not None:
            continue  # origin inside a shape: never so for a sonar (it sits inside the robot)
        checked += 1
        hit = space.segment_query_first((ox, oy), (ox + 5 * ux, oy + 5 * uy), 0, everything)
        expected = 5.0 if hit is None else hit.alpha * 5.0
        assert d == pytest.approx(expected, abs=1e-6)
    assert checked > 150


def test_native_collider_matches_pymunk():
    arena = load_arena("two_rooms")
    space, goal_body = build_space(arena, (-2.5, 0.0))
    native, reference = Collider(arena, space, goal_body), PymunkCollider(arena, space, goal_body)
    rng = np.random.default_rng(1)
    disagreements, hits = 0, 0
    for _ in range(2000):
        pose = (rng.uniform(-4.2, 4.2), rng.uniform(-2.7, 2.7), rng.uniform(-math.pi, math.pi))
        a = native.bits(*pose, rb.HULL, (-2.5, 0.0))
        b = reference.bits(*pose, rb.HULL, True and (-2.5, 0.0))
        hits += bool(a)
        disagreements += a != b
    assert hits > 200
    assert disagreements <= 2  # touching-contact edge cases may differ by a hair


def test_the_jitters_move_the_start_by_the_seed_and_draw_nothing_when_off():
    import dataclasses

    from curiobot.services.world.core import WorldCore
    from curiobot.shared.loading import load_run_config
    from curiobot.shared.worlds import placement_error

    cfg = load_run_config(scenario="full")
    plain = WorldCore(cfg.world, cfg.scenario, 7)
    state = plain.rng.bit_generator.state
    assert plain.reset().pose[:2] == (3.2, 0.0) and plain.rng.bit_generator.state == state  # nothing drawn
    jittered = dataclasses.replace(cfg.world, start_jitter=0.5, heading_jitter=180.0, goal_jitter=0.3)
    a, b = WorldCore(jittered, cfg.scenario, 7), WorldCore(jittered, cfg.scenario, 7)
    assert a.sense().pose == b.sense().pose and a.goal_xy == b.goal_xy  # the seed decides
    x, y, heading = a.sense().pose
    assert placement_error(a.arena, (x, y, math.degrees(heading)), a.goal_xy) is None
    assert (x, y) != (3.2, 0.0) and a.goal_xy != (-2.5, 0.0)
    c = WorldCore(jittered, cfg.scenario, 8)
    assert c.goal_xy != a.goal_xy
    c.restore(a.snapshot())  # a restarted world node takes the jittered start back
    assert c.sense() == a.sense()
