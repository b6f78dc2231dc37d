#!/usr/bin/env bash
# The Python package's tests: builds and installs python/ (PyO3 + maturin)
# into a fresh virtual environment with `pip install ./python`, checks the
# type stubs against the built module (mypy's stubtest), runs the pytest
# suite (python/tests) and the Python examples (examples/*.py, short runs).
#
# The environment comes from python/requirements-test.txt (pinned in full),
# made once and kept under ${XDG_CACHE_HOME:-~/.cache}/jostle/, named by the
# hash of that file (JOSTLE_PYTHON_VENV names another place); the package
# itself is reinstalled every run. The build uses the dev profile, whose
# optimised dependencies `cargo test` has already built (Cargo.toml), so it
# shares target/; a user's `pip install ./python` builds in release.
# It needs python3 with venv and a built jostle binary (JOSTLE_BIN, default
# target/debug/jostle) for the tests that compare with the CLI.
set -euo pipefail
cd "$(dirname "$0")/.."
say() { printf 'python: %s\n' "$*"; }

. scripts/venv.sh
pinned_venv python-venv python/requirements-test.txt "${JOSTLE_PYTHON_VENV:-}"

say "pip install ./python (maturin, dev profile, target/ shared with cargo)"
PATH="$venv/bin:$PATH" MATURIN_PEP517_ARGS="--profile dev" \
    "$venv/bin/pip" install --quiet --disable-pip-version-check --no-build-isolation \
    --force-reinstall --no-deps ./python

# From outside the source tree, so the installed package is what is tested.
cd "$(mktemp -d)"
trap 'rm -rf "$PWD"' EXIT
say "type stubs match the module (mypy.stubtest)"
"$venv/bin/python" -m mypy.stubtest jostle._jostle
say "pytest python/tests"
"$venv/bin/python" -m pytest -q -p no:cacheprovider "$OLDPWD/python/tests" "$@"
say "examples (short runs: JOSTLE_EXAMPLE_QUICK=1)"
for ex in "$OLDPWD"/examples/*.py; do
    say "  $(basename "$ex")"
    MPLBACKEND=Agg JOSTLE_EXAMPLE_QUICK=1 "$venv/bin/python" "$ex" >/dev/null
done
say "all passed"
