//! `jostle bench mpi`: a run over MPI processes against one process with
//! as many threads, on the dense chute bed (full model); an uneven heap
//! with the boxes cut by sphere counts and by volume; the halo traffic per
//! step, and from it a weak-scaling projection to 1024 processes under a
//! stated network model.
//!
//! The orchestrator (`bench_mpi`, run as a plain process) starts the
//! measured runs as child processes — `jostle bench mpi-rank` alone, or
//! under `mpirun -np P` — which print one JSON line each
//! ([`MpiRun`]). Every figure of one report comes from one invocation, on
//! one machine.

use std::path::Path;
use std::time::Duration;

use glam::{Vec3, Vec4};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::Error;
use crate::cpu::CpuGridEngine;
use crate::distributed::{Comm, Cuts, Distributed, Part};
use crate::sim::history::ContactHistory;
use crate::sim::{Engine, ParticleState, SimParams};

/// What `bench mpi` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum MpiWorkload {
    /// `bench chute`'s bed: dense, even, periodic in x and z, flowing.
    Chute,
    /// A quarter of a cone of spheres heaped in a corner of walls,
    /// settling: most of them near the walls, so boxes of equal volume
    /// hold very different counts.
    Heap,
}

/// The start of a workload of about `n` spheres.
pub fn workload(w: MpiWorkload, n: u32) -> (SimParams, ParticleState) {
    match w {
        MpiWorkload::Chute => {
            let (state, side) = super::chute::chute_bed(n, 2026);
            (super::chute::chute_params(side), state)
        }
        MpiWorkload::Heap => {
            // A quarter of a cone (height h, base radius 2h) in the corner
            // of the walls at x = −2h and z = −2h: heaped in a bin's
            // corner, its spheres crowd the walls, so boxes of equal
            // volume hold very different counts.
            let mut params = super::heap::heap_params(true);
            let r = params.radius;
            let spacing = 1.99 * r;
            // A quarter of a cone of height h and base radius 2h holds
            // (π/3) h³.
            let h = (3.0 * n as f32 * spacing.powi(3) / std::f32::consts::PI).cbrt();
            let base = 2.0 * h;
            params.wall_half_extent = base + r;
            let k = (base / spacing).ceil() as i32;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2026);
            let mut s = ParticleState::default();
            'fill: for j in 0..=(h / spacing) as i32 {
                let y = r + j as f32 * spacing;
                let reach = 2.0 * (h - y + r);
                for z in 0..=k {
                    for x in 0..=k {
                        let c = Vec3::new(x as f32, 0.0, z as f32) * spacing
                            + Vec3::new(-base, y, -base);
                        let (dx, dz) = (c.x + base, c.z + base);
                        if dx * dx + dz * dz > reach * reach {
                            continue;
                        }
                        let jitter = Vec3::new(rng.random_range(0.0..0.01), 0.0, 0.0) * r;
                        s.positions.push((c + jitter).extend(r));
                        s.velocities
                            .push(Vec4::new(0.0, 0.0, 0.0, params.mass_of(r)));
                        s.colours.push(Vec4::new(0.8, 0.6, 0.3, 0.0));
                        s.omegas.push(Vec4::ZERO);
                        if s.len() == n as usize {
                            break 'fill;
                        }
                    }
                }
            }
            (params, s)
        }
    }
}

/// One process's share of a measured run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RankRow {
    pub rank: usize,
    pub owned: u64,
    pub ghosts: u64,
    pub bytes_per_step: f64,
    pub messages_per_step: f64,
    /// Seconds in the engine's stages and in communication, over the
    /// timed steps.
    pub compute_s: f64,
    pub comm_s: f64,
    pub rebuilds: u64,
}

/// One measured run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MpiRun {
    pub workload: MpiWorkload,
    pub n: usize,
    pub processes: usize,
    pub threads: usize,
    /// "count", "volume", or "-" for one process.
    pub cuts: String,
    pub warmup: u32,
    pub steps: u32,
    pub seconds: f64,
    pub particle_steps_per_s: f64,
    pub colliding_mean: f64,
    pub ranks: Vec<RankRow>,
}

