"""Shared test helpers: small literal worlds, free ports, the CLI as a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from curiobot.commands.ports import free_port as free_port
from curiobot.services.world.core import WorldCore
from curiobot.shared.config import Scenario, WorldConfig
from curiobot.shared.worlds import arena_from_dict

ROOT = Path(__file__).resolve().parent.parent
CURIOBOT = [sys.executable, "-m", "curiobot"]
# the sets the tests start point runs/current here, not at the checkout's own runs/
os.environ.setdefault("CURIOBOT_RUNS", tempfile.mkdtemp(prefix="curiobot-test-runs-"))


def world_with(
    walls=(),
    obstacles=(),
    robot=(0.0, 0.0, 0.0),
    goal=(50.0, 50.0),
    cfg: WorldConfig | None = None,
    goal_radius=0.04,
    **scenario,
) -> WorldCore:
    """A world of literal geometry: walls as (x1, y1, x2, y2) centre lines 0.1 m thick."""
    data = {
        "name": "test",
        "wall_thickness": 0.1,
        "walls": [{"from": [w[0], w[1]], "to": [w[2], w[3]]} for w in walls],
        "obstacles": [dict(o) for o in obstacles],
        "goal": {"radius": goal_radius, "height": 0.2, "colour": "red", "fiducial_id": 1},
    }
    scen = Scenario(name="test", robot=robot, goal=goal, **scenario)
    return WorldCore(cfg or WorldConfig(), scen, 0, arena=arena_from_dict(data))


def run_cli(*args: str, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.run([*CURIOBOT, *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env, **kw)


@pytest.fixture
def port() -> int:
    return free_port()


def start_router(endpoint: str) -> subprocess.Popen:
    """A router process listening on ``endpoint`` (stop it with terminate())."""
    return subprocess.Popen(
        [*CURIOBOT, "service", "router", "--listen", endpoint],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def client_bus(endpoint: str, wait: float = 15.0):
    """A client ZenohBus on ``endpoint``, retrying while the router process starts."""
    import time

    from curiobot.shared.bus import ZenohBus
    from curiobot.shared.keys import Keys
    from curiobot.shared.session import zenoh_config

    deadline = time.monotonic() + wait
    while True:
        try:
            return ZenohBus(Keys(), zenoh_config(connect=[endpoint]))
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)
