"""Benchmarks of a tutor's session: ``bench liveview`` (how far the live web viewer is behind the
robot, read in the browser) and ``bench demo`` (how soon the ``make up`` demo's robot grips).

``bench liveview``
It starts what ``make up`` starts — a real-time set (gripping, interactive) with the live view
— with no display, so ``up`` serves Rerun's web viewer on 127.0.0.1; opens the printed URL
in headless Chromium (``curiobot.commands.browser``); and, once the viewer has loaded, samples once a
second: the world's step (its checkpoint ``world.json``, saved as it publishes raw(t)) and the
step the viewer shows and the newest it holds (the viewer's own state, ``step_shown``).
The lag is the world's step less the viewer's, in steps and in seconds (a step is the
world's control period). Needs Debian's ``chromium``; the set and the browser stay on loopback.

``bench demo`` runs the demo's configuration (gripping, interactive, the stand-in tutor of
``deploy/overlays/stand-in-tutor.toml`` with no person) in one process for 10 seeds, for
the steps that 5 minutes of real time hold (600 at 2 steps/s), and gives each seed's first
grip. In one process the hub joins each step with the tutor's verdict; in real time the
stand-in's rewards arrive as they come, a step or so later.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request
from pathlib import Path

from curiobot.commands.browser import Chromium, NoBrowser, step_shown
from curiobot.commands.ports import free_port
from curiobot.runner import run
from curiobot.services.world.snapshot import Checkpoint
from curiobot.shared import messages as m
from curiobot.shared.bus import LocalBus
from curiobot.shared.config import DEPLOY, ConfigError
from curiobot.shared.loading import load_run_config


def bench_liveview(args: argparse.Namespace) -> dict:
    """Lag of the live view behind the robot over ``--steps`` real-time steps (default 240: two
    minutes at 2 steps/s), after the viewer has loaded."""
    steps = args.steps or 240
    cfg = load_run_config(None, scenario="gripping")
    period = cfg.world.dt * cfg.world.ticks_per_step
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        up = _start_set(run_dir)
        try:
            url = _viewer_url(run_dir, up)
            try:
                browser = Chromium(1600, 1000)
            except NoBrowser as exc:
                raise ConfigError(f"bench liveview: {exc}") from exc
            try:
                load = _open(browser, url)
                samples = _sample(browser, run_dir, seconds=steps * period)
            finally:
                browser.close()
        finally:
            up.send_signal(signal.SIGINT)
            up.wait(timeout=60)
    if not samples:
        raise ConfigError("bench liveview: the viewer never showed a step of the run")
    lag = [world - shown for world, shown, _ in samples]
    held = [world - newest for world, _, newest in samples]
    return {
        "viewer_load_seconds": round(load, 1),
        "samples": len(samples),
        "world_steps": f"{samples[0][0]}..{samples[-1][0]}",
        "step_period_seconds": period,
        "lag_steps_median": statistics.median(lag),
        "lag_steps_p95": _p95(lag),
        "lag_steps_max": max(lag),
        "lag_seconds_median": round(statistics.median(lag) * period, 2),
        "lag_seconds_p95": round(_p95(lag) * period, 2),
        "lag_seconds_max": round(max(lag) * period, 2),
        "held_lag_steps_max": max(held),
        "share_within_2_seconds": round(sum(1 for d in lag if d * period <= 2.0) / len(lag), 3),
    }


def _p95(values: list[int]) -> float:
    ordered = sorted(values)
    return float(ordered[min(len(ordered) - 1, round(0.95 * (len(ordered) - 1)))])


def _start_set(run_dir: Path) -> subprocess.Popen:
    command = ["up", "--mode", "realtime", "--scenario", "gripping", "--view", "--run-dir", str(run_dir)]
    command += ["--port", str(free_port()), "--progress-every", "60"]
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}  # the web viewer
    return subprocess.Popen(
        [sys.executable, "-m", "curiobot", *command],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT,
        env=env,
        start_new_session=True,
    )


def _viewer_url(run_dir: Path, up: subprocess.Popen, timeout: float = 60) -> str:
    deadline = time.monotonic() + timeout
    while not (run_dir / "view.json").exists():
        if up.poll() is not None or time.monotonic() > deadline:
            raise ConfigError(f"bench liveview: the set did not start its live view (see {run_dir}/logs)")
        time.sleep(0.2)
    url = json.loads((run_dir / "view.json").read_text())["viewer"]
    if not urllib.parse.urlparse(url).hostname == "127.0.0.1":
        raise ConfigError(f"bench liveview: the viewer is not a web page on loopback: {url}")
    return str(url)


def _open(browser: Chromium, url: str) -> float:
    """Load the viewer page; seconds until it shows a step of the run."""
    start = time.monotonic()
    # the viewer's server and the recorder's stream start beside the set: a page opened
    # before both answer shows no recording (the viewer does not try the stream again)
    _await_page(url, timeout=60)
    _await_port(urllib.parse.unquote(urllib.parse.parse_qs(urllib.parse.urlparse(url).query)["url"][0]), 60)
    browser.attach_to_page()
    browser.call("Page.enable")
    browser.call("Page.navigate", url=url)
    browser.wait_loaded(timeout=180)
    opened = time.monotonic()
    while (state := browser.viewer_state()) is None or step_shown(state) is None:
        if time.monotonic() - start > 240:
            raise ConfigError("bench liveview: the viewer showed no step within 240 s")
        if time.monotonic() - opened > 30:  # still nothing: as a person would, load the page again
            browser.call("Page.reload")
            browser.wait_loaded(timeout=180)
            opened = time.monotonic()
        time.sleep(0.5)
    return time.monotonic() - start


def _await_port(stream: str, timeout: float) -> None:
    """Until something listens at the host:port of ``stream`` (rerun+http://HOST:PORT/proxy)."""
    where = urllib.parse.urlparse(stream.replace("rerun+http", "http", 1))
    deadline = time.monotonic() + timeout
    while True:
        try:
            socket.create_connection((where.hostname, where.port), timeout=2).close()
            return
        except OSError as exc:
            if time.monotonic() > deadline:
                raise ConfigError(f"bench liveview: the live stream does not answer at {stream}: {exc}") from exc
            time.sleep(0.5)


def _await_page(url: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url, timeout=5):  # noqa: S310 (our own server on 127.0.0.1)
                return
        except OSError as exc:
            if time.monotonic() > deadline:
                raise ConfigError(f"bench liveview: the web viewer does not answer at {url}: {exc}") from exc
            time.sleep(0.5)


def _sample(browser: Chromium, run_dir: Path, seconds: float) -> list[tuple[int, int, int]]:
    """(world step, step shown, newest step held) once a second for ``seconds``."""
    world = Checkpoint(run_dir / "world.json")
    out = []
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        state, snap = browser.viewer_state(), world.load()
        shown = step_shown(state) if state is not None else None
        if shown is not None and snap is not None:
            out.append((int(snap["t"]), *shown))
        time.sleep(1.0)
    return out


def bench_demo(args: argparse.Namespace) -> dict:
    """First grip of each of seeds 0-9 in the ``make up`` demo's configuration, within the
    steps of 5 minutes of real time (``--steps`` to change them)."""
    overlay = DEPLOY / "overlays" / "stand-in-tutor.toml"
    base = load_run_config([overlay], scenario="gripping", condition="interactive")
    period = base.world.dt * base.world.ticks_per_step
    steps = args.steps or round(300 / period)
    firsts: list[int | None] = []
    for seed in range(10):
        cfg = load_run_config([overlay], scenario="gripping", condition="interactive", seed=seed)
        first: list[int] = []

        def watch(bus: LocalBus, first: list[int] = first) -> None:
            bus.subscribe(m.Percept, lambda p: first.append(p.t) if p.grip and not first else None)

        run(cfg, steps, observers=(watch,))
        firsts.append(first[0] if first else None)
    gripped = sorted(f for f in firsts if f is not None)
    return {
        "steps": steps,
        "seconds_of_real_time": round(steps * period),
        **{f"first_grip_seed_{seed}": first for seed, first in enumerate(firsts)},
        "seeds_that_grip": f"{len(gripped)}/10",
        "first_grip_median_step": statistics.median(gripped) if gripped else None,
        "first_grip_median_seconds": round(statistics.median(gripped) * period) if gripped else None,
    }