impl MpiRun {
    /// The row as the console and the report show it: scene, N,
    /// processes, threads, cuts, particle-steps/s, colliding per step,
    /// slowest / mean computation.
    pub fn cells(&self) -> [String; 8] {
        [
            format!("{:?}", self.workload).to_lowercase(),
            self.n.to_string(),
            self.processes.to_string(),
            self.threads.to_string(),
            self.cuts.clone(),
            format!("{:.4e}", self.particle_steps_per_s),
            format!("{:.0}", self.colliding_mean),
            format!("{:.3}", self.imbalance()),
        ]
    }

    /// The slowest process's computation time over the mean.
    pub fn imbalance(&self) -> f64 {
        let t: Vec<f64> = self.ranks.iter().map(|r| r.compute_s).collect();
        let mean = t.iter().sum::<f64>() / t.len().max(1) as f64;
        t.iter().copied().fold(0.0, f64::max) / mean.max(1e-12)
    }
}

/// One process of a run over `comm` (collective); rank 0 returns the row.
pub fn run_ranks<C: Comm>(
    comm: C,
    w: MpiWorkload,
    n: u32,
    warmup: u32,
    steps: u32,
    cuts: Cuts,
) -> Result<Option<MpiRun>, Error> {
    let (rank, size) = (comm.rank(), comm.size());
    let (params, start) = workload(w, n);
    let total = start.len();
    let part = Part::strided(&start, &ContactHistory::default(), rank, size);
    drop(start);
    let every = if cuts == Cuts::Count { 500 } else { 0 };
    let mut e = Distributed::new(comm, params, part, every, cuts)?;
    e.run(warmup)?;
    let before = e.traffic();
    let (seconds, stats) = super::timed(steps, |k| e.run(k))?;
    let colliding: u64 = stats.iter().map(|s| u64::from(s.colliding)).sum();
    // The timed steps' traffic, not the whole run's.
    let Some(got) = e.gather_traffic(&before) else {
        return Ok(None);
    };
    let per = |x: u64| x as f64 / f64::from(steps.max(1));
    let ranks = got
        .iter()
        .enumerate()
        .map(|(r, t)| RankRow {
            rank: r,
            owned: t.owned,
            ghosts: t.ghosts,
            bytes_per_step: per(t.bytes),
            messages_per_step: per(t.messages),
            compute_s: t.compute.as_secs_f64(),
            comm_s: t.comm.as_secs_f64(),
            rebuilds: t.rebuilds,
        })
        .collect();
    Ok(Some(MpiRun {
        workload: w,
        n: total,
        processes: size,
        threads: CpuGridEngine::threads(),
        cuts: match cuts {
            Cuts::Count => "count".into(),
            Cuts::Volume => "volume".into(),
        },
        warmup,
        steps,
        seconds,
        particle_steps_per_s: total as f64 * f64::from(steps) / seconds,
        colliding_mean: colliding as f64 / f64::from(steps.max(1)),
        ranks,
    }))
}

/// The same workload in one process: plain `cpu-grid`.
pub fn run_single(w: MpiWorkload, n: u32, warmup: u32, steps: u32) -> Result<MpiRun, Error> {
    let (params, start) = workload(w, n);
    let total = start.len();
    let mut e = CpuGridEngine::new(params, start)?;
    e.run(warmup)?;
    let (seconds, stats) = super::timed(steps, |k| e.run(k))?;
    let colliding: u64 = stats.iter().map(|s| u64::from(s.colliding)).sum();
    let compute: Duration = stats.iter().map(|s| s.integrate + s.detect).sum();
    Ok(MpiRun {
        workload: w,
        n: total,
        processes: 1,
        threads: CpuGridEngine::threads(),
        cuts: "-".into(),
        warmup,
        steps,
        seconds,
        particle_steps_per_s: total as f64 * f64::from(steps) / seconds,
        colliding_mean: colliding as f64 / f64::from(steps.max(1)),
        ranks: vec![RankRow {
            rank: 0,
            owned: total as u64,
            ghosts: 0,
            bytes_per_step: 0.0,
            messages_per_step: 0.0,
            compute_s: compute.as_secs_f64(),
            comm_s: 0.0,
            rebuilds: e.rebuilds(),
        }],
    })
}

/// A network: latency per message and bandwidth per process.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Network {
    pub name: &'static str,
    pub latency_s: f64,
    pub bytes_per_s: f64,
}

/// The two networks the projection is drawn for.
pub const NETWORKS: [Network; 2] = [
    Network {
        name: "InfiniBand HDR (1.5 µs, 12.5 GB/s)",
        latency_s: 1.5e-6,
        bytes_per_s: 12.5e9,
    },
    Network {
        name: "10 Gb Ethernet (20 µs, 1.25 GB/s)",
        latency_s: 20e-6,
        bytes_per_s: 1.25e9,
    },
];

