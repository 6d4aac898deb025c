#!/usr/bin/env bash
# Install rotsim and everything it needs: system OpenGL (OSMesa), a virtual environment in .venv,
# the CPU build of PyTorch, then the package in editable mode with its dev extras.
# Idempotent: rerunning it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

TORCH_SPEC="torch==2.13.0"   # the CPU build on local disk; an open range pulls a multi-GB CUDA build

have_osmesa() { ldconfig -p 2>/dev/null | grep -q 'libOSMesa\.so'; }
if ! have_osmesa; then
  if [ "$(id -u)" -eq 0 ]; then
    echo "setup: installing libosmesa6 (OSMesa, offscreen OpenGL on the CPU)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libosmesa6 >/dev/null
  else
    echo "setup: libOSMesa is missing; run as root: apt-get install -y libosmesa6" >&2
    exit 1
  fi
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  python3 -m venv .venv
fi
PY=.venv/bin/python
stamp=.venv/.rotsim-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ "$0" -nt "$stamp" ]; then
  $PY -m pip install -q --upgrade pip
  $PY -m pip install -q "$TORCH_SPEC"
  $PY -m pip install -q -e ".[dev]"
  touch "$stamp"
fi
echo "setup: ok ($($PY -c 'import sys; print(sys.version.split()[0])'), $($PY -c 'import torch; print("torch", torch.__version__)'))"
