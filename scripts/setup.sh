#!/usr/bin/env bash
# Set up everything ipb needs in ./.venv (idempotent; re-runs pip only when
# requirements.txt or a package's setup.py changed).  Options:
#   --firmware   also install the Debian AVR toolchain (gcc-avr, avr-libc), for the multi-machine
#                test iproute2 + nftables, and for the viewer's real-browser tests Debian's chromium,
#                via apt-get
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${IPB_VENV:-$ROOT/.venv}"
PACKAGES=(ipb_msgs ipb_sim ipb_control ipb_daq ipb_vision ipb_bringup)

pick_python() {
  for py in "${PYTHON:-}" python3.11 python3; do
    [ -n "$py" ] || continue
    if command -v "$py" >/dev/null 2>&1 && "$py" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
      echo "$py"; return 0
    fi
  done
  echo "ipb setup: error: Python 3.11 is required (the ROS 2 Jazzy wheels are built for it); set PYTHON=" >&2
  return 1
}

if [ "${1:-}" = "--firmware" ]; then
  # firmware build (gcc-avr, avr-libc, arduino-core-avr) and the simavr harness (libsimavr-dev);
  # iproute2 + nftables for the multi-machine test (network namespaces, fault injection);
  # chromium (headless) for tests/test_viewer_browser.py
  need=()
  for pkg in gcc-avr avr-libc arduino-core-avr simavr libsimavr-dev libelf-dev iproute2 nftables chromium; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
  done
  if [ ${#need[@]} -gt 0 ]; then
    echo "ipb setup: installing ${need[*]} (apt-get)"
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    { $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}"; } >/dev/null 2>&1 \
      || echo "ipb setup: warning: could not install ${need[*]}; firmware build / browser tests will be skipped" >&2
  fi
fi

if [ ! -x "$VENV/bin/python" ]; then
  PY="$(pick_python)"
  echo "ipb setup: creating $VENV with $PY"
  "$PY" -m venv "$VENV"
fi
STAMP="$VENV/.ipb-setup-stamp"
files=("$ROOT/requirements.txt"); for p in "${PACKAGES[@]}"; do files+=("$ROOT/$p/setup.py"); done
HASH="$(cat "${files[@]}" | sha256sum | cut -d' ' -f1)"
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$HASH" ]; then
  echo "ipb setup: installing Python dependencies (first run downloads ~400 MB, a few minutes; log: $VENV/setup.log)"
  log="$VENV/setup.log"
  args=(); for p in "${PACKAGES[@]}"; do args+=(-e "$ROOT/$p"); done
  # compat mode: a .pth path entry, so the real package beats the same-named
  # top-level folder (a namespace package) when the repo root is on sys.path.
  if ! { "$VENV/bin/python" -m pip install -r "$ROOT/requirements.txt" \
         && "$VENV/bin/python" -m pip install --no-deps --config-settings editable_mode=compat "${args[@]}"; } >"$log" 2>&1; then
    tail -30 "$log" >&2
    echo "ipb setup: error: pip failed (full log: $log)" >&2
    exit 1
  fi
  echo "$HASH" > "$STAMP"
fi
