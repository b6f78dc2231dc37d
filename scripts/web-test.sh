#!/usr/bin/env bash
# The browser test (run by scripts/test.sh): builds the page
# (scripts/web.sh, into target/web-dist), installs the test's driver
# (playwright-core, pinned by web/package-lock.json) with npm, and runs
# web/tests/ with Node's test runner: headless Chromium with WebGPU on its
# software adapter drives the page from a local server, and the page's
# colliding counts are compared with native cpu-seq (target/debug/jostle,
# built here if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
say() { echo "web-test: $*"; }
bash scripts/setup.sh --web
bash scripts/web.sh target/web-dist
if [ ! -x target/debug/jostle ]; then
    say "cargo build (the native reference binary)"
    cargo build --locked --bin jostle
fi
say "npm ci (playwright-core; it drives the system's Chromium, it downloads no browser)"
(cd web && npm ci --no-audit --no-fund --silent)
say "node --test web/tests/"
JOSTLE_WEB_DIST="$PWD/target/web-dist" JOSTLE_BIN="$PWD/target/debug/jostle" \
    timeout 900 node --test --test-concurrency=1 web/tests/
