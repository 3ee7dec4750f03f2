"""Screenshot a web page with headless Chromium, once it has really loaded.

    python docs/screenshot.py URL OUT.png [--settle SECONDS] [--timeout SECONDS]

Waits until the page no longer says it is loading, lets it settle, then captures
(``curiobot.commands.browser.Chromium``: DevTools on a pipe, nothing on the network).
"""

from __future__ import annotations

import argparse
import base64
import sys
import time

from curiobot.commands.browser import Chromium, NoBrowser


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("url")
    p.add_argument("out")
    p.add_argument("--settle", type=float, default=15.0, help="seconds to wait after loading ended")
    p.add_argument("--timeout", type=float, default=180.0, help="give up after this many seconds")
    p.add_argument("--size", default="1600x1000", help="window size WIDTHxHEIGHT")
    args = p.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    try:
        browser = Chromium(width, height)
    except NoBrowser as exc:
        sys.exit(f"screenshot: error: {exc}")
    try:
        browser.attach_to_page()
        browser.call("Page.enable")
        browser.call("Page.navigate", url=args.url)
        try:
            loaded = browser.wait_loaded(args.timeout)
        except TimeoutError as exc:
            sys.exit(f"screenshot: error: {exc}")
        print(f"screenshot: loaded after {loaded:.0f} s; settling {args.settle:.0f} s")
        time.sleep(args.settle)
        png = base64.b64decode(browser.call("Page.captureScreenshot", format="png")["data"])
    finally:
        browser.close()
    with open(args.out, "wb") as f:
        f.write(png)
    print(f"screenshot: {args.out} ({len(png)} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
