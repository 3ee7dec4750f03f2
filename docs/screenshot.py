"""Screenshot a web page with headless Chromium, once it has really loaded.

    python docs/screenshot.py URL OUT.png [--settle SECONDS] [--timeout SECONDS]

Chromium's own ``--screenshot`` fires at a virtual time that races ahead while the Rerun
viewer's WASM compiles in the background, so it often catches the loading screen. This
drives Chromium over the DevTools protocol on a pipe (``--remote-debugging-pipe``: no
port, nothing on the network), waits until the page no longer says it is loading, lets
it settle, then captures. Stdlib only.
"""

from __future__ import annotations

import argparse
import base64
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

LOADING = ("Loading", "Fetching", "Initializing")


class Chromium:
    def __init__(self, width: int, height: int) -> None:
        binary = shutil.which("chromium") or shutil.which("chromium-browser")
        if binary is None:
            sys.exit("screenshot: error: no chromium on PATH (Debian: apt-get install chromium)")
        self.profile = tempfile.mkdtemp(prefix="curiobot-chromium-")
        to_browser, self._commands = os.pipe()
        self._answers, from_browser = os.pipe()

        def fds() -> None:  # the protocol's pipes are fd 3 (commands in) and fd 4 (answers out)
            a, b = os.dup(to_browser), os.dup(from_browser)
            os.dup2(a, 3)
            os.dup2(b, 4)

        flags = [
            "--headless=new",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-gpu-sandbox",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            f"--user-data-dir={self.profile}",
            f"--window-size={width},{height}",
            "--remote-debugging-pipe",
            "about:blank",
        ]
        log = open(os.path.join(self.profile, "chromium.log"), "w")  # noqa: SIM115 (lives with the browser)
        self.proc = subprocess.Popen(
            # close_fds=False: fd 3 and 4 are made in preexec_fn, after which the default would close
            # them; every other descriptor here is close-on-exec anyway (PEP 446)
            [binary, *flags],
            preexec_fn=fds,
            close_fds=False,
            stdout=log,
            stderr=log,
        )
        os.close(to_browser)
        os.close(from_browser)
        self._next_id = 0
        self._buffer = b""
        self.session: str | None = None

    def call(self, method: str, **params: object) -> dict:
        self._next_id += 1
        message: dict[str, object] = {"id": self._next_id, "method": method, "params": params}
        if self.session is not None:
            message["sessionId"] = self.session
        os.write(self._commands, json.dumps(message).encode() + b"\0")
        while True:
            answer = self._read()
            if answer.get("id") == self._next_id:
                if "error" in answer:
                    raise RuntimeError(f"{method}: {answer['error']}")
                return dict(answer.get("result", {}))

    def _read(self) -> dict:
        while b"\0" not in self._buffer:
            chunk = os.read(self._answers, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium closed the protocol pipe")
            self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return dict(json.loads(raw))

    def attach_to_page(self) -> None:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            pages = [t for t in self.call("Target.getTargets")["targetInfos"] if t["type"] == "page"]
            if pages:
                self.session = self.call("Target.attachToTarget", targetId=pages[0]["targetId"], flatten=True)[
                    "sessionId"
                ]
                return
            time.sleep(0.2)
        raise RuntimeError("chromium opened no page")

    def text(self) -> str:
        result = self.call("Runtime.evaluate", expression="document.body ? document.body.innerText : ''")
        return str(result.get("result", {}).get("value", ""))

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        shutil.rmtree(self.profile, ignore_errors=True)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("url")
    p.add_argument("out")
    p.add_argument("--settle", type=float, default=15.0, help="seconds to wait after loading ended")
    p.add_argument("--timeout", type=float, default=180.0, help="give up after this many seconds")
    p.add_argument("--size", default="1600x1000", help="window size WIDTHxHEIGHT")
    args = p.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    browser = Chromium(width, height)
    try:
        browser.attach_to_page()
        browser.call("Page.enable")
        browser.call("Page.navigate", url=args.url)
        start = time.monotonic()
        while any(word in browser.text() for word in LOADING) or time.monotonic() - start < 3:
            if time.monotonic() - start > args.timeout:
                sys.exit(f"screenshot: error: the page still says it is loading after {args.timeout:.0f} s")
            time.sleep(1.0)
        print(f"screenshot: loaded after {time.monotonic() - start:.0f} s; settling {args.settle:.0f} s")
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
