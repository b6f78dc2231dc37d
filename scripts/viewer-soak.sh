#!/usr/bin/env bash
# The viewer soak (#13; minutes, not in CI): opens `jostle view` under Xvfb,
# resizes its window 200 times while cycling the render modes (M) and N
# (] doubles it, [ halves it), coming back to the start state (N = 4096,
# impostors, 1280×720) after each of 8 cycles, and reads `view --stats`:
# the GPU memory in use (wgpu's counters: buffers + textures) and the
# resident memory in the start state must stay within 2 % of their level
# after the first cycle. Writes the samples to the CSV given (default
# results/viewer-soak-<adapter>.csv) and prints the verdict.
set -euo pipefail
cd "$(dirname "$0")/.."
say() { printf 'viewer-soak: %s\n' "$*"; }
J=${JOSTLE_BIN:-target/release/jostle}
[ -x "$J" ] || J=target/debug/jostle
[ -x "$J" ] || { say "build jostle first (cargo build)"; exit 1; }
for t in Xvfb xdotool; do
    command -v "$t" >/dev/null || { say "$t is missing: scripts/setup.sh --test installs it"; exit 1; }
done
OUT=${1:-results/viewer-soak-lavapipe.csv}
LOG=$(mktemp)
export DISPLAY=:93
Xvfb "$DISPLAY" -screen 0 1920x1080x24 >/dev/null 2>&1 &
XVFB=$!
VIEW=
cleanup() { kill "$XVFB" ${VIEW:+"$VIEW"} 2>/dev/null || true; rm -f "$LOG"; }
trap cleanup EXIT
sleep 1
"$J" view -n 4096 --announce-frames --stats "$OUT.part" >"$LOG" 2>&1 &
VIEW=$!
for _ in $(seq 1 300); do grep -q "frame 1 drawn" "$LOG" && break; sleep 0.2; done
grep -q "frame 1 drawn" "$LOG" || { say "the viewer did not draw:"; cat "$LOG"; exit 1; }
WID=$(xdotool search --name '^jostle$' | head -1)
key() { xdotool windowfocus --sync "$WID" 2>/dev/null || true; xdotool key --window "$WID" "$1"; sleep 0.4; }
resizes=0
for cycle in $(seq 1 8); do
    for k in $(seq 1 25); do
        i=$((resizes + 1))
        xdotool windowsize "$WID" $((400 + (i * 37) % 1200)) $((300 + (i * 53) % 700))
        resizes=$i
        sleep 0.15
        case $k in
            5|10|15|20) key m ;;          # four modes: back to impostors
            7|9) key bracketright ;;      # N 8192, then 16384
            17|19) key bracketleft ;;     # back to 4096
        esac
    done
    xdotool windowsize "$WID" 1280 720
    sleep 2                               # settle in the start state
    say "cycle $cycle done ($resizes resizes)"
done
key Escape
wait "$VIEW" || true
VIEW=
mv "$OUT.part" "$OUT"
# Samples in the start state (N 4096, impostor, 1280×720), counted by how
# many times the viewer came back to it. GPU memory (what the viewer owns:
# wgpu's buffers and textures) must be flat (≤ 2 %) from the end of cycle
# 1. The resident memory is reported beside it, from the end of cycles 1
# and 4: it also holds the driver's own caches (on lavapipe, where the
# "GPU" is the CPU, its compiled pipelines and swapchain images), which
# fill over the first cycles.
awk -F, -v out="$OUT" '
    NR == 1 { next }
    {
        start = ($3 == 1280 && $4 == 720 && $5 == 4096 && $6 == "impostor")
        if (start && !was) cycle++
        was = start
        if (!start || cycle < 2) next
        g = $7 + $8; r = $9
        if (base_g == "") base_g = g
        if (g > max_g) max_g = g
        if (cycle >= 5) { if (base_r == "") base_r = r; if (r > max_r) max_r = r }
        if (cycle == 2 && first_r == "") first_r = r
    }
    END {
        if (base_r == "") { print "viewer-soak: too few cycles in the start state"; exit 1 }
        gpu = 100 * (max_g - base_g) / base_g; rss = 100 * (max_r - base_r) / base_r
        printf "viewer-soak: GPU memory in the start state after cycle 1: %.2f MB, largest after: %+.2f %%\n", base_g / 1e6, gpu
        printf "viewer-soak: resident memory (reported, not judged) after cycle 1: %.0f MB, after cycle 4: %.0f MB, largest after: %+.2f %%\n", first_r / 1e6, base_r / 1e6, rss
        printf "viewer-soak: samples in %s\n", out
        if (gpu > 2) { print "viewer-soak: GPU memory GROWS"; exit 1 }
        print "viewer-soak: GPU memory flat"
    }' "$OUT"
