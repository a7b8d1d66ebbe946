#!/usr/bin/env bash
# The main job on a fresh machine: set up, build, and run the service (dexfly-server +
# dexfly-worker on embedded SQLite under out/service with the bundled seeds uploaded); it prints
# the dashboard URL. The offline pipeline is `dexfly flywheel` (README).
set -euo pipefail
cd "$(dirname "$0")/.."
exec scripts/serve.sh "$@"
