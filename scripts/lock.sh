#!/usr/bin/env bash
# Refresh requirements.lock, the tested set that scripts/setup.sh installs: every package rotsim
# needs with its exact version and sha256 hashes (scripts/compile_requirements.sh: uv).
#
#   bash scripts/lock.sh                               # keep the locked versions; add or drop
#                                                      # what pyproject.toml's ranges changed
#   bash scripts/lock.sh --upgrade                     # the newest releases the ranges allow
#   bash scripts/lock.sh --upgrade-package manifold3d  # one package
#
# When: after changing a dependency in pyproject.toml, and to take new releases (see what they
# would change first: bash scripts/check_latest.sh). Then run bash scripts/test.sh (setup.sh
# rebuilds .venv from the new lock) and commit pyproject.toml and requirements.lock together.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/compile_requirements.sh requirements.lock "$@"
sed -i '/^# rotsim lock:/d' requirements.lock
sed -i "1i # rotsim lock: the tested set, made by scripts/lock.sh (uv) for CPython 3.11 on x86_64 Linux and installed by scripts/setup.sh with --require-hashes. Do not edit by hand." requirements.lock
echo "lock: requirements.lock holds $(grep -c '^[a-zA-Z0-9_.-]*==' requirements.lock) packages"