/// Weak scaling of the chute from a measured run of 2 processes (each its
/// half of the bed, a slab with the other process on both sides through
/// the period): each process keeps its measured count and computation
/// time per step; at P ≥ 4 the bed (16 layers deep, so cut in x and z
/// only) is a grid of square tiles, each with 4 edge neighbours carrying
/// the halo and 4 corner ones carrying next to nothing. Per step a process
/// sends its halo bytes (the slab's two faces scaled to four faces of a
/// square tile of the same area: × 2·(side of the tile)/(side of the
/// slab)), 8 messages, and takes part in one sum over P processes
/// (⌈log₂ P⌉ latencies); the measured local cost of communication (packing,
/// rebuilds with their migration, over shared memory) stays. Efficiency:
/// time per step at 2 over time per step at P. A model — no contention,
/// no noise, perfect balance — not a measurement.
pub fn projection(two: &MpiRun, net: &Network, p: usize) -> f64 {
    let k = two.ranks.len() as f64;
    let mean = |f: &dyn Fn(&RankRow) -> f64| two.ranks.iter().map(f).sum::<f64>() / k;
    let steps = f64::from(two.steps.max(1));
    let compute = mean(&|r| r.compute_s) / steps;
    let local_comm = mean(&|r| r.comm_s) / steps;
    let bytes = mean(&|r| r.bytes_per_step);
    let msgs = mean(&|r| r.messages_per_step);
    let at = |p: usize, bytes: f64, msgs: f64| {
        compute
            + local_comm
            + msgs * net.latency_s
            + bytes / net.bytes_per_s
            + (p as f64).log2().ceil() * net.latency_s
    };
    let base = at(2, bytes, msgs);
    if p <= 2 {
        return 1.0;
    }
    // The slab's face spans the bed's side L; a tile of the same area
    // (L²/2) has side L/√2 and four faces: 4·(L/√2) / (2·L) = √2 × bytes.
    let tile_bytes = bytes * std::f64::consts::SQRT_2;
    // One neighbour at 2 processes, eight (four edges, four corners) on
    // the grid of tiles.
    base / at(p, tile_bytes, 8.0 * msgs)
}

/// The orchestrator's options.
pub struct BenchMpi<'a> {
    /// This binary (to start the measured runs).
    pub exe: &'a Path,
    pub n: u32,
    pub heap_n: u32,
    pub warmup: u32,
    pub steps: u32,
    /// Processes of the run compared with one process of as many threads.
    pub processes: usize,
}

