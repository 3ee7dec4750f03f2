"""What the recorder writes for a person watching: the world view, the LP plot's marks, the report."""

from __future__ import annotations

import json

import numpy as np
import pytest

from curiobot.runner import run
from curiobot.services.recorder import entities as E
from curiobot.services.recorder.reader import load, splits_at, summarise
from curiobot.services.recorder.recorder import FLUSH_EVERY, Recorder
from curiobot.shared.loading import load_run_config
from tests.conftest import run_cli


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "gripping.rrd"
    cfg = load_run_config(scenario="gripping", condition="extrinsic", seed=3)
    recorder = Recorder(cfg, path)
    result = run(cfg, steps=400, observers=(recorder.attach,))
    recorder.close()
    return path, result


def components(path, entity: str) -> dict[str, list]:
    """Every component column the file holds for one entity (static and per step)."""
    from rerun.chunk import RrdReader

    found: dict[str, list] = {}
    for chunk in RrdReader(path).stream():
        if str(chunk.entity_path).lstrip("/") != entity:
            continue
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name != "step" and ":" not in name:
                continue  # other timelines and row ids
            found.setdefault(name, []).extend(batch.column(name).to_pylist())
    return found


def test_the_world_is_drawn_y_up(recording):
    path, _ = recording
    scale = components(path, E.WORLD)["Transform3D:scale"]
    assert scale == [[[1.0, -1.0, 1.0]]]  # one static row holding one scale


