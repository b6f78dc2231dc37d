#!/usr/bin/env bash
# LAMMPS' own dense chute and jostle side by side, on this machine, in one
# run: particle-steps per second against N. Not part of the tests.
#
# The workload is LAMMPS' examples/pour: 3000 spheres poured and settled
# by LAMMPS itself (results/lammps/chute-pour.in, 25000 steps, once; the bed
# is kept in target/bench-lammps/), then that bed replicated nx × ny times
# in the periodic plane and run as a chute, gravity tilted 26° towards +x
# (results/lammps/chute.in): ~4–6 contacts per sphere, every sphere in
# contact at every step. LAMMPS runs it on 2 MPI ranks and on 1; jostle
# (cpu-grid) reads the same replicated bed (LAMMPS writes it as a dump;
# the converter below relabels LAMMPS' z-up axes as jostle's y-up ones)
# and runs the same model, `gran/hooke/history 2000 NULL 50 NULL 0.5 0`:
#   --normal hooke --stiffness 2000 --tangential history
#   --tangential-stiffness 571.43 (2/7 kn) --damping 50 --damping-form
#   per-mass --damping-mode always --tangential-damping 0 --friction 0.5
#   --dt 0.001 --density 1 --wall-material particles (fix wall/gran: the
#   pair's law against the plane) --periodic x,z,
# on both cores and on one thread. Each case is run REPEATS times (this
# machine's speed swings by ±30 % within minutes); the CSV has every run,
# the summary the median and range of each case and the ratios.
#
# Rates: LAMMPS' "Loop time" (the run loop, neighbour rebuilds included,
# the set-up before it not) and jostle's "wall time" (its run loop, the
# first sort and neighbour lists included: a little against jostle).
#
# Usage: scripts/bench-lammps-chute.sh [--quick]  (needs `cargo build
# --release`, Debian's lammps and openmpi-bin). Writes
# results/bench-lammps-chute.csv, .md and the plot (.png, .svg: `jostle
# bench plot`).
# BASELINE=path/to/an/older/jostle adds its runs (on both cores) beside
# the others, as "jostle-before": a before/after in the same run.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/jostle
[ -x "$bin" ] || { echo "bench-lammps-chute: build jostle first: cargo build --release" >&2; exit 2; }
command -v lmp > /dev/null && command -v mpirun > /dev/null ||
  { echo "bench-lammps-chute: needs LAMMPS and MPI: sudo apt-get install lammps openmpi-bin" >&2; exit 2; }
repeats=${REPEATS:-3}
# nx:steps, nx = ny: 3000, 147000 and 972000 spheres.
cases="1:4000 7:100 18:30"
single="1:4000 7:100"
if [ "${1:-}" = "--quick" ]; then repeats=1 cases="1:500 2:200" single="1:500"; fi
work=target/bench-lammps
mkdir -p "$work"
out=results/bench-lammps-chute.csv
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
lmp_mpi() { mpirun --allow-run-as-root --oversubscribe -np "$1" lmp "${@:2}" -screen none; }

if [ ! -s "$work/bed.data" ]; then
  echo "bench-lammps-chute: LAMMPS pours the bed (examples/pour, 25000 steps, ~20 s)"
  cp results/lammps/chute-pour.in "$work/"
  (cd "$work" && lmp_mpi 2 -in chute-pour.in -log pour.log)
fi
cp results/lammps/chute.in "$work/"

# The converter: LAMMPS' dump with z up becomes a dump with y up, by
# naming its columns and box rows (y ↔ z: a mirror image, the same flow).
to_jostle() {
  awk '
    /^ITEM: BOX BOUNDS/ { print "ITEM: BOX BOUNDS pp pp pp"; getline x; getline y; getline z; print x; print z; print y; next }
    /^ITEM: ATOMS/ { sub(/ x y z$/, " x z y"); print; next }
    { print }' "$1" > "$2"
}

cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)
commit=$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- src || echo "+changes")
version=$( (lmp -h 2>/dev/null || true) | grep "Large-scale" | head -1 | sed "s/.*Simulator - //; s/ - .*//")
echo "code,workers,n,steps,repeat,seconds,particle_steps_per_s,cpu,commit,date" > "$tmp/runs.csv"
row() { echo "$1,$2,$3,$4,$5,$6,$(awk -v n="$3" -v s="$4" -v t="$6" 'BEGIN { printf "%.4e", n * s / t }'),\"$cpu\",$commit,$(date -u +%FT%TZ)" >> "$tmp/runs.csv"; }

