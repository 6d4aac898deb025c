#!/usr/bin/env bash
# Install everything (scripts/setup.sh), then run the default test suite (slow tests excluded;
# run them with: .venv/bin/python -m pytest -m slow).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export HDF5_USE_FILE_LOCKING=FALSE
.venv/bin/ruff check sim learn eval tests scripts studies
exec .venv/bin/python -m pytest -n auto --dist worksteal "$@"
