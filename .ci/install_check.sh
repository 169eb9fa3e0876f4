#!/usr/bin/env bash
# A non-editable install used from another directory: `pip install .` into a separate folder
# (dependencies are those already installed), then the CLI and the served app run from /tmp.
# Checks that the scenarios ship as package data and that only railviz-named top-level packages
# are installed.
set -euo pipefail
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'kill "${srv:-0}" 2>/dev/null || true; rm -rf "$tmp"' EXIT
pip install -q --no-deps --target "$tmp/site" . > "$tmp/pip.log" 2>&1 || { cat "$tmp/pip.log"; exit 1; }
tops=$(cd "$tmp/site" && ls -d */ | grep -v -e '\.dist-info/$' -e '^bin/$' -e '^__pycache__/$' | tr -d / | sort | tr '\n' ' ')
[ "$tops" = "railviz railviz_kernels " ] || { echo "install_check: unexpected top-level packages: $tops"; exit 1; }
cd "$tmp"
export PYTHONPATH="$tmp/site" RAILVIZ_CACHE="$tmp/cache"
python - "$tmp/site" <<'PY'
import sys
import railviz, railviz_kernels
from railviz.config.scenario import SCENARIO_DIR
site = sys.argv[1]
for what, path in (("railviz", railviz.__file__), ("railviz_kernels", railviz_kernels.__file__), ("scenarios", str(SCENARIO_DIR))):
    assert path.startswith(site), f"{what} comes from {path}, not from the installed copy"
print("install_check: imports and scenarios from the installed copy")
PY
python -m railviz simulate aln668 --speed 250 --json > sim.json 2> sim.log
python -c "import json; d = json.load(open('sim.json')); assert d['n_steps'] > 0 and d['delta_dyn'] > 1, d"
python -m railviz sweep aln668 --from 240 --to 250 --step 10 --no-refine --json > sweep.json 2> sweep.log
python -c "import json; d = json.load(open('sweep.json')); assert [r['speed_kmh'] for r in d['rows']] == [240, 250], d"
python -m railviz ground aln668 --soil soft-clay --json > ground.json 2> ground.log
python -c "import json; d = json.load(open('ground.json')); assert d['critical_speed_kmh'] > 0 and d['soil_dispersion'], d"
port=$(python -c "import socket; s = socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])")
python -m railviz serve -- --port "$port" --address 127.0.0.1 > serve.log 2>&1 &
srv=$!
for _ in $(seq 1 120); do
  if python -c "import urllib.request, sys; urllib.request.urlopen('http://127.0.0.1:$port/app', timeout=30)" 2>/dev/null; then
    echo "install_check: railviz serve answers http://127.0.0.1:$port/app"
    kill "$srv"                                   # stopping railviz serve stops the server: none is left
    for _ in $(seq 1 20); do pgrep -f -- "--port $port" > /dev/null || exit 0; sleep 0.5; done
    echo "install_check: a server is left after railviz serve was stopped"; exit 1
  fi
  sleep 1
done
echo "install_check: the installed app did not answer"; tail -20 serve.log; exit 1
