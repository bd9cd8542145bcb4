#!/usr/bin/env bash
# Front-end libraries of the live view (host/quadhil/view): `npm ci` from the committed lock
# file, then bundle/copy what the page loads into host/quadhil/view/static/vendor, so the view
# works with no internet. Idempotent: a stamp skips everything when nothing changed.
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VIEW="$ROOT/host/quadhil/view"
VENDOR="$VIEW/static/vendor"
NM="$VIEW/node_modules"
OUT=(three.js uPlot.esm.js uPlot.min.css)   # what quadhil/view/server.py checks for

say() { printf '\033[1m[setup-web]\033[0m %s\n' "$*"; }
die() { printf '\033[1;31m[setup-web] error:\033[0m %s\n' "$*" >&2; exit 1; }

STAMP=$(cat "$VIEW/package.json" "$VIEW/package-lock.json" "$VIEW/three-entry.js" \
        "${BASH_SOURCE[0]}" | sha1sum | cut -d' ' -f1)
fresh=1
[ "$(cat "$NM/.quadhil-stamp" 2>/dev/null)" = "$STAMP" ] || fresh=0
for f in "${OUT[@]}"; do [ -f "$VENDOR/$f" ] || fresh=0; done
[ $fresh = 1 ] && exit 0

command -v npm >/dev/null \
  || die "npm not found: install Node.js >= 18 with npm (Debian: apt-get install nodejs npm)"
say "installing the live view's front-end libraries (npm ci)"
# --ignore-scripts: no package script runs; esbuild's postinstall only re-links its binary,
# which it finds without it.
(cd "$VIEW" && npm ci --ignore-scripts --no-audit --no-fund --loglevel=error) \
  || die "npm ci failed (no access to the npm registry?)"
mkdir -p "$VENDOR"
"$NM/.bin/esbuild" "$VIEW/three-entry.js" --bundle --format=esm --minify --log-level=warning \
  --outfile="$VENDOR/three.js" || die "bundling three.js failed"
cp "$NM/uplot/dist/uPlot.esm.js" "$NM/uplot/dist/uPlot.min.css" "$VENDOR/"
cp "$NM/three/LICENSE" "$VENDOR/three.LICENSE"
cp "$NM/uplot/LICENSE" "$VENDOR/uPlot.LICENSE"
echo "$STAMP" > "$NM/.quadhil-stamp"
say "front-end libraries ready in ${VENDOR#"$ROOT"/}"
