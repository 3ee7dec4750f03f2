"""Headless Chromium over the DevTools protocol on a pipe, and what Rerun's web viewer says.

``Chromium`` drives a headless browser through ``--remote-debugging-pipe`` (no port, nothing
on the network): Chromium's own ``--screenshot`` fires at a virtual time that races ahead
while the Rerun viewer's WASM compiles, so it often catches the loading screen. The viewer
page that ``rerun --serve-web`` serves keeps its ``WebHandle`` as ``window._handle``; its
``viewer_state()`` is the Viewer Control API's encoded ``GetStateResponse``, from which
``step_shown`` reads the ``step`` timeline: the step the viewer shows and the newest it has.
Stdlib only (Debian's ``chromium`` package is the browser).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
import time

LOADING = ("Loading", "Fetching", "Initializing")
"""words the viewer page shows while it loads."""


class NoBrowser(RuntimeError):
    """There is no Chromium to drive."""


class Chromium:
    def __init__(self, width: int, height: int) -> None:
        binary = shutil.which("chromium") or shutil.which("chromium-browser")
        if binary is None:
            raise NoBrowser("no chromium on PATH (Debian: apt-get install chromium)")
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

    def wait_loaded(self, timeout: float) -> float:
        """Seconds until the page no longer says it is loading; TimeoutError after ``timeout``."""
        start = time.monotonic()
        while any(word in self.text() for word in LOADING) or time.monotonic() - start < 3:
            if time.monotonic() - start > timeout:
                raise TimeoutError(f"the page still says it is loading after {timeout:.0f} s")
            time.sleep(1.0)
        return time.monotonic() - start

    def viewer_state(self) -> bytes | None:
        """The Rerun web viewer's encoded ``GetStateResponse``, or None before it has started."""
        expression = "window._handle ? JSON.stringify(Array.from(window._handle.viewer_state())) : ''"
        value = self.call("Runtime.evaluate", expression=expression).get("result", {}).get("value")
        return bytes(json.loads(value)) if value else None


def fields(data: bytes) -> list[tuple[int, int | bytes]]:
    """The fields of one protobuf message, in order: (number, varint or bytes); fixed-width
    fields are skipped. ValueError on bytes that are not a message."""
    out: list[tuple[int, int | bytes]] = []
    i = 0
    while i < len(data):
        key, i = _varint(data, i)
        number, wire = key >> 3, key & 7
        if wire == 0:
            value, i = _varint(data, i)
            out.append((number, value))
        elif wire == 2:
            size, i = _varint(data, i)
            if i + size > len(data):
                raise ValueError("a field runs past the end of the message")
            out.append((number, data[i : i + size]))
            i += size
        elif wire in (1, 5):
            i += 8 if wire == 1 else 4
        else:
            raise ValueError(f"wire type {wire} is not a field")
    return out


def _varint(data: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        if i >= len(data):
            raise ValueError("a varint runs past the end of the message")
        byte = data[i]
        i += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, i


def _named(message: bytes, name: bytes) -> bool:
    """Whether a timeline entry's field 1 is the timeline ``name`` ({1: {1: name}})."""
    return any(n == 1 and isinstance(v, bytes) and (1, name) in fields(v) for n, v in fields(message))


def _sub(message: bytes, number: int) -> list[int | bytes]:
    return [v for n, v in fields(message) if n == number]


def step_shown(state: bytes, timeline: bytes = b"step") -> tuple[int, int] | None:
    """(the step the viewer shows, the newest step it holds) of the timeline, from a
    ``GetStateResponse``; None when it shows no recording with that timeline yet.

    Read as the viewer of rerun 0.41 encodes it: field 3 is the active recording, whose
    repeated field 2 are its timelines ({1: {1: name}, 3: {1: min, 2: max}}) and field 3 the
    time cursor ({1: {1: name}, 3: {1: time}}); a zero is left out of the encoding. Bytes
    that are no such message show no step (None)."""
    try:
        return _step_shown(state, timeline)
    except ValueError:
        return None


def _step_shown(state: bytes, timeline: bytes) -> tuple[int, int] | None:
    for recording in _sub(state, 3):
        if not isinstance(recording, bytes):
            continue
        ranges = [r for r in _sub(recording, 2) if isinstance(r, bytes) and _named(r, timeline)]
        cursors = [c for c in _sub(recording, 3) if isinstance(c, bytes) and _named(c, timeline)]
        if not ranges or not cursors:
            continue
        newest = [int(v) for span in _sub(ranges[0], 3) if isinstance(span, bytes) for v in _sub(span, 2)]
        shown = [int(v) for at in _sub(cursors[0], 3) if isinstance(at, bytes) for v in _sub(at, 1)]
        return (shown[0] if shown else 0), (newest[0] if newest else 0)
    return None
