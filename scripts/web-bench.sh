#!/usr/bin/env bash
# The browser page's figures (not a test; not in CI): builds the page and
# the native binary (release), runs `jostle bench render` for the native
# frame time at 1,048,576 impostor spheres, then web/bench/page.mjs in
# headless Chromium (shipped sizes, load to first frame, the page's frame
# time at the same N). Writes results/web-swiftshader.md. Takes about ten
# minutes on 2 cores (REUSE_NATIVE=1 keeps the last native CSV). These are CPU figures: Chromium here has SwiftShader,
# the native renderer lavapipe.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --web
bash scripts/web.sh target/web-dist
cargo build --locked --release --bin jostle
(cd web && npm ci --no-audit --no-fund --silent)
native_csv=target/web-bench-native.csv
if [ "${REUSE_NATIVE:-0}" = 1 ] && [ -f "$native_csv" ]; then
    echo "web-bench: reusing $native_csv (REUSE_NATIVE=1)"
else
    echo "web-bench: jostle bench render (native, offscreen; every mode, impostor up to 1,048,576)"
    target/release/jostle bench render --frames 3 -o "$native_csv"
fi
native=$(python3 - "$native_csv" <<'PY'
import csv, json, sys
rows = [r for r in csv.DictReader(open(sys.argv[1])) if r["mode"] == "impostor" and r["n"] == "1048576"]
print(json.dumps(rows[0] if rows else None))
PY
)
JOSTLE_WEB_DIST="$PWD/target/web-dist" OUT="$PWD/results/web-swiftshader.md" NATIVE="$native" \
    COMMIT="$(git rev-parse --short HEAD)" CHROMIUM_VERSION="$(chromium --version 2>/dev/null | awk '{print $2}')" \
    CPU="$(lscpu | awk -F: '/Model name/ {gsub(/^ +/, "", $2); print $2; exit}') ($(nproc) cores)" \
    node web/bench/page.mjs
