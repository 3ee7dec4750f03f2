"""curiobot, the program: the ``curiobot`` command, the service registry, runs, sets and experiments.

The top floor of three: ``curiobot`` imports the services (``curiobot.services.NAME``), a
service imports only ``curiobot.shared``, and ``curiobot.shared`` imports neither. Every
service passes through this file on its way to ``curiobot.shared``, so it imports nothing
but ``sys``.

Gymnasium 1.x loads no plugin entry points: ``import curiobot.env`` registers
``curiobot/Pioneer-v0``, and so does ``import curiobot`` when gymnasium is imported already
(``import gymnasium, curiobot``), at no cost to a program that does not use gymnasium.
"""

import sys as _sys

if "gymnasium" in _sys.modules and hasattr(_sys.modules["gymnasium"], "registry"):
    _gym = _sys.modules["gymnasium"]
    if "curiobot/Pioneer-v0" not in _gym.registry:
        _gym.register("curiobot/Pioneer-v0", entry_point="curiobot.env:PioneerEnv")
