#!/usr/bin/env bash
# Issue 11, point 1: the whole default test suite with `stress-ng --cpu 2` beside it.
# The tests must assert behaviour, not wall-clock rates, so they pass on a busy machine.
# Extra arguments go to pytest; IPB_STRESS_CPUS sets the stressor count (default 2).
# Prints the load average before and after; exits with pytest's code.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh" --firmware
if ! command -v stress-ng >/dev/null 2>&1; then
  echo "ipb stress_suite: error: stress-ng not installed (scripts/setup.sh --firmware installs it)" >&2
  exit 2
fi
cd "$ROOT"
# bounded: the stressors end by themselves after 3 h even if this script is killed
stress-ng --cpu "${IPB_STRESS_CPUS:-2}" --timeout 3h --metrics-brief >"${TMPDIR:-/tmp}/ipb_stress_$$.log" 2>&1 &
STRESS=$!
stop_stress() { kill -TERM "$STRESS" 2>/dev/null || true; wait "$STRESS" 2>/dev/null || true; }
trap stop_stress EXIT
sleep 2
echo "ipb stress_suite: stress-ng --cpu ${IPB_STRESS_CPUS:-2} (pid $STRESS) running; $(uptime)"
start=$(date +%s)
set +e
"$ROOT/.venv/bin/python" -m pytest "$@"
code=$?
set -e
echo "ipb stress_suite: pytest exit $code after $(( $(date +%s) - start )) s under stress-ng; $(uptime)"
exit $code
