#!/bin/bash
# One jostle run over the GPUs of several nodes with Slurm: 2 nodes × 4
# GPUs, one process a GPU, each running gpu-grid on its part of the
# domain. Each process opens the GPU of its node its local rank picks
# (SLURM_LOCALID, or Open MPI's OMPI_COMM_WORLD_LOCAL_RANK, modulo the
# GPUs wgpu finds there); WGPU_ADAPTER_NAME overrides it.
#
#   sbatch examples/slurm/jostle-gpu.sbatch
#
# jostle must be built with MPI against the cluster's MPI, e.g.:
#   module load openmpi
#   cargo build --release --features mpi
#
# Rank 0 builds the start scene (or reads --init, or a --restart
# checkpoint a range of ids at a time) and sends each process its part;
# rank 0 prints the summary and writes --out; a .pvd is written in pieces,
# one a process.
#SBATCH --job-name=jostle-gpu
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=4
#SBATCH --gpus-per-node=4
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --output=jostle-gpu-%j.log

set -euo pipefail

# 8 M spheres of the chute-like lattice falling onto the ground under the
# full DEM model; a frame every 5000 steps in pieces; checkpoints every
# 20000 steps (restart with the same command and --restart run.ckpt).
srun --mpi=pmix ./target/release/jostle run --engine gpu-grid \
    -n 8388608 -s 100000 --scene lattice \
    --response dem --normal hertz --youngs 5e6 --poisson 0.3 \
    --tangential history --rolling-friction 0.1 --dt 2e-5 \
    --balance-every 1000 \
    --save-every 5000 -o fall.pvd \
    --checkpoint run.ckpt --checkpoint-every 20000 -q
