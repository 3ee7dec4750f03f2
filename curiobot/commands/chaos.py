"""``curiobot chaos``: seeded random faults over a lock-step set, which must end as ``curiobot run``.

A secured lock-step set (``curiobot up --mode lockstep --tutor auto``, the interactive condition
with the scripted tutor: every service in the loop) runs ``--steps`` steps while faults drawn
from ``--seed`` strike it at random steps:

- ``kill``: kill -9 of one process of the set (a service or the router);
- ``burst``: kill -9 of two or three at once;
- ``stop``: SIGSTOP of one for 0.3-1.5 s, then SIGCONT;
- ``flood``: 1,000 malformed messages on one of the loop's keys, sent as the key's own user
  (a service whose login leaked);
- ``forge``: one well-formed lie of ``FORGERIES`` (a stop at step 0, a far-future step sent
  over and over, a split on a dimension that does not exist, ...), sent as its key's own user.

Then the run must end exactly as the in-process run with the same seed: the world's final
step and pose (6 decimals), the collisions and tutor rewards of its recording, every step
recorded once, and a recording ``rerun rrd verify`` accepts. What each fault cost is printed
(seconds until the world was 5 steps on), and a failing run prints the command that replays
it: the schedule is drawn from the seed alone (the steps a fault strikes at, not the instants,
so the set's own speed may make a replay differ in timing, never in the schedule).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from curiobot.commands.flags import count_int, deploy_arg, positive_int, seed_int
from curiobot.commands.ports import free_port
from curiobot.commands.supervisor import Supervisor
from curiobot.registry import SPECS, composition, named_in
from curiobot.runner import run
from curiobot.services.recorder import entities as E
from curiobot.services.recorder.reader import load, summarise
from curiobot.services.world.snapshot import Checkpoint
from curiobot.shared import messages as m
from curiobot.shared.bus import ZenohBus, open_zenoh_bus
from curiobot.shared.keys import SUFFIX_OF
from curiobot.shared.layout import SENSOR_DIM, SM_DIM
from curiobot.shared.loading import load_run_config

KINDS = ("kill", "burst", "stop", "flood", "forge")
WEIGHTS = (0.3, 0.15, 0.15, 0.1, 0.3)
"""how often each kind of fault is drawn."""
TARGETS = (*(s.name for s in SPECS if s.needs_bus), *(s.name for s in SPECS if not s.needs_bus))
"""the processes a fault may strike: every service of the set (the interactive condition with
the scripted tutor has them all), then the router."""
FLOODED = (m.Raw, m.Percept, m.Learning, m.Rewards, m.Motor, m.TutorSeen)
"""the keys a flood may hit."""
FLOOD = 1000
"""malformed messages in one flood."""
RECOVERED = 5
"""steps the world must go on past a fault's step for the fault to count as recovered."""
FAR = 10**6


