#!/usr/bin/env bash
# One-command install on a fresh machine: creates .venv and installs the project with its test extras.
# Usage: bash install.sh            (VENV=path to choose another place)
set -euo pipefail
cd "$(dirname "$0")"
VENV=${VENV:-.venv}
PY=${PYTHON:-python3}

# escnn depends on py3nj, which only builds from source with a Fortran compiler.
if ! command -v gfortran >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "[install] installing gfortran (for escnn's py3nj)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq gfortran >/dev/null
  else
    echo "[install] error: escnn's dependency py3nj needs a Fortran compiler; install gfortran" \
         "(e.g. sudo apt-get install gfortran) and run this again" >&2
    exit 1
  fi
fi

[ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
# The project is tested on Python 3.11 (escnn's dependency lie_learn has a wheel for it; other versions build it).
"$VENV/bin/python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' ||
  echo "[install] warning: $VENV has $("$VENV/bin/python" --version 2>&1), not the tested Python 3.11" \
       "(PYTHON=python3.11 bash install.sh, in a new VENV)" >&2
PIP="$VENV/bin/python -m pip"
# torch first, pinned. Which build you get is the package index's choice: this project's machines serve the CPU
# wheel; PyPI serves the CUDA build (it runs on a CPU too, but is a multi-GB download). TORCH_INDEX picks an index,
# e.g. TORCH_INDEX=https://download.pytorch.org/whl/cpu bash install.sh for the CPU build from pytorch.org.
if [ -n "${TORCH_INDEX:-}" ]; then
  $PIP install -q torch==2.13.0 --index-url "$TORCH_INDEX"
else
  $PIP install -q torch==2.13.0
fi
$PIP install -q -e ".[test]"
$PIP check
echo "[install] done: source $VENV/bin/activate"
