#!/usr/bin/env bash
# The Python stage of the test suite: the project's Python environment (scripts/python-env.sh:
# a virtual environment under target/, the pinned dependencies, the extension built and
# installed the way the README says), then pytest on python/tests. Exits non-zero on any
# failure, including a run that collects no test.
#
#   scripts/test-python.sh            # uses python3 from PATH, or $PYTHON
#   PYTHON=python3.12 scripts/test-python.sh
set -euo pipefail
cd "$(dirname "$0")/.."

# The environment (scripts/python-env.sh), then the tests in it.
bash scripts/python-env.sh
export VIRTUAL_ENV="$PWD/target/python-venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
export OFFNAC_PYTHON_ENV_READY=1

# Run from the repository root so that python/offnac (without the compiled module) is not on
# sys.path: the tests import the installed package.
python -m pytest python/tests -p no:cacheprovider "$@"
