#!/usr/bin/env bash
# One idempotent set-up for a fresh Debian/Ubuntu machine, then an optional action:
#   scripts/setup.sh            set up only
#   scripts/setup.sh sim [...]  set up, then `quadhil sim [...]` (the emulated closed loop)
#   scripts/setup.sh test [...] set up, then the whole test suite on every core (pytest, which also
#                               runs the firmware's host-side tests and the MSP fuzzer)
# A second run with nothing changed only checks stamps and takes a few seconds.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
STATE="$ROOT/.quadhil"          # git-ignored: stamps, PlatformIO core, offline override
VENV="$ROOT/.venv"
mkdir -p "$STATE"

say() { printf '\033[1m[setup]\033[0m %s\n' "$*"; }
die() { printf '\033[1;31m[setup] error:\033[0m %s\n' "$*" >&2; exit 1; }

# Debian packages, and why: AVR toolchain + Arduino core build the firmware; avrdude flashes it;
# simavr runs it in CI (gdb-avr debugs it); doctest runs the firmware's host tests; clang's
# libFuzzer fuzzes the MSP parser; clang-format holds the C/C++ sources' format (.clang-format);
# cmake/g++/python3-dev build the native host parts; chromium +
# its driver run the live view's browser test; npm bundles the view's front-end libraries.
APT_PACKAGES=(gcc-avr binutils-avr avr-libc arduino-core-avr avrdude simavr libsimavr-dev
              libelf-dev doctest-dev cmake g++ make pkg-config python3 python3-venv python3-dev
              clang libclang-rt-14-dev clang-format gdb-avr socat chromium chromium-driver)
command -v npm >/dev/null || APT_PACKAGES+=(nodejs npm)

install_apt() {
  local missing=()
  for p in "${APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || die "not root and no sudo: install these packages first: ${missing[*]}"
    sudo=(sudo)
  fi
  say "installing Debian packages: ${missing[*]}"
  "${sudo[@]}" apt-get update -qq || die "apt-get update failed: no access to the Debian package archive?"
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq "${missing[@]}" \
    || die "apt-get install failed for: ${missing[*]}"
}

if ! command -v apt-get >/dev/null || ! command -v dpkg-query >/dev/null; then
  die "this script supports Debian 12 / Ubuntu 22.04+ (apt). Elsewhere install by hand:
  ${APT_PACKAGES[*]}
  then: python3 -m venv .venv && .venv/bin/pip install -e '.[test,build]'"
fi
install_apt

# Python environment. The stamp is written only after a successful install, so an interrupted
# run is redone next time; a venv whose interpreter is broken is recreated.
if ! "$VENV/bin/python" -c 'import sys' 2>/dev/null; then
  say "creating virtual environment $VENV"
  rm -rf "$VENV"
  /usr/bin/python3 -m venv "$VENV" || die "python3 -m venv failed (is python3-venv installed?)"
fi
PY="$VENV/bin/python"
stamp_of() { cat "$@" | sha1sum | cut -d' ' -f1; }
PIP_STAMP=$(stamp_of pyproject.toml)
if [ "$(cat "$STATE/pip.stamp" 2>/dev/null)" != "$PIP_STAMP" ]; then
  say "installing the quadhil Python package and its dependencies"
  "$PY" -m pip install -q --upgrade pip || die "pip cannot reach the Python package index"
  "$PY" -m pip install -q "scikit-build-core>=0.10" "nanobind>=2.0" \
    || die "pip cannot install the build backend (no access to the Python package index?)"
  # Development install: Python sources stay live in host/quadhil; native parts are built below
  # with CMake into the same folder (a plain `pip install .` builds them into the wheel instead).
  "$PY" -m pip install -q --no-build-isolation -e ".[test,build]" \
    -Cwheel.cmake=false -Ceditable.mode=inplace || die "pip install of quadhil failed"
  echo "$PIP_STAMP" > "$STATE/pip.stamp"
fi

# Native parts: the simavr lockstep emulator and the dynamics core, installed into host/quadhil.
BUILD="$ROOT/build/dev"
if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  say "configuring native build"
  cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE="$PY" >/dev/null \
    || die "cmake configure failed"
fi
cmake --build "$BUILD" -j"$(nproc)" -- --no-print-directory >"$STATE/cmake-build.log" 2>&1 \
  || { cat "$STATE/cmake-build.log" >&2; die "native build failed"; }
cmake --install "$BUILD" --prefix "$ROOT/host" >/dev/null || die "native install failed"

# The live view's front-end libraries, bundled locally (no CDN at run time).
"$ROOT/scripts/setup_web.sh" || die "live view set-up failed"

# Generated protocol files must match protocol.toml.
"$PY" scripts/gen_protocol.py >/dev/null

# PlatformIO without its registry: in-repo dev platforms on Debian's toolchain (override file in
# .quadhil/pio). Set QUADHIL_PIO_OFFICIAL=1 to use the official platforms on a connected machine.
if [ "${QUADHIL_PIO_OFFICIAL:-0}" != 1 ]; then
  "$PY" scripts/pio_offline.py >/dev/null || die "PlatformIO offline set-up failed"
fi
"$PY" -c 'from quadhil.pio import run_pio; run_pio(["run", "-e", "megaatmega2560", "-s"])' \
  || die "firmware build failed"

action=${1:-}
[ $# -gt 0 ] && shift
case "$action" in
  "") say "ready. Activate with: source .venv/bin/activate" ;;
  sim) exec "$VENV/bin/quadhil" sim "$@" ;;
  # one worker per core, a test file per worker at a time (module fixtures are built once);
  # tests/conftest.py runs the wall-clock-paced modules alone
  test) exec "$PY" -m pytest -n auto --dist loadfile "$@" ;;
  *) die "unknown action '$action' (use: sim, test, or nothing)" ;;
esac
