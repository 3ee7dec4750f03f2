#!/usr/bin/env bash
# A screenshot of Rerun's web viewer with a recording loaded, for the README.
#   docs/make_screenshot.sh [RECORDING.rrd] [OUT.png]
# Serves the recording and the web viewer on 127.0.0.1 only and drives headless Chromium
# (Debian's chromium package: apt-get install chromium) over a pipe until the viewer has
# loaded (docs/screenshot.py). Nothing leaves the machine.
set -euo pipefail
cd "$(dirname "$0")/.."
rrd=${1:-runs/current/recording.rrd}
out=${2:-docs/viewer.png}
free_port() { .venv/bin/python -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
grpc=$(free_port)
web=$(free_port)
# the rerun binary itself (.venv/bin/rerun is a wrapper that would leave it running when killed)
rerun=$(.venv/bin/python -c 'import curiobot.commands.viewer as p; print(p.rerun_binary())')
"$rerun" --serve-web --bind 127.0.0.1 --port "$grpc" --web-viewer-port "$web" "$rrd" > /tmp/curiobot-screenshot-viewer.log 2>&1 &
viewer=$!
trap 'kill $viewer 2>/dev/null || true' EXIT
sleep 3
url="http://127.0.0.1:$web/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A$grpc%2Fproxy"
.venv/bin/python docs/screenshot.py "$url" "$out" --settle "${SETTLE:-15}"
