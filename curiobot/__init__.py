"""curiobot, the program: the ``curiobot`` command, the service registry, runs, sets and experiments.

The top floor of three: ``curiobot`` imports the services (``curiobot.services.NAME``), a
service imports only ``curiobot.shared``, and ``curiobot.shared`` imports neither. Every
service passes through this file on its way to ``curiobot.shared``, so it imports nothing
but ``sys``.

Gymnasium 1.x loads no plugin entry points: ``import curiobot.env`` registers the ids of
``GYM_IDS``, and so does ``import curiobot`` when gymnasium is imported already
(``import gymnasium, curiobot``), at no cost to a program that does not use gymnasium.
"""

import sys as _sys

GYM_IDS: dict[str, dict[str, object]] = {
    "curiobot/Pioneer-v0": {},
    "curiobot/PioneerReach-v0": {"scenario": "reach_goal"},
    "curiobot/PioneerGrip-v0": {"scenario": "gripping"},
    "curiobot/PioneerFull-v0": {"scenario": "full"},
    "curiobot/PioneerReachRandom-v0": {"scenario": "reach_goal", "randomised": {"world.heading_jitter": 45.0}},
    "curiobot/PioneerFullRandom-v0": {"scenario": "full", "randomised": {}},
}
"""the Gymnasium ids and the arguments ``curiobot.env.make`` gets for each: ``Pioneer-v0``
takes any scenario (``full`` by default); one id a scenario as the paper has it (the robot
starts where the scenario says, so a seed changes only the sensor noise, when set; in
reach_goal driving straight ahead reaches the object); and the randomised ``...Random-v0``
ids, where the seed moves the start, the heading and the object (``curiobot.env.RANDOMISED``),
so that no fixed sequence of commands solves them."""


def _register(gym) -> None:  # noqa: ANN001 (gymnasium, not imported here)
    for env_id, kwargs in GYM_IDS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="curiobot.env:make", kwargs=kwargs)


if "gymnasium" in _sys.modules and hasattr(_sys.modules["gymnasium"], "registry"):
    _register(_sys.modules["gymnasium"])
