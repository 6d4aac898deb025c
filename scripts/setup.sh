#!/usr/bin/env bash
# Install rotsim and everything it needs: system OpenGL (OSMesa, EGL), a virtual environment in
# .venv, the CPU build of PyTorch, then the package in editable mode with its dev extras.
# Idempotent: rerunning it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

TORCH_SPEC="torch==2.13.0"   # the CPU build on local disk; an open range pulls a multi-GB CUDA build

# OSMesa (the default platform) and Mesa's EGL (PYOPENGL_PLATFORM=egl, the GPU code path, which
# also runs on the CPU): installed where missing.
have_lib() { ldconfig -p 2>/dev/null | grep "$1" >/dev/null; }  # not -q: SIGPIPE + pipefail
missing=()
have_lib 'libOSMesa\.so' || missing+=(libosmesa6)
have_lib 'libEGL\.so' || missing+=(libegl1)
have_lib 'libEGL_mesa\.so' || missing+=(libegl-mesa0)
have_lib 'libgbm\.so' || missing+=(libgbm1)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" -eq 0 ]; then
    echo "setup: installing ${missing[*]} (offscreen OpenGL on the CPU: OSMesa, EGL)"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    echo "setup: missing ${missing[*]}; run as root: apt-get install -y ${missing[*]}" >&2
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
