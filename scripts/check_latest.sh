#!/usr/bin/env bash
# Drift, found by us before users find it: resolve pyproject.toml's ranges as an unlocked fresh
# install would today (uv, the newest releases), print how that set differs from
# requirements.lock, then install it in a throwaway venv and run ruff and the default tests.
#
#   bash scripts/check_latest.sh           # the difference, then the tests on the newest set
#   bash scripts/check_latest.sh --diff    # the difference only (what .ci/run prints)
#   bash scripts/check_latest.sh --lowest  # the same with the floors (uv's lowest-direct)
#
# A difference is information, not a failure; a failing test on the newest set is: fix it, or
# bound the range in pyproject.toml, then refresh the lock (scripts/lock.sh). torch stays at the
# lock's CPU build (scripts/compile_requirements.sh's TORCH_PIN): a newer torch is a CUDA build
# of gigabytes here. uv resolves against PyPI, not this machine's pip configuration.
set -euo pipefail
cd "$(dirname "$0")/.."

mode=tests resolution=highest
for arg in "$@"; do
  case "$arg" in
    --diff) mode=diff ;;
    --lowest) resolution=lowest-direct ;;
    *) echo "check_latest: unknown option $arg (expected --diff or --lowest)" >&2; exit 2 ;;
  esac
done

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
bash scripts/compile_requirements.sh "$work/latest.txt" --resolution "$resolution"

pins() { grep -oE '^[A-Za-z0-9_.-]+==[^ ]+' "$1" | tr 'A-Z_' 'a-z-' | sed 's/==/=/' | LC_ALL=C sort -t= -k1,1; }
label=$([ "$resolution" = highest ] && echo "newest" || echo "lowest")
changed=$(LC_ALL=C join -t= -a1 -a2 -e '-' -o 0,1.2,2.2 <(pins requirements.lock) \
  <(pins "$work/latest.txt") | awk -F= '$2 != $3')
if [ -z "$changed" ]; then
  echo "check_latest: the $label releases are the lock's"
else
  echo "check_latest: the $label releases differ from requirements.lock ($(echo "$changed" | wc -l) packages):"
  echo "$changed" | awk -F= '{printf "  %-28s %-14s -> %s\n", $1, $2, $3}'
fi
[ "$mode" = diff ] && exit 0

venv="$work/venv"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q --no-deps --require-hashes -r "$work/latest.txt"
"$venv/bin/python" -m pip install -q --no-deps --no-build-isolation -e .
"$venv/bin/python" -m pip check
export HDF5_USE_FILE_LOCKING=FALSE
"$venv/bin/ruff" check sim learn eval tests scripts
"$venv/bin/python" -m pytest -n auto --dist worksteal -q -p no:cacheprovider
echo "check_latest: the $label releases pass ruff and the default tests"
