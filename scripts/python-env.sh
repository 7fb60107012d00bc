#!/usr/bin/env bash
# The project's Python environment: a virtual environment under target/, the pinned Python
# dependencies from the package registry, and the extension built and installed the way the
# README says (pip install ./python, with maturin). Used by the Python stage of the test suite
# (scripts/test-python.sh) and by `cargo xtask benchmark`; idempotent.
#
#   scripts/python-env.sh            # uses python3 from PATH, or $PYTHON
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python3}"
VENV="target/python-venv"
REQUIREMENTS="python/requirements-test.txt"

if ! "$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
    echo "test-python: $("$PYTHON" --version 2>&1) is too old; the pinned numpy needs CPython 3.11+" >&2
    exit 1
fi

. scripts/venv.sh
fresh_venv "$PYTHON" "$VENV"
export VIRTUAL_ENV="$PWD/$VENV"
export PATH="$VIRTUAL_ENV/bin:$PATH"

# Install the pinned dependencies only when the requirements file changed since the last time.
STAMP="$VENV/.requirements.sha256"
WANT="$(sha256sum "$REQUIREMENTS" | cut -d' ' -f1)"
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$WANT" ]; then
    python -m pip install --quiet --disable-pip-version-check --requirement "$REQUIREMENTS"
    echo "$WANT" > "$STAMP"
fi

# Build the extension in release mode and install the package (maturin is a pinned
# requirement, so no isolated build environment is needed).
echo "test-python: building the extension in release mode (pip install ./python); this may take a few minutes and prints nothing meanwhile (pip install -v ./python shows cargo's progress)"
python -m pip install --quiet --disable-pip-version-check --no-build-isolation --force-reinstall --no-deps ./python

