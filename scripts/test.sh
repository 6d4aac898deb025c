#!/usr/bin/env bash
# Install everything (scripts/setup.sh), then ruff and the product's tests: the default selection,
# without the slow tests and the studies' (`bash .ci/run` runs them after these; alone:
# .venv/bin/python -m pytest -m "study or slow"). Two pytest workers per core: many tests wait
# on the processes they start (generation workers, torchrun, the commands themselves).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export HDF5_USE_FILE_LOCKING=FALSE
.venv/bin/ruff check sim learn eval tests scripts studies
exec .venv/bin/python -m pytest -n "$((2 * $(nproc)))" --dist worksteal "$@"
