#!/usr/bin/env bash
# The main job on its built-in default scene: sets up what is missing,
# builds the release binary, then runs `jostle run` (random scene, 16384
# spheres, 200 steps, best engine available). Extra arguments go to
# `jostle run`, e.g. scripts/run.sh --engine gpu-brute -n 4096.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
echo "run: building the release binary (a few minutes the first time)"
cargo build --release --locked
echo "run: target/release/jostle run $*"
exec target/release/jostle run "$@"
