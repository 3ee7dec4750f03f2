"""The live view: a Rerun viewer on the stream a running set's recorder serves (``up --view``)."""

from __future__ import annotations

import ctypes
import importlib.util
import json
import os
import signal
import subprocess
import sys
import urllib.parse
from pathlib import Path

from curiobot.commands.ports import free_port


def rerun_binary() -> str:
    """The rerun executable itself: the ``rerun`` script on PATH is a Python wrapper that runs
    it as a child, so terminating the wrapper would leave the viewer running."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        binary = Path(spec.origin).parent / "rerun"
        if binary.exists():
            return str(binary)
    return str(Path(sys.executable).parent / "rerun")


def start_viewer(grpc_port: int, run_dir: Path, web_port: int | None = None) -> tuple[subprocess.Popen, list[str]]:
    """A Rerun viewer on the live stream the recorder serves on 127.0.0.1:``grpc_port``: the
    native one when there is a display, else the web viewer served on 127.0.0.1:``web_port``
    (a free port if None). Returns it and the lines that say where to look (also written to
    ``run_dir/view.json``)."""
    rerun = rerun_binary()
    grpc_url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
    log = open(run_dir / "logs" / "viewer.log", "w")  # noqa: SIM115 (the viewer outlives this call)
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        cmd = [rerun, "--bind", "127.0.0.1", "--port", "auto", grpc_url]
        where = f"a Rerun window (or: {rerun} {grpc_url})"
        lines = [f"  live view      {where}"]
    else:
        web = web_port or free_port()
        cmd = [rerun, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web), grpc_url]
        where = f"http://127.0.0.1:{web}/?url={urllib.parse.quote(grpc_url, safe='')}"
        lines = [
            f"  live view      {where}",
            f"  from afar      ssh -L {web}:127.0.0.1:{web} -L {grpc_port}:127.0.0.1:{grpc_port} THIS-HOST, "
            "then open the URL above where ssh runs",
        ]
    (run_dir / "view.json").write_text(json.dumps({"grpc": grpc_url, "viewer": where}) + "\n")
    # in up's group (a terminal's ^C reaches it) and ended by the kernel when up dies
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, preexec_fn=_die_with_parent), lines


def _die_with_parent() -> None:
    """In a child before it runs: SIGTERM it when its parent dies (Linux's PR_SET_PDEATHSIG;
    elsewhere nothing), so a viewer does not outlive an ``up`` that was killed."""
    try:
        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
