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

. scripts/venv.sh
pinned_venv interop-venv tests/interop/requirements.txt "${JOSTLE_INTEROP_VENV:-}"

say "reading jostle's files with each tool ($JOSTLE_BIN)"
# OVITO's Python module runs without a display; Qt must not look for one.
export QT_QPA_PLATFORM=offscreen
exec "$venv/bin/python" -m pytest -q -p no:cacheprovider tests/interop "$@"
