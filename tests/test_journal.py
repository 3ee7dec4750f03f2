"""The input journal: what a service handled, in order, back after a kill -9."""

from __future__ import annotations

from curiobot.shared import messages as m
from curiobot.shared.journal import Journal
from tests.examples import EXAMPLES


def test_every_message_comes_back_in_order(tmp_path):
    j = Journal(tmp_path / "j.bin")
    for e in EXAMPLES:
        j.append(e)
    j.close()
    back = list(Journal(tmp_path / "j.bin").messages())
    assert [type(b) for b in back] == [type(e) for e in EXAMPLES]
    assert [repr(b) for b in back] == [repr(e) for e in EXAMPLES]  # NaN-safe comparison


def test_a_torn_last_record_is_dropped_and_cut_off_and_appending_goes_on(tmp_path):
    path = tmp_path / "j.bin"
    j = Journal(path)
    j.append(m.Motor(t=1, translational=0.1, rotational=0.0))
    j.append(m.Motor(t=2, translational=0.2, rotational=0.0))
    j.close()
    path.write_bytes(path.read_bytes()[:-5])  # killed in the middle of writing the second
    j = Journal(path)
    j.append(m.Motor(t=3, translational=0.3, rotational=0.0))
    j.close()
    assert [msg.t for msg in Journal(path).messages()] == [1, 3]


def test_a_record_is_on_disk_before_the_message_is_handled(tmp_path):
    path = tmp_path / "j.bin"
    j = Journal(path)
    j.append(m.Motor(t=7, translational=0.1, rotational=0.0))
    # no close: what a kill -9 right after the append leaves
    assert [msg.t for msg in Journal(path).messages()] == [7]


def test_a_new_generation_starts_empty_and_a_snapshot_skips_what_it_holds(tmp_path):
    path = tmp_path / "j.bin"
    j = Journal(path)
    for t in range(3):
        j.append(m.Recorded(t))
    assert (j.generation, j.count) == (0, 3)
    j.reset(1)
    j.append(m.Recorded(3))
    j.close()
    again = Journal(path)
    assert (again.generation, again.count) == (1, 1)
    assert [msg.t for msg in again.messages()] == [3]
    # a kill between a snapshot and its reset: the old generation stays, the snapshot says
    # how many of its records it holds
    old = Journal(tmp_path / "k.bin")
    for t in range(4):
        old.append(m.Recorded(t))
    old.skip = 3
    assert [msg.t for msg in old.messages()] == [3]
    old.close()
    again.close()


def test_a_new_generation_keeps_the_records_not_yet_handled(tmp_path):
    path = tmp_path / "j.bin"
    j = Journal(path)
    for t in range(5):
        j.append(m.Motor(t=t, translational=0.1, rotational=0.0))
    # a service journalling on arrival handled up to its 3rd append: records 4 and 5 wait in its inbox
    assert j.handled(3) == 3
    j.reset(1, keep_after=j.handled(3))
    assert (j.generation, j.count) == (1, 2)
    j.append(m.Motor(t=5, translational=0.1, rotational=0.0))
    assert j.handled(6) == 3 and j.handled(4) == 1  # counted within the new generation
    j.close()
    again = Journal(path)
    assert (again.generation, again.count) == (1, 3)
    assert [msg.t for msg in again.messages()] == [3, 4, 5]
    again.reset(2, keep_after=3)  # all handled: empty, as reset(2)
    assert again.count == 0 and list(again.messages()) == []
    again.close()
