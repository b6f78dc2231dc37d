#!/usr/bin/env bash
# The whole test suite, as CI runs it: sets up what is missing (the Vulkan
# software driver where there is no GPU driver, Xvfb, xdotool and
# ImageMagick for the viewer test, LAMMPS for the interop suite), checks
# formatting, runs every test (GPU tests fail, never skip, when no adapter is
# found; tests/docs.rs runs the commands the README and the guide show, checks
# their links and that the CLI reference is current), builds the user guide
# (scripts/docs.sh: mdBook, from PyPI, cached), the interop suite (scripts/interop.sh: the users' own tools read
# jostle's files, in a cached Python environment), the Python package
# (scripts/python.sh: `pip install ./python`, its stubs, pytest, the
# examples), the browser page (scripts/web-test.sh: built for wasm32 and
# driven in headless Chromium), then clippy with warnings as errors on the
# whole workspace and on the page's wasm32 build.
# The tests build with the `mpi` feature (Open MPI, installed by setup.sh),
# so the MPI tests (tests/mpi.rs: mpirun -np 1..4) run with the rest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --test
echo "test: cargo fmt --check"
cargo fmt --all -- --check
echo "test: cargo test --features jostle/mpi (dependencies optimised; see Cargo.toml [profile.dev])"
cargo test --locked --workspace --all-targets --no-fail-fast --features jostle/mpi
echo "test: the user guide (scripts/docs.sh: mdbook build docs, warnings are errors)"
bash scripts/docs.sh
echo "test: interop (OVITO, VTK, ASE, MDAnalysis, meshio, plyfile, pandas, LAMMPS read jostle's files)"
bash scripts/interop.sh
echo "test: Python package (pip install ./python, stubtest, pytest, examples)"
bash scripts/python.sh
echo "test: browser page (scripts/web-test.sh: wasm32 build, headless Chromium on WebGPU)"
bash scripts/web-test.sh
echo "test: cargo clippy -D warnings"
cargo clippy --locked --workspace --all-targets --features jostle/mpi -- -D warnings
cargo clippy --locked -p jostle --lib --bins -- -D warnings
cargo clippy --locked -p jostle-web --target wasm32-unknown-unknown -- -D warnings
echo "test: all passed"