/// Starts one measured run and reads its JSON line.
fn measured(
    o: &BenchMpi,
    args: &[String],
    processes: Option<usize>,
    threads: usize,
) -> Result<MpiRun, Error> {
    let mut c = match processes {
        Some(p) => {
            let mut c = std::process::Command::new("mpirun");
            c.args([
                "--oversubscribe",
                "--bind-to",
                "none",
                "-np",
                &p.to_string(),
            ])
            .arg(o.exe);
            c
        }
        None => std::process::Command::new(o.exe),
    };
    c.args(["bench", "mpi-rank"])
        .args(args)
        .env("RAYON_NUM_THREADS", threads.to_string())
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    let out = c.output().map_err(|e| {
        Error::invalid(format!(
            "cannot start {}: {e} (bench mpi needs Open MPI's mpirun: scripts/setup.sh --mpi)",
            if processes.is_some() {
                "mpirun"
            } else {
                "jostle"
            }
        ))
    })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().rev().find(|l| l.starts_with('{'));
    match (out.status.success(), line) {
        (true, Some(l)) => serde_json::from_str(l)
            .map_err(|e| Error::invalid(format!("bench mpi-rank printed {l:?}: {e}"))),
        _ => Err(Error::invalid(format!(
            "a measured run failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ))),
    }
}

/// Every run of the report, in order: the chute on one process of P
/// threads, on P processes of one thread; the heap on P processes cut by
/// counts and by volume.
pub fn bench_mpi(o: &BenchMpi, mut each: impl FnMut(&MpiRun)) -> Result<Vec<MpiRun>, Error> {
    let args = |w: &str, n: u32, cuts: &str| -> Vec<String> {
        [
            "--workload",
            w,
            "--n",
            &n.to_string(),
            "--warmup",
            &o.warmup.to_string(),
            "--steps",
            &o.steps.to_string(),
            "--cuts",
            cuts,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let p = o.processes;
    let mut runs = Vec::new();
    for (w, n, cuts, procs, threads) in [
        ("chute", o.n, "count", None, p),
        ("chute", o.n, "count", Some(p), 1),
        ("heap", o.heap_n, "count", Some(p), 1),
        ("heap", o.heap_n, "volume", Some(p), 1),
    ] {
        let run = measured(o, &args(w, n, cuts), procs, threads)?;
        each(&run);
        runs.push(run);
    }
    Ok(runs)
}

/// `bench mpi`'s CSV and Markdown, and its one-line result.
pub struct Report {
    pub csv: String,
    pub markdown: String,
    pub headline: String,
}

impl Report {
    /// From [`bench_mpi`]'s runs (in its order); `png` names the plot.
    pub fn of(runs: &[MpiRun], meta: &super::Meta, png: &str) -> Self {
        let (single, multi, balanced, volume) = (&runs[0], &runs[1], &runs[2], &runs[3]);
        let ratio = multi.particle_steps_per_s / single.particle_steps_per_s;
        let mut csv = String::from(
            "scene,n,processes,threads,cuts,warmup,steps,seconds,particle_steps_per_s,colliding_mean,\
         rank,owned,ghosts,bytes_per_step,messages_per_step,compute_s,comm_s,rebuilds,cpu,commit\n",
        );
        for r in runs {
            for k in &r.ranks {
                csv += &format!(
                    "{:?},{},{},{},{},{},{},{:.4},{:.6e},{:.1},{},{},{},{:.0},{:.2},{:.4},{:.4},{},\"{}\",{}\n",
                    r.workload,
                    r.n,
                    r.processes,
                    r.threads,
                    r.cuts,
                    r.warmup,
                    r.steps,
                    r.seconds,
                    r.particle_steps_per_s,
                    r.colliding_mean,
                    k.rank,
                    k.owned,
                    k.ghosts,
                    k.bytes_per_step,
                    k.messages_per_step,
                    k.compute_s,
                    k.comm_s,
                    k.rebuilds,
                    meta.cpu,
                    meta.commit
                );
            }
        }
        let sizes: Vec<usize> = (1..=10).map(|k| 1usize << k).collect();
        let mut md = format!(
            "# bench mpi\n\n{} · commit {} · {}\n\n\
         CPU figures only (no GPU is used). Every row below was measured in this one \
         invocation, on one machine of {} hardware threads: {} processes of one thread each \
         against one process of {} threads.\n\n\
         | scene | N | processes × threads | cuts | particle-steps/s | colliding / step | \
         slowest / mean computation |\n|---|---|---|---|---|---|---|\n",
            meta.cpu,
            meta.commit,
            meta.date,
            std::thread::available_parallelism().map_or(0, |n| n.get()),
            multi.processes,
            multi.processes
        );
        for r in runs {
            let c = r.cells();
            md += &format!(
                "| {} | {} | {} × {} | {} | {} | {} | {} |\n",
                c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
            );
        }
        md += &format!(
            "\n**Chute, {} processes × 1 thread over 1 × {}: {ratio:.3}×** the particle-steps/s \
         (the issue asks ≥ 0.9×).\n\n\
         **Heap**: cut by sphere counts (RCB) the slowest process computes {:.3}× the mean \
         (asked: within 1.2×); cut into equal volumes, {:.3}×.\n\n",
            multi.processes,
            single.threads,
            balanced.imbalance(),
            volume.imbalance()
        );
        md += "## Halo traffic per process per step (chute)\n\n| rank | spheres | ghosts | bytes \
           / step | messages / step | computation s | communication s |\n\
           |---|---|---|---|---|---|---|\n";
        for k in &multi.ranks {
            md += &format!(
                "| {} | {} | {} | {:.0} | {:.2} | {:.3} | {:.3} |\n",
                k.rank,
                k.owned,
                k.ghosts,
                k.bytes_per_step,
                k.messages_per_step,
                k.compute_s,
                k.comm_s
            );
        }
        md += &format!(
            "\nBytes and messages count everything a process sends: the ghosts' update after every \
         step, and at each rebuild ({} in {} steps) the migration and the new ghosts.\n\n\
         ## Weak-scaling projection (a model, not a measurement)\n\n{}\n\n\
         | processes | {} | {} |\n|---|---|---|\n",
            multi.ranks[0].rebuilds,
            multi.steps,
            "Each process keeps the measured run's spheres, computation time per step and local \
         communication cost (packing, rebuilds and migration over shared memory). At P ≥ 4 \
         the bed — 16 layers deep, so RCB cuts it in x and z only — is a grid of square \
         tiles: the halo of two faces measured on the slab of 2 processes becomes four faces \
         of a tile of the same area (×√2 bytes), sent in 8 messages (4 edge and 4 corner \
         neighbours), plus one sum over P processes each step (⌈log₂ P⌉ latencies). Time per \
         step = computation + local communication + messages × latency + bytes / bandwidth + \
         the sum; efficiency = time per step at 2 / time per step at P. It leaves out \
         contention, OS noise and imbalance: read it as an upper bound.",
            NETWORKS[0].name,
            NETWORKS[1].name
        );
        for &p in &sizes {
            md += &format!(
                "| {p} | {:.4} | {:.4} |\n",
                projection(multi, &NETWORKS[0], p),
                projection(multi, &NETWORKS[1], p)
            );
        }
        md += &format!("\n![projection]({}.png)\n", png);
        let headline = format!(
            "chute: {} × 1 over 1 × {}: {ratio:.3}×; heap slowest/mean: counts {:.3}, volume {:.3}",
            multi.processes,
            single.threads,
            balanced.imbalance(),
            volume.imbalance()
        );
        Report {
            csv,
            markdown: md,
            headline,
        }
    }
}

/// The projection against P, one line per network: `stem.png`, `.svg`.
pub fn plot_projection(two: &MpiRun, stem: &Path) -> Result<(), Error> {
    let sizes: Vec<usize> = (1..=10).map(|k| 1usize << k).collect();
    let series: Vec<super::report::Series> = NETWORKS
        .iter()
        .enumerate()
        .map(|(k, net)| {
            (
                net.name.to_string(),
                sizes
                    .iter()
                    .map(|&p| ((p as f64).log2(), projection(two, net, p)))
                    .collect(),
                super::report::PALETTE[k],
                true,
            )
        })
        .collect();
    super::report::plot(
        stem,
        &format!(
            "bench mpi: projected weak-scaling efficiency, chute, {} spheres per process",
            two.n / two.processes.max(1)
        ),
        super::report::Axes {
            x_label: "log2 of processes",
            y_label: "efficiency (time per step at 2 / at P)",
            log: false,
        },
        &series,
    )
}

/// One measured run of `bench mpi` (what `bench mpi-rank` does): under an
/// MPI launcher, this process's part of a run over every process (`Some`
/// on rank 0 only); otherwise a lone process's run. An error or a panic on
/// one process ends every process (`MPI_Abort`), naming its rank.
pub fn run_rank(
    w: MpiWorkload,
    n: u32,
    warmup: u32,
    steps: u32,
    cuts: Cuts,
) -> Result<Option<MpiRun>, Error> {
    if !crate::distributed::launched_by_mpi() {
        return run_single(w, n, warmup, steps).map(Some);
    }
    run_rank_over_mpi(w, n, warmup, steps, cuts)
}

#[cfg(feature = "mpi")]
fn run_rank_over_mpi(
    w: MpiWorkload,
    n: u32,
    warmup: u32,
    steps: u32,
    cuts: Cuts,
) -> Result<Option<MpiRun>, Error> {
    let Some((_universe, comm)) = crate::distributed::mpi::init() else {
        return Err(Error::invalid("MPI was initialised twice"));
    };
    // A panic must end every process (see `run_mpi::run` in the CLI).
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_ranks(&comm, w, n, warmup, steps, cuts)
    }));
    let Ok(run) = run else {
        eprintln!("jostle: error: rank {} panicked", Comm::rank(&comm));
        comm.abort(101)
    };
    match run {
        Ok(r) => Ok(r),
        Err(e) => {
            eprintln!("jostle: error: rank {}: {e}", Comm::rank(&comm));
            comm.abort(e.exit_code())
        }
    }
}

#[cfg(not(feature = "mpi"))]
fn run_rank_over_mpi(
    _: MpiWorkload,
    _: u32,
    _: u32,
    _: u32,
    _: Cuts,
) -> Result<Option<MpiRun>, Error> {
    Err(Error::invalid(
        "bench mpi-rank under mpirun needs a build with --features mpi",
    ))
}
