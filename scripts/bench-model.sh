#!/usr/bin/env bash
# The full DEM model's cost, side by side in one run on this machine:
# bench fall at 131072 spheres on cpu-grid with the current model and with
# the full one (hertz + Mindlin history + rolling + rotation), and LAMMPS
# (Debian's `lmp`, if installed) with the same full model on 2 MPI ranks
# (results/lammps/fall-full.in). Writes results/bench-fall-model.csv.
# Needs a release build (cargo build --release). Not part of the tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=target/release/jostle
out=results/bench-fall-model.csv
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$bin" bench fall --sizes 131072 --engines cpu-grid --model current -o "$tmp/current.csv"
"$bin" bench fall --sizes 131072 --engines cpu-grid --model full -o "$tmp/full.csv"
{
  head -1 "$tmp/current.csv"
  tail -n +2 "$tmp/current.csv"
  tail -n +2 "$tmp/full.csv"
} > "$tmp/all.csv"
if command -v lmp > /dev/null && command -v mpirun > /dev/null; then
  (cd "$tmp" && cp "$OLDPWD/results/lammps/fall-full.in" . &&
    mpirun --allow-run-as-root --oversubscribe -np 2 lmp -in fall-full.in -var steps 512 -log lmp.log -screen none)
  loop=$(grep "Loop time" "$tmp/lmp.log" | sed -n 2p)
  secs=$(echo "$loop" | awk '{print $4}')
  version=$( (lmp -h 2>/dev/null || true) | grep "Large-scale" | head -1 | sed "s/.*Simulator - //; s/ - .*//")
  rate=$(awk -v s="$secs" 'BEGIN { printf "%.4e", 512 * 131072 / s }')
  echo "lammps-2-ranks,full,131072,64x32x64,64,512,$secs,,$rate,2,,,,,\"ok\",\"LAMMPS $version, pair granular hertz/material + mindlin + rolling sds, mpirun -np 2\",\"$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)\",$(date -u +%FT%TZ),$(git rev-parse --short HEAD)" >> "$tmp/all.csv"
else
  echo "bench-model: LAMMPS (lmp, mpirun) not installed: its row is left out"
fi
mv "$tmp/all.csv" "$out"
echo "wrote $out"
