# Sourced by scripts/interop.sh and scripts/python.sh (which define `say`):
# what both need before their Python tests run.
#
# pinned_venv NAME REQUIREMENTS [PLACE] sets $venv to PLACE, or else to
# ${XDG_CACHE_HOME:-~/.cache}/jostle/NAME-<hash of REQUIREMENTS>, and makes a
# virtual environment there from REQUIREMENTS (pinned in full) unless a
# complete one is already there. It also checks python3 and the jostle binary
# the tests run (JOSTLE_BIN, default target/debug/jostle, which `cargo test`
# builds), and exports JOSTLE_BIN.
pinned_venv() {
    local name=$1 req=$2 place=${3:-}
    local hash
    hash=$(sha256sum "$req" | cut -c1-16)
    venv=${place:-${XDG_CACHE_HOME:-$HOME/.cache}/jostle/$name-$hash}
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
}
