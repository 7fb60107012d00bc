#!/usr/bin/env bash
# The Python environment of the peer implementations that the benchmark compares off-NAC with
# (python/bench/peers.py): MushroomRL's policy-search methods, Stable-Baselines3's PPO and cma,
# on Gymnasium. A virtual environment of its own at target/bench-venv, never used by the
# project's test command (it holds a large CUDA build of torch from PyPI).
#
#   scripts/bench-peers-env.sh            # uses python3 from PATH, or $PYTHON
#   scripts/bench-peers-env.sh --with-offnac [WHEEL]
#       # also the project's package (for its feature maps, offnac.features), from WHEEL or the
#       # newest target/wheels/offnac-*.whl, without dependencies; it runs on numpy 1.24
#   target/bench-venv/bin/python python/bench/peers.py --task CartPole-v1 --method ppo ...
#
# Idempotent: the install runs only when the venv is missing, was made by another interpreter,
# or the pins below changed since the last successful install. Prints the installed versions.
#
# Why these pins: mushroom-rl 1.10.2 itself pins numpy==1.24.4 and torch==2.5.1 (its
# requirements.txt); 1.10.1 has the same code without pins, 1.10.2 is the release the
# maintainers tested. Stable-Baselines3 2.9 needs torch>=2.8, so 2.8.0 is the newest one that
# installs beside it; it needs gymnasium<1.3, so gymnasium is the last 1.2 release.
# opencv-python is pinned (a mushroom-rl requirement, unused here) because its newer releases
# need numpy>=2, which would make pip backtrack. pyparsing (matplotlib's, which SB3's logger
# imports) is held at 3.2: 3.3 warns on matplotlib 3.10.1's use of its old names, an error
# under the repository's pytest settings (filterwarnings = error).
set -euo pipefail
cd "$(dirname "$0")/.."

WITH_OFFNAC=""
if [ "${1:-}" = "--with-offnac" ]; then
    WITH_OFFNAC="${2:-$(ls -t target/wheels/offnac-*.whl 2>/dev/null | head -n 1)}"
    if [ -z "$WITH_OFFNAC" ] || [ ! -f "$WITH_OFFNAC" ]; then
        echo "bench-peers-env: --with-offnac: no wheel of the project's package (${2:-target/wheels/offnac-*.whl});" \
             "build one first (cd python && maturin build --release)" >&2
        exit 1
    fi
elif [ $# -gt 0 ]; then
    echo "bench-peers-env: unknown arguments: $* (usage: $0 [--with-offnac [WHEEL]])" >&2
    exit 2
fi

PYTHON="${PYTHON:-python3}"
VENV="target/bench-venv"
PINS=(
    "mushroom-rl==1.10.2"
    "stable-baselines3==2.8.0"
    "gymnasium==1.2.3"
    "cma==4.6.0"
    "numpy==1.24.4"
    "torch==2.5.1"
    "opencv-python==4.11.0.86"
    "pyparsing==3.2.5"
)
MODULES="mushroom_rl stable_baselines3 cma gymnasium numpy torch"

if ! "$PYTHON" -c 'import sys; sys.exit(not ((3, 10) <= sys.version_info[:2] <= (3, 12)))'; then
    echo "bench-peers-env: $("$PYTHON" --version 2>&1) is not supported; numpy 1.24.4 and" \
         "torch 2.5.1 (pinned by mushroom-rl 1.10.2) need CPython 3.10-3.12" >&2
    exit 1
fi

. scripts/venv.sh
fresh_venv "$PYTHON" "$VENV"
PY="$VENV/bin/python"

STAMP="$VENV/.peers-pins.sha256"
WANT="$(printf '%s\n' "${PINS[@]}" | sha256sum | cut -d' ' -f1)"
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ]; then
    echo "bench-peers-env: installing ${PINS[*]} into $VENV (torch brings its CUDA libraries, a few GB)"
    if ! "$PY" -m pip install --quiet --disable-pip-version-check "${PINS[@]}"; then
        echo "bench-peers-env: pip install failed (see above); $VENV is left as it is and" \
             "the next run tries again" >&2
        exit 1
    fi
    echo "$WANT" > "$STAMP"
fi

if ! "$PY" -c "import importlib, sys
for m in '$MODULES'.split():
    importlib.import_module(m)
"; then
    rm -f "$STAMP"
    echo "bench-peers-env: an import failed in $VENV (one of: $MODULES); the next run reinstalls" >&2
    exit 1
fi

if [ -n "$WITH_OFFNAC" ]; then
    # Reinstalled at every call: the wheel is rebuilt as the project changes.
    if ! "$PY" -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall "$WITH_OFFNAC" \
        || ! "$PY" -c 'from offnac.features import FeatureMap'; then
        echo "bench-peers-env: installing the project's package from $WITH_OFFNAC failed" >&2
        exit 1
    fi
    MODULES="$MODULES offnac"
fi

"$PY" -m pip freeze --disable-pip-version-check > "$VENV/requirements.lock"
echo "bench-peers-env: $VENV ready ($("$PY" --version)); versions:"
"$PY" -c "import importlib
for m in '$MODULES'.split():
    print(f'  {m} {importlib.import_module(m).__version__}')
"
echo "  (every installed package: $VENV/requirements.lock)"
