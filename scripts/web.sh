#!/usr/bin/env bash
# Builds jostle's browser page into a folder any static server can serve
# (default web/dist; or the folder given as $1):
#   - adds Rust's wasm32-unknown-unknown target if it is missing (rustup);
#   - installs the wasm-bindgen CLI at the version Cargo.lock pins, under
#     target/tools (cargo install, once; about 3 minutes on 2 cores);
#   - builds the web crate (web/) for wasm32 in release, runs wasm-bindgen
#     on it, and copies the page (web/www: index.html, main.js, style.css).
# Serve it with, for example,
#   python3 -m http.server -d web/dist 8000
# and open http://localhost:8000/?n=16384 in a browser with WebGPU.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-web/dist}
say() { echo "web: $*"; }

if ! command -v cargo >/dev/null 2>&1; then
    say "cargo not found: install Rust first (https://rustup.rs)"
    exit 1
fi
if ! rustc --print target-libdir --target wasm32-unknown-unknown >/dev/null 2>&1 ||
    [ ! -d "$(rustc --print target-libdir --target wasm32-unknown-unknown)" ]; then
    say "adding the Rust target wasm32-unknown-unknown (rustup)"
    rustup target add wasm32-unknown-unknown
fi

# The CLI must match the wasm-bindgen crate exactly.
version=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)
tools=target/tools
bindgen=$tools/bin/wasm-bindgen
if [ ! -x "$bindgen" ] || [ "$("$bindgen" --version | awk '{print $2}')" != "$version" ]; then
    say "installing wasm-bindgen-cli $version into $tools (once)"
    cargo install --quiet --force wasm-bindgen-cli --version "$version" --root "$tools"
fi

say "cargo build --release -p jostle-web --target wasm32-unknown-unknown"
cargo build --locked --release -p jostle-web --target wasm32-unknown-unknown
stage=$(mktemp -d "${TMPDIR:-/tmp}/jostle-web.XXXXXX")
trap 'rm -rf "$stage"' EXIT
"$bindgen" --target web --no-typescript --out-dir "$stage/pkg" \
    target/wasm32-unknown-unknown/release/jostle_web.wasm
cp web/www/index.html web/www/main.js web/www/style.css "$stage/"
# Replace the folder whole, so a failed build never leaves half a page.
rm -rf "$out"
mkdir -p "$(dirname "$out")"
mv "$stage" "$out"
trap - EXIT
chmod 755 "$out"
wasm=$out/pkg/jostle_web_bg.wasm
js=$out/pkg/jostle_web.js
say "built $out: wasm $(stat -c %s "$wasm") bytes ($(gzip -9c "$wasm" | wc -c) gzipped), JS $(cat "$js" web/www/main.js | wc -c) bytes ($(cat "$js" web/www/main.js | gzip -9c | wc -c) gzipped)"
say "serve it: python3 -m http.server -d $out 8000, then open http://localhost:8000/?n=16384"
