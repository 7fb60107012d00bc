# Sourced by the scripts that make a Python virtual environment (python-env.sh,
# bench-peers-env.sh); defines fresh_venv.

# fresh_venv PYTHON VENV: makes VENV with PYTHON unless a working one of the same Python
# version is there; a venv made by another interpreter (or half made) is made anew.
fresh_venv() {
    local python="$1" venv="$2"
    if ! "$venv/bin/python" -c 'import sys' >/dev/null 2>&1 \
        || [ "$("$venv/bin/python" -c 'import sys; print(sys.version_info[:2])')" \
             != "$("$python" -c 'import sys; print(sys.version_info[:2])')" ]; then
        rm -rf "$venv"
        "$python" -m venv "$venv"
    fi
}
