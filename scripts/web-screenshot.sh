#!/usr/bin/env bash
# The guide's picture of the page, docs/src/images/web-page.png (not a test):
# builds the page, then web/bench/readme-shot.mjs in headless Chromium
# (SwiftShader) lays the page's own render of its canvas over Chromium's
# screenshot of the page (whose WebGPU canvas reads back blank headless).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --web
bash scripts/web.sh target/web-dist
(cd web && npm ci --no-audit --no-fund --silent)
JOSTLE_WEB_DIST="$PWD/target/web-dist" OUT="$PWD/docs/src/images/web-page.png" node web/bench/readme-shot.mjs
