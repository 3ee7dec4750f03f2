"""The relays of ``curiobot bench zenoh``'s rings, each a process of its own.

    python -m curiobot.benchmarks.relays router ENDPOINT
    python -m curiobot.benchmarks.relays relay ENDPOINT I N [--laps L] [--messages] [--peers P,P,...]

``router`` opens a router session listening on ENDPOINT, prints ``ready`` and waits to be
killed; ``relay`` is one relay of a ring of N (``relay``'s docstring).
"""

from __future__ import annotations

import argparse
import queue
import sys
import time
from typing import TYPE_CHECKING, Any

from curiobot.shared import codec
from curiobot.shared import messages as m
from curiobot.shared.config import DEPLOY
from curiobot.shared.layout import SENSOR_DIM
from curiobot.shared.lazy import lazy_import
from curiobot.shared.session import zenoh_config

if TYPE_CHECKING:
    import zenoh
else:
    zenoh = lazy_import("zenoh")  # the process set's (curiobot[set])

RING_KEY = "bench/ring"


def relay(endpoint: str, i: int, n: int, laps: int = 0, messages: bool = False, peers: tuple[int, ...] = ()) -> None:
    """One process of ``relay_ring``: receive ``bench/ring/<i>`` as a service
    receives (zenoh callback, queue, main thread) and publish it on ``bench/ring/<i+1>``. The
    last relay also takes every key of the ring, as the recorder takes every message of a
    step. Relay 0 (``laps`` > 0) sends the first message, times ``laps`` laps after a tenth
    as many to warm up (printing ``timing`` as the timed laps begin) and prints laps/s, then
    waits for a line on its standard input before it stops the ring; the others print how many messages they passed on
    (the last, also how many it took on every key). ``messages``: the message is a Percept, which every
    relay decodes (with the codec's checks) and encodes again, and the last decodes all it
    takes on zenoh's thread, as the recorder does. ``peers``: every relay's port; the relays
    are zenoh peers, each listening on its own and connecting to all the others (no router)."""
    if peers:
        others = [f"tcp/127.0.0.1:{port}" for j, port in enumerate(peers) if j != i]
        conf = zenoh_config(mode="peer", listen=[f"tcp/127.0.0.1:{peers[i]}"], connect=others)
    else:
        conf = zenoh_config(connect=[endpoint])
    session = zenoh.open(conf)
    inbox: queue.SimpleQueue = queue.SimpleQueue()  # as a service's inbox (shared/inbox.py)
    session.declare_subscriber(f"{RING_KEY}/{i}", lambda s: inbox.put(s.payload.to_bytes()))
    if i == n - 1:
        seen: queue.SimpleQueue = queue.SimpleQueue()

        def take(sample: Any) -> None:
            payload = sample.payload.to_bytes()
            if payload != b"stop":
                seen.put(codec.decode(m.Percept, payload) if messages else payload)

        session.declare_subscriber(f"{RING_KEY}/*", take)
    out = session.declare_publisher(f"{RING_KEY}/{(i + 1) % n}", congestion_control=zenoh.CongestionControl.BLOCK)
    print("ready", flush=True)
    if laps:
        warm = max(1, laps // 10)

        def lap(n: int, timeout: float) -> None:
            """Send message n round and wait for it (a stray from the start-up is passed over)."""
            if messages:
                out.put(codec.encode(m.Percept(t=n, s=(0.5,) * SENSOR_DIM, fiducial_x=0.25)))
                while codec.decode(m.Percept, inbox.get(timeout=timeout)).t != n:
                    pass
                return
            payload = n.to_bytes(8, "big") + b"x" * 192
            out.put(payload)
            while inbox.get(timeout=timeout) != payload:
                pass

        for attempt in range(100):  # until the ring is complete (declarations travel asynchronously)
            try:
                lap(attempt, timeout=0.5)
                break
            except queue.Empty:
                continue
        else:
            raise SystemExit("the ring did not close within 50 s")
        for k in range(100, 100 + warm + laps):
            if k == 100 + warm:
                print("timing", flush=True)  # the bench reads every relay's CPU now, and again at the end
                start = time.perf_counter()
            lap(k, timeout=5)
        print(f"laps_per_second {laps / (time.perf_counter() - start)}", flush=True)
        sys.stdin.readline()  # the bench has read the CPU figures: the ring may stop
        out.put(b"stop")
    else:
        forwarded = 0
        while (payload := inbox.get()) != b"stop":
            out.put(codec.encode(codec.decode(m.Percept, payload)) if messages else payload)
            forwarded += 1
        if i < n - 1:
            out.put(payload)
            print(f"forwarded {forwarded}", flush=True)
        else:
            print(f"forwarded {forwarded} seen {seen.qsize()}", flush=True)
    session.close()


def router(endpoint: str) -> None:
    """A router listening on ``endpoint`` until the process is killed."""
    session = zenoh.open(zenoh_config(DEPLOY / "zenoh" / "router.json5", listen=[endpoint]))
    print("ready", flush=True)
    try:
        time.sleep(3600)
    finally:
        session.close()


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m curiobot.benchmarks.relays", description=__doc__)
    sub = parser.add_subparsers(dest="what", required=True)
    p = sub.add_parser("router", help="a router for a ring")
    p.add_argument("endpoint")
    p = sub.add_parser("relay", help="one relay of a ring")
    p.add_argument("endpoint")
    p.add_argument("i", type=int, help="this relay's place in the ring")
    p.add_argument("n", type=int, help="relays in the ring")
    p.add_argument("--laps", type=int, default=0, help="relay 0: laps to time (the others: 0)")
    p.add_argument("--messages", action="store_true", help="pass a Percept, decoded and encoded again")
    p.add_argument("--peers", default="", help="every relay's port, comma-separated: peers, no router")
    args = parser.parse_args(argv)
    if args.what == "router":
        router(args.endpoint)
    else:
        peers = tuple(int(x) for x in args.peers.split(",")) if args.peers else ()
        relay(args.endpoint, args.i, args.n, args.laps, args.messages, peers)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
