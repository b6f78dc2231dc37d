#!/usr/bin/env bash
# The interop suite: every file jostle writes, read back by the tools people
# open it with (OVITO, VTK, ASE, MDAnalysis, meshio, plyfile, pandas, and
# LAMMPS itself). See tests/interop/test_interop.py.
#
# It makes a Python virtual environment from tests/interop/requirements.txt
# (pinned in full) the first time, about 1.6 GB from PyPI, and keeps it under
# ${XDG_CACHE_HOME:-~/.cache}/jostle/, named by the hash of that file, so later
# runs reuse it (JOSTLE_INTEROP_VENV names another place). It needs python3
# with venv, LAMMPS (`lmp`, installed by scripts/setup.sh --test) and a built
# jostle binary (JOSTLE_BIN, default target/debug/jostle, which
# `cargo test` builds).
set -euo pipefail
cd "$(dirname "$0")/.."
say() { printf 'interop: %s\n' "$*"; }

req=tests/interop/requirements.txt
hash=$(sha256sum "$req" | cut -c1-16)
venv=${JOSTLE_INTEROP_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/jostle/interop-venv-$hash}
export JOSTLE_BIN=${JOSTLE_BIN:-$PWD/target/debug/jostle}

if [ ! -x "$JOSTLE_BIN" ]; then
    say "$JOSTLE_BIN is not built: run cargo build (or cargo test) first, or set JOSTLE_BIN"
    exit 1
fi
if ! command -v python3 >/dev/null 2>&1; then
    say "python3 not found: install it (Debian: apt-get install python3 python3-venv)"
    exit 1
fi

if [ -f "$venv/.complete" ]; then
    say "Python environment: cached at $venv"
else
    say "Python environment: making it at $venv (pinned tools from PyPI, once)"
    rm -rf "$venv"
    mkdir -p "$(dirname "$venv")"
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check -r "$req"
    touch "$venv/.complete"
fi

say "reading jostle's files with each tool ($JOSTLE_BIN)"
# OVITO's Python module runs without a display; Qt must not look for one.
export QT_QPA_PLATFORM=offscreen
exec "$venv/bin/python" -m pytest -q -p no:cacheprovider tests/interop "$@"
