"""Core checkpoints: a restored core continues as if never stopped, and the journal restarts."""

from __future__ import annotations

import pickle

import pytest

from curiobot import registry
from curiobot.runner import run
from curiobot.shared.checkpoint import MAGIC, CheckpointError, load, save
from curiobot.shared.journal import Journal
from curiobot.shared.loading import load_run_config

CHECKPOINTED = [s.name for s in registry.SPECS if s.checkpoints]
CFG = load_run_config(scenario="full", condition="interactive", seed=2)


def build(name: str) -> registry.Service:
    build = registry.spec(name).build
    assert build is not None
    return build(CFG, registry.seeds_for(CFG))


def inputs_of(name: str, steps: int = 400) -> list[object]:
    """Every message the service's core handles in an in-process run, in the order it does
    (observers subscribe before the cores, and the bus delivers in order)."""
    kinds = tuple(build(name).inputs)
    seen: list[object] = []
    run(CFG, steps, observers=(lambda bus: [bus.subscribe(cls, seen.append) for cls in kinds],))
    return seen


def feed(service: registry.Service, msgs: list[object], journal: Journal | None = None) -> list[object]:
    out = []
    for msg in msgs:
        if journal is not None:
            journal.append(msg)  # as the bus does, before the message is handled
        out += service.inputs[type(msg)](msg)
    return out


def test_every_journalled_core_but_motivations_is_checkpointed():
    # motivation has its own (the learner's file); the world keeps its own state; the
    # recorder's journal is its recording's backlog
    assert CHECKPOINTED == ["fusion", "rewards", "action", "tutor"]


@pytest.mark.parametrize("name", CHECKPOINTED)
def test_a_core_restored_from_its_checkpoint_continues_as_if_never_stopped(tmp_path, name):
    msgs = inputs_of(name)
    assert len(msgs) > 350
    expected = feed(build(name), msgs)
    half = len(msgs) // 2
    journal = Journal(tmp_path / "j.bin")
    killed = build(name)
    out = feed(killed, msgs[:half], journal)
    save(killed.core, tmp_path / "c.ckpt", journal)
    assert (journal.generation, journal.count) == (1, 0)  # the journal starts again
    since = feed(killed, msgs[half : half + 10], journal)  # handled after the checkpoint
    journal.close()  # then kill -9: the core is gone, its checkpoint and journal are not
    # the restart: restore, replay what the journal holds since, go on
    restarted, again = build(name), Journal(tmp_path / "j.bin")
    load(restarted.core, tmp_path / "c.ckpt", again)
    assert feed(restarted, list(again.messages())) == since  # the replay (the bus drops what it publishes)
    again.close()
    out += since + feed(restarted, msgs[half + 10 :])
    assert len(out) > 100 and out == expected


def test_a_kill_between_the_snapshot_and_the_new_generation_skips_what_the_snapshot_holds(tmp_path, monkeypatch):
    msgs = inputs_of("rewards", 200)
    expected = feed(build("rewards"), msgs)
    journal = Journal(tmp_path / "j.bin")
    killed = build("rewards")
    out = feed(killed, msgs[:100], journal)
    with monkeypatch.context() as patch:
        patch.setattr(Journal, "reset", lambda self, generation, keep_after=None: None)  # killed before it
        save(killed.core, tmp_path / "c.ckpt", journal)
    feed(killed, msgs[100:110], journal)
    journal.close()
    restarted, again = build("rewards"), Journal(tmp_path / "j.bin")
    assert (again.generation, again.count) == (0, 110)
    load(restarted.core, tmp_path / "c.ckpt", again)
    replay = list(again.messages())
    again.close()
    assert len(replay) == 10
    out += feed(restarted, replay) + feed(restarted, msgs[110:])
    assert out == expected


def test_a_checkpoint_of_another_core_or_version_or_a_damaged_one_is_refused(tmp_path):
    journal = Journal(tmp_path / "j.bin")
    path = tmp_path / "c.ckpt"
    save(build("fusion").core, path, journal)
    with pytest.raises(CheckpointError, match="holds a .*FusionCore, not a .*RewardsCore"):
        load(build("rewards").core, path, journal)
    saved = pickle.loads(path.read_bytes()[len(MAGIC) :])
    del saved["state"]["cfg"]
    path.write_bytes(MAGIC + pickle.dumps(saved))
    with pytest.raises(CheckpointError, match="another version"):
        load(build("fusion").core, path, journal)
    path.write_bytes(MAGIC + b"not a pickle")
    with pytest.raises(CheckpointError, match="cannot be read"):
        load(build("fusion").core, path, journal)
    save(build("fusion").core, path, journal)  # generation 1 -> 2
    journal.reset(5)  # a journal that moved on without it
    with pytest.raises(CheckpointError, match="holds journal generation 1, the journal is at 5"):
        load(build("fusion").core, path, journal)
    path.write_bytes(b"PK\x03\x04 something else")
    with pytest.raises(CheckpointError, match="not a curiobot core checkpoint"):
        load(build("fusion").core, path, journal)
    journal.close()
