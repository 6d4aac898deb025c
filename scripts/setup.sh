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
# Bytecode of what rotsim's processes import, written once: pip installs with --no-compile, and
# where PYTHONDONTWRITEBYTECODE is set (as on the machines this is tested on) Python would
# otherwise compile every module it imports again in every process: `import torch` took 3.9 s
# without the bytecode and 1.7 s with it, a tiny sim-generate worker spent 1.7 of its 4.2 CPU
# seconds compiling. One process that imports the commands, a generation worker's modules and
# the test runner writes the bytecode of exactly those modules (compiling all of site-packages
# took 20 s more); anything else is compiled when imported, as before.
if [ ! -f .venv/.rotsim-bytecode ]; then
  env -u PYTHONDONTWRITEBYTECODE $PY -c "import sim.cli.assets, sim.cli.generate, sim.cli.sweep, \
sim.cli.inspect, sim.cli.export, sim.generate.shard, learn.cli, learn.train, eval.cli, \
matplotlib.pyplot, pytest, xdist, scipy.stats, torch.distributed.run"
  touch .venv/.rotsim-bytecode
fi
$PY -m compileall -q -j 0 sim learn eval >/dev/null
$PY -m pip check >/dev/null || { $PY -m pip check >&2; echo "setup: pip check failed" >&2; exit 1; }
echo "setup: ok ($($PY -c 'import sys; print(sys.version.split()[0])'), $($PY -c 'import torch; print("torch", torch.__version__)'), the lock's $(grep -c '^[a-zA-Z0-9_.-]*==' requirements.lock) packages)"