lammps() { # ranks nx steps repeat
  (cd "$work" && lmp_mpi "$1" -in chute.in -var nx "$2" -var ny "$2" -var steps "$3" -var dump 0 -log "run.log")
  local loop
  loop=$(grep "^Loop time" "$work/run.log" | tail -1)
  row "lammps $version" "$1 ranks" "$(echo "$loop" | awk '{print $(NF-1)}')" "$3" "$4" "$(echo "$loop" | awk '{print $4}')"
}

jostle() { # threads nx steps repeat [binary label]
  local side=$((20 * $2))
  RAYON_NUM_THREADS=$1 "${5:-$bin}" run --init "$tmp/bed-$2.dump" --engine cpu-grid --response dem -s "$3" \
    --normal hooke --stiffness 2000 --tangential history --tangential-stiffness 571.43 \
    --damping 50 --damping-form per-mass --damping-mode always --tangential-damping 0 \
    --friction 0.5 --dt 0.001 --density 1 --wall-material particles \
    --gravity 0.4383711,-0.8987940,0 --periodic x,z --domain "$side" \
    --out "$tmp/final.csv" > "$tmp/jostle.txt"
  local n secs
  n=$(grep -m1 "start" "$tmp/jostle.txt" | sed 's/.*N = //; s/[^0-9].*//')
  secs=$(grep -m1 "wall time" "$tmp/jostle.txt" | awk '{print $3}')
  row "${6:-jostle} cpu-grid" "$1 threads" "$n" "$3" "$4" "$secs"
}

for c in $cases; do
  nx=${c%%:*} steps=${c##*:}
  (cd "$work" && lmp_mpi 1 -in chute.in -var nx "$nx" -var ny "$nx" -var steps 0 -var dump 1 -log dump.log)
  to_jostle "$work/bed.dump" "$tmp/bed-$nx.dump"
  for r in $(seq "$repeats"); do
    echo "bench-lammps-chute: $((3000 * nx * nx)) spheres, $steps steps, run $r of $repeats"
    lammps 2 "$nx" "$steps" "$r"
    jostle 2 "$nx" "$steps" "$r"
    if [ -n "${BASELINE:-}" ]; then jostle 2 "$nx" "$steps" "$r" "$BASELINE" jostle-before; fi
    if [[ " $single " == *" $c "* ]]; then
      lammps 1 "$nx" "$steps" "$r"
      jostle 1 "$nx" "$steps" "$r"
    fi
  done
done
mv "$tmp/runs.csv" "$out.tmp" && mv "$out.tmp" "$out"

python3 - "$out" > results/bench-lammps-chute.md.tmp <<'EOF'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
cases = {}
for r in rows:
    cases.setdefault((int(r["n"]), r["workers"].split()[0]), {}).setdefault(r["code"].split()[0], []).append(float(r["particle_steps_per_s"]))
print(f"# LAMMPS' dense chute (examples/pour) and jostle cpu-grid side by side\n")
# The commit is in the CSV (and results/README.md): the guide's pages name none.
print(f"{rows[0]['cpu']}, {rows[0]['date'][:10]}; {rows[0]['code'] if rows[0]['code'].startswith('lammps') else ''}")
print("scripts/bench-lammps-chute.sh; particle-steps/s, median (min–max) of the runs.\n")
before = any("jostle-before" in c for c in cases.values())
print("| spheres | workers | LAMMPS | jostle | jostle / LAMMPS (median; min–max pairing) |" + (" jostle before | now / before |" if before else ""))
print("|---|---|---|---|---|" + ("---|---|" if before else ""))
f = lambda v: f"{statistics.median(v):.3g} ({min(v):.3g}–{max(v):.3g})"
for (n, w), codes in sorted(cases.items()):
    l, j, b = codes.get("lammps", []), codes.get("jostle", []), codes.get("jostle-before", [])
    if not l or not j:
        continue
    line = f"| {n} | {w} | {f(l)} | {f(j)} | {statistics.median(j) / statistics.median(l):.2f} ({min(j) / max(l):.2f}–{max(j) / min(l):.2f}) |"
    if before:
        line += f" {f(b)} | {statistics.median(j) / statistics.median(b):.2f} |" if b else " | |"
    print(line)
EOF
mv results/bench-lammps-chute.md.tmp results/bench-lammps-chute.md
cat results/bench-lammps-chute.md
# The plot: particle-steps/s against N, a line per code and worker count.
"$bin" bench plot "$out" --series code,workers --out results/bench-lammps-chute \
  --title "LAMMPS' dense chute and jostle cpu-grid — $cpu"
cp results/bench-lammps-chute.png docs/src/images/bench-lammps-chute.png  # the guide's copy
