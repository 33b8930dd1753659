#!/usr/bin/env bash
# Quick start, main job: set up (idempotent) and run the offline demo.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/resinhr demo "$@"