def test_the_robot_is_drawn_as_its_body_and_paddles_at_its_pose(recording):
    path, _ = recording
    rec = load(path)
    poses = dict((t, p[0]) for t, p in rec.points[E.ROBOT])
    bodies = components(path, E.BODY)
    steps, strips = bodies["step"], bodies["LineStrips2D:strips"]
    rows = [(t, s) for t, s in zip(steps, strips) if s]
    assert len(rows) == len(poses)
    t, segments = rows[len(rows) // 2]
    corners = np.array([seg[0] for seg in segments])
    assert len(segments) == 4
    assert np.linalg.norm(corners.mean(axis=0) - (np.array(poses[t]))) < 0.1  # the body's centre is 4 cm behind
    sides = sorted(np.linalg.norm(np.array(seg[1]) - np.array(seg[0])) for seg in segments)
    assert sides == pytest.approx([0.38, 0.38, 0.44, 0.44], abs=1e-6)
    paddles = [s for s in components(path, E.PADDLES)["LineStrips2D:strips"] if s]
    assert len(paddles) == len(poses) and all(len(p) == 2 for p in paddles)


def test_the_cell_being_learnt_is_named_beside_the_robot(recording):
    path, _ = recording
    labels = [x for x in components(path, E.CELL)["Points2D:labels"] if x]
    assert labels and all(lab[0].startswith("region ") and " · LP " in lab[0] for lab in labels)
    # a motor bin by its name, in what gripping lets the robot do: w and the gripper, v pinned at 0
    assert any(word in labels[-1][0] for word in ("w+", "w-"))
    assert not any(word in lab[0] for lab in labels for word in ("v+", "v-"))


def test_splits_are_marked_on_the_lp_plot_and_the_goal_is_labelled(recording):
    path, result = recording
    rec = load(path)
    marks = [t for t, _ in rec.scalars[E.SPLITS]]
    assert marks == splits_at(rec) and len(marks) == result.summary()["splits"] > 0
    assert ["goal object"] in components(path, E.GOAL)["Points2D:labels"]
    goal_lines = [text for _, text in rec.texts if text.startswith(E.GOAL_PREFIX)]
    assert len(goal_lines) <= 1  # logged once, not every step after


def test_the_path_is_drawn_in_chunks_coloured_from_old_to_recent(recording):
    path, _ = recording
    strips, colours = [], []
    for k in range(10):
        found = components(path, f"{E.PATH}/{k}")
        if not found:
            break
        strips += found["LineStrips2D:strips"][-1]  # each chunk's last log holds the whole chunk
        colours += found["LineStrips2D:colors"][-1]
        assert len(found["LineStrips2D:strips"][0][0]) <= FLUSH_EVERY + 1  # logged as it grows, not at the end
    assert len(strips) == len(colours) == 2  # 400 steps: chunks of 250
    assert sum(len(s) for s in strips) - (len(strips) - 1) == len(load(path).points[E.ROBOT])  # shared ends
    assert strips[0][-1] == strips[1][0]
    assert colours[0] != colours[-1]


def test_report_names_leaf_regions_apart_from_regions_with_history_and_plots_from_step_0(recording, tmp_path):
    path, result = recording
    summary = summarise(load(path))
    assert summary["leaf_regions"] == result.summary()["regions"]
    assert summary["regions_with_history"] >= summary["leaf_regions"]
    done = run_cli("report", str(path), "--json", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    plots = json.loads(done.stdout)["plots"]
    assert sorted(p.rsplit("/", 1)[1] for p in plots) == ["learning_progress.png", "path.png", "rewards.png"]


def test_robust_limits_keep_the_bulk_and_zero_and_leave_out_a_spike():
    from curiobot.services.recorder.plots import robust_limits

    values = np.r_[np.linspace(-0.1, 0.1, 1000), 50.0]
    low, high = robust_limits(values)
    assert low < -0.09 and 0.09 < high < 1.0
    assert robust_limits(np.array([0.5, 0.6]))[0] < 0.0  # 0 is always in range


def test_a_message_is_recorded_once_per_step_and_a_reward_before_any_step_is_kept(tmp_path):
    from curiobot.shared import messages as m
    from curiobot.shared.bus import LocalBus

    cfg = load_run_config(scenario="gripping", condition="interactive", seed=0)
    recorder = Recorder(cfg, tmp_path / "r.rrd")
    bus = LocalBus()
    recorder.attach(bus)
    bus.publish(m.TutorReward(t=-1, value=1.0, sender="ana", id=1))  # sent before the screen saw a step
    for _ in range(3):  # a re-published step: recorded once
        bus.publish(m.Percept(t=0, s=(0.5,) * 25, collision=True))
    bus.process()
    recorder.close()
    rec = load(tmp_path / "r.rrd")
    assert len(rec.scalars[E.COLLISION]) == 1
    assert [text for _, text in rec.texts if text.startswith("tutor ana")] == ["tutor ana: +1"]


def test_a_recorder_resumed_from_its_checkpoint_records_each_step_once(tmp_path):
    """Kill after a checkpoint and some more steps: the restart cuts the segment back to the
    checkpoint's length, restores the state and records the journal's tail into a new segment;
    merged, every step is there once, and a step re-published after the restart stays out
    (before the checkpoint: the restored state knows it was recorded)."""
    from curiobot.services.recorder.node import _resume_segments, finalise
    from curiobot.shared import checkpoint
    from curiobot.shared import messages as m
    from curiobot.shared.bus import LocalBus
    from curiobot.shared.journal import Journal

    cfg = load_run_config(scenario="gripping", condition="extrinsic", seed=0)
    raws = []
    run(cfg, steps=150, observers=(lambda bus: bus.subscribe(m.Raw, raws.append),))
    first = Recorder(cfg, tmp_path / "recording.part0.rrd")
    bus, journal = LocalBus(), Journal(tmp_path / "recorder.bin")
    first.attach(bus)
    for raw in raws[:100]:
        journal.append(raw)
        bus.publish(raw)
    bus.process()
    length = first.sync()
    checkpoint.save(first, tmp_path / "recorder.ckpt", journal, segment=0, segment_bytes=length)
    for raw in raws[100:]:  # recorded after the checkpoint, then killed: no close, no footer
        journal.append(raw)
        bus.publish(raw)
    bus.process()
    assert first.sync() > length
    journal.close()

    again = Journal(tmp_path / "recorder.bin")
    saved = _resume_segments(tmp_path, tmp_path / "recorder.ckpt", again, None)
    assert saved is not None and (tmp_path / "recording.part0.rrd").stat().st_size == length
    second = Recorder(cfg, tmp_path / "recording.part1.rrd")
    second.restore_state(saved["state"])
    bus = LocalBus()
    second.attach(bus)
    tail = list(again.messages())
    assert [raw.t for raw in tail] == [raw.t for raw in raws[100:]]
    # the journal's tail, then a step of each side of the checkpoint again (re-published by the world)
    for msg in [*tail, raws[120], raws[90]]:
        bus.publish(msg)
    bus.process()
    second.close()
    again.close()
    recording = finalise(tmp_path)
    assert recording is not None
    assert sorted(t for t, _ in load(recording).points[E.ROBOT]) == [raw.t for raw in raws]


@pytest.mark.filterwarnings("ignore:RRD file has no footer")  # read while still being written
def test_what_is_buffered_goes_out_on_a_timer_before_a_batch_is_full(tmp_path):
    """In real time a step takes 0.5 s: a live viewer must not wait for a batch of
    ``FLUSH_EVERY`` of them (the node calls ``send_pending`` every ``SEND_EVERY`` seconds)."""
    from curiobot.services.recorder.node import SEND_EVERY, recorder_node
    from curiobot.shared import messages as m
    from curiobot.shared.bus import LocalBus

    cfg = load_run_config(scenario="gripping", condition="extrinsic", seed=0)
    raws = []
    run(cfg, steps=3, observers=(lambda bus: bus.subscribe(m.Raw, raws.append),))
    recorder = Recorder(cfg, tmp_path / "r.rrd")
    for raw in raws:
        recorder.on_raw(raw)
    recorder.rec.flush()
    assert load(tmp_path / "r.rrd").points.get(E.ROBOT, []) == []  # still buffered
    recorder.send_pending()
    recorder.rec.flush()
    assert sorted(t for t, _ in load(tmp_path / "r.rrd").points[E.ROBOT]) == [raw.t for raw in raws]
    recorder.close()
    node = recorder_node(cfg, LocalBus(), tmp_path / "run")
    assert [(period, fn.__name__) for period, fn in node.ticks] == [(SEND_EVERY, "send_pending")]
    node.close()


def test_the_cell_label_keeps_off_the_goals_label_and_inside_the_arena():
    from curiobot.services.recorder.recorder import LABEL_CHAR, LABEL_OFFSET, label_at

    bounds = (-5.0, -2.5, 5.0, 2.5)
    text = "region 6 · w+ close · LP +0.027"
    # gripping: the robot just below the object: the label goes below the robot, not onto the object
    x, y = label_at((-2.5, -0.37), (-2.5, 0.0), bounds, text)
    assert y == pytest.approx(-0.37 - LABEL_OFFSET) and x == pytest.approx(-2.5)
    # the robot just above it: above
    assert label_at((-2.5, 0.4), (-2.5, 0.0), bounds, text)[1] == pytest.approx(0.4 + LABEL_OFFSET)
    # far from the object: above the robot, as before
    assert label_at((3.0, 0.0), (-2.5, 0.0), bounds, text) == pytest.approx((3.0, LABEL_OFFSET))
    # by a wall: the text's half-width kept inside the arena, and the label below its top wall
    x, y = label_at((4.9, 2.4), None, bounds, text)
    assert x + 0.5 * LABEL_CHAR * len(text) <= 5.0 and y <= 2.5