def forgeries(now: int) -> list[object]:
    """Well-formed messages with absurd or stale values, as of step ``now``: each once broke a
    running set (issues 13 and 33); now each is refused by the codec's ranges or a step window."""
    s = (0.5,) * SENSOR_DIM
    split = m.Split(parent=0, dim=10**6, value=0.5, low=1, high=2)
    region = m.RegionInfo(0, (0.0,) * SM_DIM, (1.0,) * SM_DIM, bin_mean_error=(0.1,), bin_lp=(0.0,))
    far_raw = m.Raw(now + 20_000, 0.0, (5.0,) * 16, (False,) * 3, (False,) * 2, pose=(0.0,) * 3, goal=(0.0,) * 2)
    return [
        m.Raw(t=now + FAR, sim_time=0.0, pose=(0.0, 0.0, 0.0), goal=(0.0, 0.0)),
        m.Percept(t=now + FAR, s=s),
        m.Percept(t=now + FAR, s=s, goal_reached=True),
        m.Percept(t=3, s=s, goal_reached=True),  # an old step: stale for every consumer
        m.Motor(t=now + FAR, translational=0.3, rotational=0.5),
        m.Motor(t=2**62, translational=0.3, rotational=0.5),
        m.Learning(t=now + 1, region=0, error=0.1, mean_error=0.1, lp=0.0, region_count=3, split=split),
        m.Learning(t=now + FAR, region=10**9, error=0.1, mean_error=0.1, lp=0.0, region_count=1),
        m.RegionTable(t=now, sm_dim=SM_DIM, regions=()),
        m.RegionTable(t=now + FAR, sm_dim=SM_DIM, regions=(region,)),
        m.Rewards(t=10**12, region=0, terms=(m.RewardTerm(0, "grip", 1.0),)),
        m.Rewards(t=now + FAR, region=0, terms=(m.RewardTerm(0, "grip", 1.0),)),
        m.Raw(t=2**40, sim_time=0.0, pose=(0.0, 0.0, 0.0), goal=(0.0, 0.0)),
        m.Raw(t=-(2**63), sim_time=0.0, pose=(0.0, 0.0, 0.0), goal=(0.0, 0.0)),
        m.TutorReward(t=now, value=1.0, about=10**12),
        m.Control(t=-(2**63), command="pause"),
        # steps long handled: a stop, and learning and rewards naming today's regions
        m.Control(t=0, command="stop"),
        # a stop at today's step for another run (a stale one from an earlier run on the port)
        m.Control(t=now, command="stop", run="0" * 16),
        m.Learning(t=3, region=0, error=5.0, mean_error=5.0, lp=9.0, region_count=1),
        m.Rewards(t=3, region=0, terms=(m.RewardTerm(0, "grip", 9.0),)),
        # the same far-future step over and over is no stream for a window to follow
        *[m.Percept(t=now + 20_000, s=s, goal_reached=True)] * 12,
        *[far_raw] * 12,
    ]


def owner(cls: type) -> str:
    """The user that may put ``cls`` in a secured set (a person, for tutor rewards)."""
    if cls is m.TutorReward:
        return m.PERSON_USER
    return next(s.name for s in SPECS if SUFFIX_OF[cls] in s.publishes)


@dataclass(frozen=True)
class Fault:
    """One fault of a schedule."""

    step: int
    """the world's step it strikes at."""
    kind: str
    """one of ``KINDS``."""
    targets: tuple[str, ...] = ()
    """the processes it strikes (kill, burst, stop)."""
    seconds: float = 0.0
    """how long a stop lasts."""
    key: str = ""
    """the key a flood hits."""
    forgery: int = -1
    """which of ``forgeries`` a forge sends."""

    def describe(self) -> str:
        if self.kind in ("kill", "burst"):
            return f"kill -9 {' '.join(self.targets)}"
        if self.kind == "stop":
            return f"SIGSTOP {self.targets[0]} for {self.seconds:.1f} s"
        if self.kind == "flood":
            return f"{FLOOD} malformed messages on {self.key}"
        return f"forged {type(forgeries(0)[self.forgery]).__name__} #{self.forgery}"


