#!/usr/bin/env bash
# The replay page in a real browser (docs/replay.md): builds a replay of theta_after
# (13,000 steps) and a learning-curve page of a short run with `cargo xtask replay`, takes the
# expected head positions from the Rust rollout, and runs xtask/browser-tests/ in headless
# Chromium. Installs Chromium (Debian's package) and the JS driver when they are missing.
# Exits non-zero when a check fails.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

if [ ! -x /usr/bin/chromium ]; then
    echo "test-browser: installing chromium"
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y chromium
fi
if ! command -v node >/dev/null 2>&1; then
    echo "test-browser: installing nodejs and npm"
    apt-get update
    DEBIAN_FRONTEND=noninteractive apt-get install -y nodejs npm
fi
(cd xtask/browser-tests && npm ci --no-audit --no-fund --loglevel=error)

tmp=$(mktemp -d)
stop_browser() {
    # The test stops Chromium itself; this is for when the test process dies first.
    if [ -f "$tmp/chromium.pid" ]; then
        kill -9 "$(cat "$tmp/chromium.pid")" 2>/dev/null || true
    fi
    rm -rf "$tmp"
}
trap stop_browser EXIT

xtask() { cargo run --quiet --release -p xtask -- "$@"; }

xtask replay after --steps 12900 --out "$tmp/after.html" \
    --print-head-at 3412 --print-head-at 3413 --print-head-at 12000 > "$tmp/heads.jsonl"
xtask reproduce table1 --runs 1 --episodes 4 --seed 5 --jobs 1 --out "$tmp/results" > /dev/null
xtask replay curves "$tmp/results/table1/off-nac/run-000.json" --steps 4000 --out "$tmp/curves.html"

cd xtask/browser-tests
REPLAY_PAGE="$tmp/after.html" REPLAY_HEADS="$tmp/heads.jsonl" CURVES_PAGE="$tmp/curves.html" \
    BROWSER_TMP="$tmp" CHROMIUM=/usr/bin/chromium node --test --test-concurrency=1 replay.test.mjs
