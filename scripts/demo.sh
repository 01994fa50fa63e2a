#!/usr/bin/env bash
# README command 1: set up, then run the simulated bench as a ROS 2 graph
# (plant + controller + recorder, separate processes) for the default duration.
# Extra arguments go to `ipb bringup sim` (see `ipb bringup --help`).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
cd "$ROOT"
exec "$ROOT/.venv/bin/ipb" bringup sim "$@"
