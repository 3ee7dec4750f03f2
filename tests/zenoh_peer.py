"""A second process for the bus tests: publishes every example message over zenoh.

    python -m tests.zenoh_peer tcp/127.0.0.1:PORT [ROBOT]

It connects to the endpoint, waits until the test's subscriber is there (a liveliness
token ``alive/test``), publishes each example, and exits.
"""

from __future__ import annotations

import sys
import time

from curiobot.shared.bus import ZenohBus
from curiobot.shared.keys import Keys
from curiobot.shared.session import zenoh_config
from tests.examples import EXAMPLES


def main() -> int:
    endpoint = sys.argv[1]
    keys = Keys(sys.argv[2] if len(sys.argv) > 2 else "p2dx")
    with ZenohBus(keys, zenoh_config(mode="peer", connect=[endpoint], listen=[])) as bus:
        deadline = time.monotonic() + 20
        while "test" not in bus.alive(timeout=0.5):
            if time.monotonic() > deadline:
                return 1
        time.sleep(0.2)  # let subscriptions propagate after the token
        for msg in EXAMPLES:
            bus.publish(msg)
        time.sleep(0.5)
    return 0


if __name__ == "__main__":
    sys.exit(main())