def schedule(seed: int, faults: int, steps: int) -> list[Fault]:
    """``faults`` faults at steps drawn in [5 %, 90 %] of a run of ``steps``, from ``seed`` alone."""
    rng = np.random.default_rng([seed, 0xC4A05])
    at = sorted(int(t) for t in rng.integers(max(steps // 20, 1), max(steps * 9 // 10, 2), size=faults))
    out = []
    # a reward is a person's to send (the hub answers it; the recording keeps it): no forgery
    lies = [i for i, msg in enumerate(forgeries(0)) if not isinstance(msg, m.TutorReward)]
    for step in at:
        kind = str(rng.choice(KINDS, p=WEIGHTS))
        if kind == "kill":
            out.append(Fault(step, kind, (str(rng.choice(TARGETS)),)))
        elif kind == "burst":
            size = int(rng.integers(2, 4))
            out.append(Fault(step, kind, tuple(str(t) for t in rng.choice(TARGETS, size=size, replace=False))))
        elif kind == "stop":
            out.append(Fault(step, kind, (str(rng.choice(TARGETS)),), seconds=round(float(rng.uniform(0.3, 1.5)), 2)))
        elif kind == "flood":
            out.append(Fault(step, kind, key=SUFFIX_OF[FLOODED[int(rng.integers(len(FLOODED)))]]))
        else:
            out.append(Fault(step, kind, forgery=lies[int(rng.integers(len(lies)))]))
    return out


@dataclass
class Outcome:
    """What a chaos run did, and whether it ended as the in-process run."""

    seed: int
    steps: int
    faults: list[Fault]
    recovery: dict[int, float] = field(default_factory=dict)
    """fault index -> seconds until the world was ``RECOVERED`` steps past its step."""
    skipped: list[str] = field(default_factory=list)
    """faults that found their process not running (already restarting)."""
    mismatches: list[str] = field(default_factory=list)
    """how the run differs from the in-process run (empty: it ended exactly as it)."""
    seconds: float = 0.0
    steps_run: int = 0
    """the steps the run takes (the in-process run's: it may end at the goal before ``steps``)."""

    @property
    def ok(self) -> bool:
        return not self.mismatches

    def figures(self) -> dict[str, Any]:
        rec = list(self.recovery.values())
        by_kind: dict[str, list[float]] = {}
        for i, s in self.recovery.items():
            by_kind.setdefault(self.faults[i].kind, []).append(s)
        return {
            "seed": self.seed,
            "steps": self.steps,
            "steps_run": self.steps_run,
            "faults": len(self.faults),
            "by_kind": dict(Counter(f.kind for f in self.faults)),
            "killed": sum(len(f.targets) for f in self.faults if f.kind in ("kill", "burst")),
            "skipped": len(self.skipped),
            "recovery_s_median": round(statistics.median(rec), 2) if rec else None,
            "recovery_s_max": round(max(rec), 2) if rec else None,
            "recovery_s_median_by_kind": {k: round(statistics.median(v), 2) for k, v in sorted(by_kind.items())},
            "wall_seconds": round(self.seconds, 1),
            "ended_as_in_process": self.ok,
            "mismatches": self.mismatches,
        }


class Chaos:
    """One chaos run: the set, its faults, the comparison."""

    def __init__(
        self,
        seed: int,
        faults: int,
        steps: int,
        run_dir: Path,
        port: int,
        scenario: str = "full",
        out=print,  # noqa: ANN001
        compose: str | None = None,
    ) -> None:
        """``compose``: the set's ``up --compose`` (a fault on a service then strikes the process
        it shares with its group)."""
        self.seed, self.steps, self.run_dir, self.port, self.out = seed, steps, run_dir, port, out
        self.compose = compose
        cfg = load_run_config(scenario=scenario, condition="interactive", seed=seed)
        self.inproc = run(cfg, steps).summary()
        """the reference: the in-process run with the same seed (it may end at the goal before
        ``steps``: the faults are drawn over the steps it runs)."""
        ran = int(self.inproc["steps"])
        self.outcome = Outcome(seed, steps, schedule(seed, faults, ran), steps_run=ran)
        self.world = Checkpoint(run_dir / "world.json")
        self.args = ("--steps", str(steps), "--seed", str(seed), "--scenario", scenario, "--condition", "interactive")
        self._timers: list[threading.Timer] = []
        self._buses: dict[str, ZenohBus] = {}

    def step(self) -> int:
        snap = self.world.load()
        return int(snap["t"]) if snap else -1

    def go(self) -> Outcome:
        start = time.monotonic()
        log = open(self.run_dir.parent / f"{self.run_dir.name}-up.out", "w")
        command = [sys.executable, "-m", "curiobot", "up", "--mode", "lockstep", "--tutor", "auto", *self.args]
        command += ["--run-dir", str(self.run_dir), "--port", str(self.port), "--progress-every", "60"]
        command += ["--compose", self.compose] if self.compose else []
        up = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        try:
            self._strike_all(up)
            for timer in self._timers:
                timer.join()
            try:
                rc = up.wait(timeout=300)
            except subprocess.TimeoutExpired:
                os.killpg(up.pid, signal.SIGKILL)
                rc = up.wait()
                self.outcome.mismatches.append(
                    f"the set did not end within 300 s after the last fault (at step {self.step()})"
                )
            if rc != 0 and not self.outcome.mismatches:
                self.outcome.mismatches.append(f"curiobot up exited {rc}")
        finally:
            for bus in self._buses.values():
                bus.close()
            if up.poll() is None:
                os.killpg(up.pid, signal.SIGKILL)
                up.wait()
            log.close()
        if not self.outcome.mismatches:
            self._compare()
        self.outcome.seconds = time.monotonic() - start
        return self.outcome

    def _strike_all(self, up: subprocess.Popen) -> None:
        pending: dict[int, int] = {}  # fault index -> its step, until recovered
        struck_at: dict[int, float] = {}
        faults = self.outcome.faults
        i, stalled_since, last = 0, time.monotonic(), -1
        while i < len(faults) or pending:
            now_t, now = self.step(), time.monotonic()
            for j in [j for j, s in pending.items() if now_t >= s + RECOVERED]:
                self.outcome.recovery[j] = now - struck_at[j]
                del pending[j]
            if now_t != last:
                last, stalled_since = now_t, now
            if up.poll() is not None:
                if i < len(faults):
                    self.outcome.mismatches.append(f"the set ended at step {now_t}, before fault {i + 1}")
                return
            if now - stalled_since > 120:
                self.outcome.mismatches.append(f"the set stalled at step {now_t} for 120 s")
                return
            if i < len(faults) and now_t >= faults[i].step and (self.run_dir / "credentials").exists():
                fault = faults[i]
                self._strike(fault)
                self.out(f"  step {now_t:>5}  {fault.describe()}", flush=True)
                pending[i], struck_at[i] = now_t, time.monotonic()
                i += 1
                continue
            time.sleep(0.02)

    def _pid(self, name: str) -> int:
        """The pid of the process ``name`` runs in (its own, or its composed group's), 0 if
        it is not running."""
        try:
            link = Supervisor(self.run_dir)
            program = next((p for p in link.processes() or {} if name in named_in(p)), name)
            info = link.call("getProcessInfo", program)
        except Exception:  # supervisord busy or restarting it: the fault finds nothing to strike
            return 0
        return int(info["pid"]) if info.get("statename") == "RUNNING" else 0

    def _strike(self, fault: Fault) -> None:
        if fault.kind in ("kill", "burst", "stop"):
            struck: set[int] = set()
            for name in fault.targets:
                pid = self._pid(name)
                if pid and pid in struck:  # composed with a target struck already: the same process
                    continue
                struck.add(pid)
                if not pid:
                    self.outcome.skipped.append(f"{fault.describe()}: {name} was not running")
                    continue
                try:
                    os.kill(pid, signal.SIGSTOP if fault.kind == "stop" else signal.SIGKILL)
                except ProcessLookupError:
                    self.outcome.skipped.append(f"{fault.describe()}: {name} had gone")
                    continue
                if fault.kind == "stop":
                    timer = threading.Timer(fault.seconds, _resume, (pid,))
                    timer.start()
                    self._timers.append(timer)
            return
        if fault.kind == "flood":
            cls = next(c for c in FLOODED if SUFFIX_OF[c] == fault.key)
            bus = self._bus(owner(cls))
            for n in range(FLOOD):
                bus.publish_raw(cls, b"\x00chaos" + n.to_bytes(4, "big"))
            return
        msg = forgeries(max(self.step(), 0))[fault.forgery]
        self._bus(owner(type(msg))).publish(msg)

    def _bus(self, user: str) -> ZenohBus:
        """A session as ``user``, with the set's own credentials (kept for the run)."""
        if user not in self._buses:
            endpoint = f"tcp/127.0.0.1:{self.port}"
            self._buses[user] = open_zenoh_bus(
                "p2dx", connect=[endpoint], wait=20, secure=self.run_dir / "credentials", user=user
            )
        return self._buses[user]

    def _compare(self) -> None:
        inproc = self.inproc
        world = json.loads((self.run_dir / "world.json").read_text())
        miss = self.outcome.mismatches
        if world["t"] != inproc["steps"]:
            miss.append(f"the world ended at step {world['t']}, the in-process run at {inproc['steps']}")
        pose = [round(v, 6) for v in world["pose"]]
        if pose != inproc["final_pose"]:
            miss.append(f"final pose {pose} against {inproc['final_pose']}")
        rrd = self.run_dir / "recording.rrd"
        verify = subprocess.run([_rerun(), "rrd", "verify", str(rrd)], capture_output=True, text=True)
        if verify.returncode != 0:
            miss.append(f"rerun rrd verify: {verify.stderr.strip()[-300:]}")
            return
        rec = load(rrd)
        steps = sorted(t for t, _ in rec.points[E.ROBOT])
        if steps != list(range(inproc["steps"] + 1)):
            doubled = sorted(t for t, n in Counter(steps).items() if n > 1)[:5]
            lost = sorted(set(range(inproc["steps"] + 1)) - set(steps))[:5]
            miss.append(f"the recording holds {len(steps)} steps (doubled {doubled}, lost {lost})")
        said = summarise(rec)
        for theirs, ours in (("collisions", "collisions"), ("tutor_rewards_sent", "tutor_rewards")):
            if said[theirs] != inproc[ours]:
                miss.append(f"recorded {theirs} {said[theirs]} against {inproc[ours]}")


def _resume(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGCONT)
    except ProcessLookupError:  # killed meanwhile by another fault
        pass


def _rerun() -> str:
    return str(Path(sys.executable).parent / "rerun")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("chaos", help="seeded random faults over a lock-step set; it must end as `curiobot run`")
    p.add_argument("--seed", type=seed_int, default=0, help="the run's seed and the faults' (default 0)")
    p.add_argument("--faults", type=count_int, default=20, help="how many faults (default 20)")
    p.add_argument("--steps", type=positive_int, default=3000, help="steps of the run (default 3000)")
    p.add_argument(
        "--scenario",
        type=deploy_arg("scenarios"),
        default="full",
        metavar="NAME|FILE",
        help="the scenario (default full, which ends at the goal; gripping runs every step)",
    )
    p.add_argument(
        "--run-dir", default=None, help="keep the set's run directory here (default: a temporary one, kept on failure)"
    )
    p.add_argument(
        "--compose",
        default=None,
        metavar="GROUPS",
        help="strike a composed set (`up --compose`: groups such as world+fusion,motivation+rewards+action, or "
        "host); a fault on a service strikes the process of its group",
    )
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    p.set_defaults(func=cmd_chaos)


def cmd_chaos(args: argparse.Namespace) -> int:
    if args.compose:
        composition(args.compose)  # a group that cannot be: one line, before anything starts
    kept = args.run_dir is not None
    parent = Path(args.run_dir).resolve().parent if kept else Path(tempfile.mkdtemp(prefix="curiobot-chaos-"))
    run_dir = Path(args.run_dir).resolve() if kept else parent / "run"
    parent.mkdir(parents=True, exist_ok=True)
    out = (lambda *a, **k: None) if args.json else print
    out(f"curiobot chaos: seed {args.seed}, {args.faults} faults over {args.steps} lock-step steps ({run_dir})")
    outcome = Chaos(
        args.seed, args.faults, args.steps, run_dir, free_port(), args.scenario, out=out, compose=args.compose
    ).go()
    figures = {"scenario": args.scenario, **outcome.figures()}
    replay = f"curiobot chaos --seed {args.seed} --faults {args.faults} --steps {args.steps} --scenario {args.scenario}"
    replay += f" --compose {args.compose}" if args.compose else ""
    if args.json:
        print(json.dumps({**figures, "replay": replay}))
    else:
        for key, value in figures.items():
            if key != "mismatches":
                print(f"  {key:<27}  {value}")
        for skipped in outcome.skipped:
            print(f"  skipped: {skipped}")
        if outcome.ok:
            print("curiobot chaos: the run ended as `curiobot run` with the same seed")
    if not outcome.ok:
        for miss in outcome.mismatches:
            print(f"curiobot chaos: FAILED: {miss}", file=sys.stderr)
        print(f"curiobot chaos: the set's files are in {parent}; replay: {replay}", file=sys.stderr)
        return 1
    if not kept:
        shutil.rmtree(parent, ignore_errors=True)
    return 0
