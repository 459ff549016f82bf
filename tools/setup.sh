#!/usr/bin/env bash
# One-time (and idempotent) set-up: the Debian packages the build needs and the
# project's virtual environment. Installs only what is missing; when nothing is
# missing it finishes in well under 10 s.
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(gcc-avr avr-libc binutils-avr simavr libsimavr-dev libelf-dev
              avrdude pkg-config make g++ socat ser2net clang libclang-rt-14-dev
              arduino-core-avr)  # the Arduino AVR core: the sketch is built against it too
VENV=.venv
STAMP=$VENV/.installed

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { echo "setup: need root (or sudo) to install ${missing[*]}" >&2; exit 2; }
    SUDO=sudo
  fi
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# Foxglove's own WebSocket client (npm @foxglove/ws-protocol), the independent viewer the live-view tests use:
# installed into tools/ws-client/node_modules from its committed package-lock.json (npm ci)
if ! command -v npm >/dev/null; then
  echo "setup: installing Debian packages: nodejs npm"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null
fi
WS_CLIENT=tools/ws-client
ws_want=$(sha256sum "$WS_CLIENT/package-lock.json" | cut -d' ' -f1)
if [ ! -f "$WS_CLIENT/node_modules/.installed" ] || [ "$(cat "$WS_CLIENT/node_modules/.installed")" != "$ws_want" ]; then
  echo "setup: installing $WS_CLIENT (npm ci)"
  npm ci --prefix "$WS_CLIENT" --no-audit --no-fund --loglevel=error >/dev/null
  echo "$ws_want" > "$WS_CLIENT/node_modules/.installed"
fi

PY=${PYTHON:-python3}
if [ ! -x "$VENV/bin/python" ]; then
  echo "setup: creating $VENV"
  "$PY" -m venv "$VENV"
fi
want=$(cat pyproject.toml | sha256sum | cut -d' ' -f1)
if [ ! -f "$STAMP" ] || [ "$(cat "$STAMP")" != "$want" ]; then
  echo "setup: installing Python dependencies into $VENV"
  "$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null
  "$VENV/bin/python" -m pip install -q -e ".[test,farm]"   # farm: labgrid, for the farm tests
  echo "$want" > "$STAMP"
fi

# simavr built from its Debian source package with -O3 and LTO, for the bridge and the virtual Mega
# (nothing to do when build/simavr is up to date; on any failure one line, and they link Debian's libsimavr)
tools/build_simavr.sh "$PWD/build"
