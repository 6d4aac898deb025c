#!/usr/bin/env bash
# Install rotsim and everything it needs: system OpenGL (OSMesa, EGL), then a virtual environment
# in .venv holding exactly requirements.lock (the CPU build of PyTorch included), then the
# package in editable mode. Idempotent: rerunning it only installs what is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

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

# .venv holds exactly requirements.lock (scripts/lock.sh): built from it with hashes required and
# no dependency resolution, rebuilt from scratch when the lock changes, checked by pip check.
# Nothing is upgraded: pip is the one the venv comes with. The project itself is installed
# editable on top, without its dependencies (they are the lock's) and with the lock's setuptools.
python3 -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || {
  echo "setup: requirements.lock is for CPython 3.11; python3 is $(python3 --version 2>&1)" >&2
  exit 1
}
PY=.venv/bin/python
lock_sha=$(sha256sum requirements.lock | cut -d' ' -f1)
stamp=.venv/.rotsim-lock
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$lock_sha" ]; then
  if [ -d .venv ]; then echo "setup: requirements.lock changed: rebuilding .venv"; fi
  rm -rf .venv
  echo "setup: creating .venv from requirements.lock"
  python3 -m venv .venv
  $PY -m pip install -q --no-deps --require-hashes --no-compile -r requirements.lock
  echo "$lock_sha" > "$stamp"
  rm -f .venv/.rotsim-project
fi
project_sha=$(cat pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1)
if [ ! -f .venv/.rotsim-project ] || [ "$(cat .venv/.rotsim-project)" != "$project_sha" ]; then
  $PY -m pip install -q --no-deps --no-build-isolation -e .
  echo "$project_sha" > .venv/.rotsim-project
fi
# Bytecode, made once for the installed packages and kept fresh for the project's own: pip
# installs with --no-compile, and where PYTHONDONTWRITEBYTECODE is set (as on the machines this
# is tested on) Python would otherwise compile every module it imports again in every process:
# `import torch` took 3.9 s without the bytecode and 1.7 s with it, a tiny sim-generate worker
# spent 1.7 of its 4.2 CPU seconds compiling. Left out: what only installs or builds (pip,
# setuptools), what rotsim never imports (pybullet's example envs) and the two largest trees
# that only optional paths load (Ray's backend, sympy under torch's compiler); they compile as
# before when imported. compileall exits 1 when a package ships a file that is no Python 3
# (templates, test data): that is expected, so its status is not checked.
if [ ! -f .venv/.rotsim-bytecode ]; then
  echo "setup: compiling the packages' bytecode"
  $PY -m compileall -q -j 0 -x '/site-packages/(pip|setuptools|pybullet_envs|ray|sympy)/' \
    .venv/lib/python3.11/site-packages >/dev/null 2>&1 || true
  touch .venv/.rotsim-bytecode
fi
$PY -m compileall -q -j 0 sim learn eval >/dev/null
$PY -m pip check >/dev/null || { $PY -m pip check >&2; echo "setup: pip check failed" >&2; exit 1; }
echo "setup: ok ($($PY -c 'import sys; print(sys.version.split()[0])'), $($PY -c 'import torch; print("torch", torch.__version__)'), the lock's $(grep -c '^[a-zA-Z0-9_.-]*==' requirements.lock) packages)"
