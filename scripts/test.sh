#!/usr/bin/env bash
# README command 2: set up (incl. the AVR toolchain), then run the test suite.
# Extra arguments go to pytest (e.g. -m slow, -k plant).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh" --firmware
cd "$ROOT"
exec "$ROOT/.venv/bin/python" -m pytest "$@"
