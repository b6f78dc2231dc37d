#!/bin/bash
# One jostle run over several nodes with Slurm: 4 nodes × 16 processes,
# each process running cpu-grid on 2 threads of its own.
#
#   sbatch examples/slurm/jostle.sbatch
#
# jostle must be built with MPI against the cluster's MPI (the module
# that provides mpicc), e.g.:
#   module load openmpi
#   cargo build --release --features mpi
#
# Rank 0 builds the start scene (or reads --init) and sends each process
# its part; rank 0 prints the summary and writes --out and the frames. Over
# srun, Slurm's PMI/PMIx starts the processes (jostle sees PMI_RANK or
# PMIX_RANK, and Open MPI's own variables, to know it runs over MPI).
#SBATCH --job-name=jostle-fall
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=16
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=jostle-%j.log

set -euo pipefail
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}

# 16 M spheres of the lattice scene falling onto the ground under the full
# DEM model; a frame every 2000 steps (one file, written by rank 0); the
# boxes cut again by sphere counts every 1000 steps.
srun --mpi=pmix ./target/release/jostle run \
    -n 16777216 -s 100000 --scene lattice \
    --response dem --normal hertz --youngs 5e6 --poisson 0.3 \
    --tangential history --rolling-friction 0.1 --dt 2e-5 \
    --balance-every 1000 \
    --save-every 2000 -o fall.dump --step-log steps.csv -q
