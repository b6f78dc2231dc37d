#!/usr/bin/env bash
# The whole test suite, as CI runs it: sets up what is missing (the Vulkan
# software driver where there is no GPU driver, Xvfb, xdotool and
# ImageMagick for the viewer test, LAMMPS for the interop suite), checks
# formatting, runs every test (GPU tests fail, never skip, when no adapter is
# found), the interop suite (scripts/interop.sh: the users' own tools read
# jostle's files, in a cached Python environment), the Python package
# (scripts/python.sh: `pip install ./python`, its stubs, pytest, the
# examples), then clippy with warnings as errors on the whole workspace.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --test
echo "test: cargo fmt --check"
cargo fmt --all -- --check
echo "test: cargo test (dependencies optimised; see Cargo.toml [profile.dev])"
cargo test --locked --workspace --all-targets --no-fail-fast
echo "test: interop (OVITO, VTK, ASE, MDAnalysis, meshio, plyfile, pandas, LAMMPS read jostle's files)"
bash scripts/interop.sh
echo "test: Python package (pip install ./python, stubtest, pytest, examples)"
bash scripts/python.sh
echo "test: cargo clippy -D warnings"
cargo clippy --locked --workspace --all-targets -- -D warnings
echo "test: all passed"
