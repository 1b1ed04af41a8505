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
PIP="$VENV/bin/python -m pip"
# torch first, pinned: this CPU wheel is what the project is tested with; an unpinned torch pulls a CUDA build.
$PIP install -q torch==2.13.0
$PIP install -q -e ".[test]"
$PIP check
echo "[install] done: source $VENV/bin/activate"
