#!/usr/bin/env bash
# Installs what jostle needs that a fresh Debian machine may lack, and says
# what it does. Safe to run again: it only installs what is missing.
#
#  - a Rust toolchain (cargo) must already be there: https://rustup.rs
#  - a Vulkan loader (libvulkan1) and a Vulkan driver. Where no driver is
#    installed (no GPU, or a GPU without its driver), it installs Mesa's
#    lavapipe (mesa-vulkan-drivers): a real Vulkan driver that runs on the
#    CPU, so every shader runs, only slower.
#  - with --test, also what the test suite drives the viewer with: Xvfb (a
#    virtual X display), xdotool (scripted key presses) and ImageMagick
#    (screenshots); and for the interop suite (scripts/interop.sh), LAMMPS
#    (Debian's lammps, whose read_dump and rerun must read jostle's dumps) and
#    Python's venv module (the suite's pinned tools come from PyPI).
#  - with --mpi (and with --test, whose suite runs the MPI tests): Open MPI
#    (openmpi-bin: mpirun; libopenmpi-dev: the headers and mpicc that the
#    `mpi` crate builds against) and libclang-dev (its bindgen reads mpi.h),
#    for `cargo build --release --features mpi`.
#  - with --web (and with --test, whose suite runs the browser test,
#    scripts/web-test.sh): Debian's Chromium, the headless browser the page
#    is tested in (WebGPU on its software adapter), and Node.js with npm,
#    which run the test's driver (playwright-core, from the npm registry).
set -euo pipefail
want_test_tools=0
want_mpi=0
want_web=0
for arg in "$@"; do
    case "$arg" in
        --test) want_test_tools=1; want_mpi=1; want_web=1 ;;
        --mpi) want_mpi=1 ;;
        --web) want_web=1 ;;
        *) printf 'setup: unknown option %s (use --test, --mpi or --web)\n' "$arg"; exit 2 ;;
    esac
done

say() { printf 'setup: %s\n' "$*"; }

if ! command -v cargo >/dev/null 2>&1; then
    say "cargo not found: install Rust first (https://rustup.rs), then run this again."
    exit 1
fi

as_root() {
    if [ "$(id -u)" -eq 0 ]; then "$@"
    elif command -v sudo >/dev/null 2>&1; then sudo "$@"
    else say "need root to run: $*"; exit 1
    fi
}

apt_updated=0
apt_install() {
    if ! command -v apt-get >/dev/null 2>&1; then
        say "no apt-get here: install $* with your package manager, then run this again."
        exit 1
    fi
    if [ "$apt_updated" -eq 0 ]; then
        say "apt-get update"
        as_root apt-get update -qq
        apt_updated=1
    fi
    say "installing: $*"
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
}

have_loader() { ldconfig -p 2>/dev/null | grep 'libvulkan\.so\.1' >/dev/null; }
# A driver counts when it can run here: lavapipe always can; a hardware
# driver (NVIDIA, AMD, Intel) only when a GPU device node exists.
have_driver() {
    local dirs="/usr/share/vulkan/icd.d /etc/vulkan/icd.d /usr/local/share/vulkan/icd.d"
    local d
    for d in $dirs; do
        compgen -G "$d/lvp_icd*.json" >/dev/null && return 0
    done
    if compgen -G "/dev/nvidia[0-9]*" >/dev/null || compgen -G "/dev/dri/renderD*" >/dev/null; then
        for d in $dirs; do
            compgen -G "$d/*.json" >/dev/null && return 0
        done
    fi
    return 1
}

if have_loader; then
    say "Vulkan loader: present"
else
    say "Vulkan loader: missing"
    apt_install libvulkan1
fi

if have_driver; then
    say "Vulkan driver: present"
else
    say "Vulkan driver: none found; installing Mesa's lavapipe (Vulkan on the CPU)"
    apt_install mesa-vulkan-drivers
fi
if [ "$want_test_tools" -eq 1 ]; then
    missing=()
    command -v Xvfb >/dev/null 2>&1 || missing+=(xvfb xauth)
    command -v xdotool >/dev/null 2>&1 || missing+=(xdotool)
    command -v import >/dev/null 2>&1 || missing+=(imagemagick)
    command -v lmp >/dev/null 2>&1 || missing+=(lammps)
    command -v python3 >/dev/null 2>&1 || missing+=(python3)
    if ! python3 -c 'import ensurepip, venv' >/dev/null 2>&1; then missing+=(python3-venv); fi
    if [ ${#missing[@]} -gt 0 ]; then
        say "test tools missing: ${missing[*]}"
        apt_install "${missing[@]}"
    else
        say "test tools (Xvfb, xdotool, ImageMagick, LAMMPS, python3 venv): present"
    fi
fi
if [ "$want_mpi" -eq 1 ]; then
    missing=()
    command -v mpirun >/dev/null 2>&1 || missing+=(openmpi-bin)
    # mpicc alone is no proof: openmpi-bin ships it without the headers.
    dpkg -s libopenmpi-dev >/dev/null 2>&1 || missing+=(libopenmpi-dev)
    dpkg -s libclang-dev >/dev/null 2>&1 || missing+=(libclang-dev)
    if [ ${#missing[@]} -gt 0 ]; then
        say "MPI build tools missing: ${missing[*]}"
        apt_install "${missing[@]}"
    else
        say "MPI (Open MPI, its headers, libclang for the mpi crate's bindgen): present"
    fi
fi
if [ "$want_web" -eq 1 ]; then
    missing=()
    command -v chromium >/dev/null 2>&1 || missing+=(chromium)
    command -v node >/dev/null 2>&1 || missing+=(nodejs)
    command -v npm >/dev/null 2>&1 || missing+=(npm)
    if [ ${#missing[@]} -gt 0 ]; then
        say "browser test tools missing: ${missing[*]}"
        apt_install "${missing[@]}"
    else
        say "browser test tools (Chromium, Node.js, npm): present"
    fi
fi
say "done"
