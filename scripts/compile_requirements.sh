#!/usr/bin/env bash
# Resolve rotsim's requirements into a hash-pinned requirements file with uv (`uv pip compile`,
# https://github.com/astral-sh/uv; the pinned uv is installed into .cache/lock-tools on first
# use): pyproject.toml with its dev extras, the build backend and the CPU build of torch, for
# CPython 3.11 on x86_64 Linux. Shared by scripts/lock.sh and scripts/check_latest.sh.
#
#   bash scripts/compile_requirements.sh OUT [uv pip compile options...]
set -euo pipefail
cd "$(dirname "$0")/.."

UV_VERSION="0.13.15"
TORCH_PIN="torch==2.13.0+cpu"   # the CPU build; PyPI's torch is the multi-GB CUDA build
# Where the CPU wheel of torch lies: this machine's pip find-links (/opt/wheels), or PyTorch's
# CPU index where it can be reached (TORCH_FIND_LINKS=https://download.pytorch.org/whl/cpu).
TORCH_FIND_LINKS="${TORCH_FIND_LINKS:-${PIP_FIND_LINKS:-/opt/wheels}}"

out=${1:?usage: compile_requirements.sh OUT [uv options]}
shift
tools=.cache/lock-tools
if [ ! -x "$tools/bin/uv" ] || [ "$("$tools/bin/uv" --version | cut -d' ' -f2)" != "$UV_VERSION" ]; then
  python3 -m venv "$tools"
  "$tools/bin/python" -m pip install -q "uv==$UV_VERSION"
fi
extra=$(mktemp --suffix=.in)
trap 'rm -f "$extra"' EXIT
printf '%s\n' "$TORCH_PIN" "setuptools>=68" > "$extra"
"$tools/bin/uv" pip compile pyproject.toml "$extra" --extra dev --generate-hashes \
  --python-version 3.11 --python-platform x86_64-manylinux_2_28 \
  --find-links "$TORCH_FIND_LINKS" --no-header --quiet -o "$out" "$@"
# the temporary input's name would change on every run: name it for what it is
sed -i "s|-r $extra|scripts/compile_requirements.sh (TORCH_PIN, the build backend)|" "$out"
