"""What `curiobot up` decides before it starts anything: which services, in which stop phases."""

from __future__ import annotations

from curiobot.commands.procset import process_set, stop_phases
from curiobot.registry import SPECS
from curiobot.shared.config import DEPLOY
from curiobot.shared.loading import load_run_config


def names(cfg, person: bool) -> set[str]:
    return {s.name for s in process_set(cfg, person_tutors=person)}


def test_a_person_replaces_the_scripted_tutor_unless_it_stands_in_for_them():
    plain = load_run_config(scenario="gripping", condition="interactive")
    stand_in = load_run_config(
        [DEPLOY / "overlays" / "stand-in-tutor.toml"], scenario="gripping", condition="interactive"
    )
    assert "tutor" in names(plain, person=False)
    assert "tutor" not in names(plain, person=True)
    assert "tutor" in names(stand_in, person=True)  # until the person's first reward
    assert stand_in.tutor.stand_in and stand_in.tutor.rich and stand_in.tutor.attention == 1.0


def test_the_stop_phases_take_every_service_once_the_clock_first_the_router_last():
    everyone = [s.name for s in SPECS]
    phases = stop_phases(iter(everyone))  # any iterable, a generator too
    assert sorted(n for phase in phases for n in phase) == sorted(everyone)
    clock = next(s.name for s in SPECS if s.drives_loop)
    router = next(s.name for s in SPECS if not s.needs_bus)
    assert clock in phases[0] and phases[-1] == [router]


def test_what_a_step_publishes_follows_from_the_registry():
    """The recorder's ``recorded(t)`` waits for every message of step t: the registry's
    ``step_messages``, each in-loop service's per-step keys, the scripted tutor's verdict only
    while it judges every step, and never the acknowledgement itself."""
    import dataclasses

    from curiobot import registry
    from curiobot.shared import messages as m
    from curiobot.shared.loading import load_run_config

    plain = registry.step_messages(load_run_config(condition="intrinsic"))
    assert plain == {m.Raw, m.Percept, m.Learning, m.Rewards, m.Motor}
    judged = load_run_config(condition="interactive")
    assert registry.step_messages(judged) == plain | {m.TutorSeen}
    person = dataclasses.replace(judged, tutor=dataclasses.replace(judged.tutor, scripted=False))
    assert registry.step_messages(person) == plain and m.Recorded not in plain
