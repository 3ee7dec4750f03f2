"""A process inside a network namespace for tests/test_netns.py (the test's own process is
outside every namespace it makes, so it asks this one to look or to publish):

    python -m tests.netns_probe listen ENDPOINT SECURE_DIR SECONDS   # JSON: the tutor rewards seen
    python -m tests.netns_probe put ENDPOINT SECURE_DIR USER          # tutor rewards as USER
"""

from __future__ import annotations

import json
import sys
import time

from curiobot.shared import messages as m
from curiobot.shared.bus import open_zenoh_bus


def main() -> int:
    action, endpoint, secure, arg = sys.argv[1:5]
    if action == "listen":
        bus = open_zenoh_bus("p2dx", connect=[endpoint], wait=20, secure=secure, user="observer")
        seen: list[list[object]] = []
        bus.subscribe(m.TutorReward, lambda r: seen.append([r.sender, r.id]))
        print("listening", flush=True)
        end = time.monotonic() + float(arg)
        while time.monotonic() < end:
            bus.process(0.05)
        bus.close()
        print(json.dumps(seen), flush=True)
        return 0
    bus = open_zenoh_bus("p2dx", connect=[endpoint], wait=20, secure=secure, user=arg)
    time.sleep(0.5)
    for i in range(5):
        bus.publish(m.TutorReward(t=1, value=1.0, sender=arg, id=100 + i))
        time.sleep(0.05)
    time.sleep(0.5)
    bus.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
