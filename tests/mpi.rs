//! `mpirun -np P jostle run …` (the `mpi` feature) against the same run in
//! one process: the same colliding count every step and positions within
//! the cross-engine tolerance, for `none` and `dem`, with and without
//! periodic boundaries and walls, for P = 1…4 (oversubscribed on small
//! machines), in scenes whose spheres cross the boxes' planes many times.
//! Debug builds check after every migration that each sphere is owned
//! exactly once. Also: frames saved from 2 processes read back; an error
//! on the processes ends the run with its message; a process killed
//! mid-run ends the whole run, non-zero, naming the rank, and leaves the
//! trajectory readable.
#![cfg(feature = "mpi")]

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use glam::Vec4;
use jostle::io::{StateCsvWriter, Trajectory, read_state_csv};
use jostle::sim::{ParticleState, Response, SimParams, Tolerance, compare_states};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `mpirun -np P jostle ARGS` in `dir`.
fn mpirun(dir: &Path, p: usize, args: &[&str]) -> Output {
    mpirun_command(dir, p, args)
        .output()
        .expect("mpirun (Open MPI: scripts/setup.sh --mpi installs it)")
}

/// `mpirun` under `timeout`: a run that hangs fails the test (exit 124)
/// instead of stalling the suite.
fn mpirun_command(dir: &Path, p: usize, args: &[&str]) -> Command {
    let mut c = Command::new("timeout");
    c.args([
        "--kill-after=10",
        "300",
        "mpirun",
        "--oversubscribe",
        "-np",
        &p.to_string(),
    ])
    .arg(env!("CARGO_BIN_EXE_jostle"))
    .args(args)
    .current_dir(dir)
    // As root (CI), Open MPI wants to be told twice.
    .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
    .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    // One thread a process: the comparison is about the decomposition.
    .env("RAYON_NUM_THREADS", "1");
    c
}

fn ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The per-step colliding counts of a `--step-log`.
fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

fn colliding(path: &Path) -> Vec<u32> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect()
}

/// Runs `args` in one process (`--engine cpu-grid`) and over P = 1…4
/// processes from `start`, and checks every step's count and the final
/// state. Returns the reference's mean colliding count.
fn agree(dir: &Path, start: &ParticleState, args: &[&str], params: &SimParams, steps: u32) -> f64 {
    agree_on(dir, start, args, params, steps, "cpu-grid", &[1, 2, 3, 4])
}

/// As [`agree`], each of the `processes` running `engine`. On `gpu-grid`
/// the counts may differ from `cpu-grid`'s in a tenth of the steps at
/// most (pairs within rounding of touching, as in the single-process
/// cross-engine tests); on `cpu-grid` every step's count is the same.
fn agree_on(
    dir: &Path,
    start: &ParticleState,
    args: &[&str],
    params: &SimParams,
    steps: u32,
    engine: &str,
    processes: &[usize],
) -> f64 {
    let init = dir.join("start.csv");
    StateCsvWriter::create(&init).unwrap().write(start).unwrap();
    let steps_s = steps.to_string();
    let common: Vec<&str> = [
        "run",
        "--init",
        "start.csv",
        "-s",
        &steps_s,
        "-q",
        "--balance-every",
        "40",
    ]
    .into_iter()
    .chain(args.iter().copied())
    .collect();
    let mut one = common.clone();
    one.extend([
        "--engine",
        "cpu-grid",
        "-o",
        "one.csv",
        "--step-log",
        "one.log",
    ]);
    ok(&common::jostle(dir, &one), "one process");
    let reference = read_state_csv(&dir.join("one.csv")).unwrap();
    let counts = colliding(&dir.join("one.log"));
    assert_eq!(counts.len(), steps as usize);
    let tol = Tolerance::for_response(steps, params.response()).with_period(params);
    for &p in processes {
        let mut many = common.clone();
        many.extend([
            "-o",
            "many.csv",
            "--step-log",
            "many.log",
            "--engine",
            engine,
        ]);
        let o = mpirun(dir, p, &many);
        ok(&o, &format!("{p} processes"));
        let log = String::from_utf8_lossy(&o.stdout);
        assert!(
            log.contains(&format!("{engine} over MPI: {p} processes")),
            "{log}"
        );
        let got = colliding(&dir.join("many.log"));
        if engine == "cpu-grid" {
            assert_eq!(got, counts, "P = {p}: colliding per step");
        } else {
            assert_eq!(got.len(), counts.len());
            let differing = got.iter().zip(&counts).filter(|(a, b)| a != b).count();
            assert!(
                differing <= counts.len() / 10,
                "P = {p}, {engine}: colliding counts differ in {differing} of {steps} steps"
            );
        }
        let state = read_state_csv(&dir.join("many.csv")).unwrap();
        let c = compare_states(&reference, &state, tol);
        assert!(c.agrees(), "P = {p}: {c:?}");
        // The spheres did cross between processes.
        let migrated = migrated(&log);
        assert!(
            p == 1 || migrated > 100,
            "P = {p}: {migrated} migrated\n{log}"
        );
    }
    counts.iter().map(|&c| f64::from(c)).sum::<f64>() / counts.len() as f64
}

/// The spheres that migrated between processes, summed over the summary's
/// per-rank rows.
fn migrated(summary: &str) -> u64 {
    summary
        .lines()
        .filter(|l| l.trim_start().starts_with("rank "))
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            w[w.len() - 2].parse::<u64>().unwrap()
        })
        .sum()
}

/// A gas: random positions, velocities of a few m/s in every direction.
fn gas(rng: &mut ChaCha8Rng, n: usize, side: f32) -> ParticleState {
    let mut s = common::random_state(rng, n, side, 0.02..0.05);
    for v in &mut s.velocities {
        *v = Vec4::new(
            rng.random_range(-3.0..3.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-3.0..3.0),
            0.0,
        );
    }
    s
}

/// A bed of spheres pressed a little into each other (contacts
/// everywhere, mild forces), sheared: vx grows with height, so layers
/// slide across the boxes' planes. Heavy spheres and a few hundred steps
/// stay far from the chaos where summation order alone parts two runs.
fn sheared_bed(rng: &mut ChaCha8Rng, nx: usize, ny: usize, nz: usize, r: f32) -> ParticleState {
    let mut s = ParticleState::default();
    let d = 2.0 * r * 0.995;
    for j in 0..ny {
        for k in 0..nz {
            for i in 0..nx {
                let x = (i as f32 - 0.5 * nx as f32 + 0.5) * d;
                let z = (k as f32 - 0.5 * nz as f32 + 0.5) * d;
                let y = r + j as f32 * d;
                s.positions.push(Vec4::new(x, y, z, r));
                s.velocities.push(Vec4::new(
                    4.0 * y + rng.random_range(-0.01..0.01),
                    0.0,
                    rng.random_range(-0.3..0.3),
                    0.0,
                ));
                s.colours.push(Vec4::ZERO);
                s.omegas.push(Vec4::ZERO);
            }
        }
    }
    s
}

#[test]
fn a_gas_without_contact_forces_agrees_on_every_process_count() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("mpi gas"));
    let start = gas(&mut rng, 2500, 1.2);
    let params = SimParams::default();
    let mean = agree(dir.path(), &start, &["--dt", "1e-3"], &params, 300);
    assert!(mean > 50.0, "{mean} colliding per step");
}

/// A periodic sheared bed under the full model (hertz, Mindlin history,
/// rolling resistance), seeded by `label`: the start, the options and
/// the parameters the comparison needs.
fn periodic_bed(label: &str) -> (ParticleState, Vec<String>, SimParams) {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed(label));
    let (nx, nz, r) = (24usize, 12usize, 0.02f32);
    let start = sheared_bed(&mut rng, nx, 6, nz, r);
    let (lx, lz) = (nx as f32 * 2.0 * r * 0.995, nz as f32 * 2.0 * r * 0.995);
    let domain = format!("{lx},{lz}");
    let args = [
        "--response",
        "dem",
        "--normal",
        "hertz",
        "--youngs",
        "5e6",
        "--poisson",
        "0.3",
        "--tangential",
        "history",
        "--friction",
        "0.5",
        "--rolling-friction",
        "0.1",
        "--density",
        "1000",
        "--dt",
        "2e-5",
        "--periodic",
        "x,z",
        "--domain",
        &domain,
    ]
    .map(String::from)
    .to_vec();
    let params = SimParams {
        response: Response::Dem.code(),
        periodic: jostle::sim::PERIODIC_X | jostle::sim::PERIODIC_Z,
        period: [lx, lz],
        ..SimParams::default()
    };
    (start, args, params)
}

#[test]
fn a_periodic_sheared_bed_under_the_full_dem_model_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let (start, args, params) = periodic_bed("mpi periodic bed");
    let mean = agree(dir.path(), &start, &strs(&args), &params, 300);
    assert!(mean > 1000.0, "{mean} colliding per step");
}

#[test]
fn a_bed_between_walls_under_dem_agrees() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("mpi walled bed"));
    let start = sheared_bed(&mut rng, 20, 5, 14, 0.02);
    let args = [
        "--response",
        "dem",
        "--tangential",
        "history",
        "--friction",
        "0.4",
        "--density",
        "1000",
        "--dt",
        "2e-5",
        "--walls",
        "0.4",
    ];
    let params = SimParams {
        response: Response::Dem.code(),
        ..SimParams::default()
    };
    let mean = agree(dir.path(), &start, &args, &params, 300);
    assert!(mean > 500.0, "{mean} colliding per step");
}

#[test]
fn a_gas_on_gpu_grid_per_process_agrees_with_one_cpu_process() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("mpi gpu gas"));
    let start = gas(&mut rng, 2500, 1.2);
    let params = SimParams::default();
    let args = ["--dt", "1e-3"];
    let mean = agree_on(
        dir.path(),
        &start,
        &args,
        &params,
        200,
        "gpu-grid",
        &[1, 2, 3],
    );
    assert!(mean > 50.0, "{mean} colliding per step");
}

#[test]
fn a_periodic_sheared_bed_on_gpu_grid_per_process_keeps_its_contact_history() {
    let dir = tempfile::tempdir().unwrap();
    let (start, args, params) = periodic_bed("mpi gpu periodic bed");
    let args = strs(&args);
    let mean = agree_on(dir.path(), &start, &args, &params, 300, "gpu-grid", &[2, 3]);
    assert!(mean > 1000.0, "{mean} colliding per step");
}

/// A frame's rows by id: (id, position, radius).
fn rows_by_id(f: &jostle::io::Frame) -> Vec<(i64, [f64; 3], f64)> {
    let ids: Vec<i64> = match f.attribute("id") {
        Some(jostle::io::Values::Int(v)) => v.clone(),
        other => panic!("ids: {other:?}"),
    };
    let radii = f.radii.clone().unwrap_or_default();
    let mut rows: Vec<(i64, [f64; 3], f64)> = ids
        .into_iter()
        .zip(f.positions.iter().copied())
        .zip(radii)
        .map(|((i, p), r)| (i, p, r))
        .collect();
    rows.sort_by_key(|r| r.0);
    rows
}

#[test]
fn dumps_and_xyz_from_processes_equal_one_process_frame_by_frame() {
    // `none`: positions do not depend on the order of any sum, so the
    // frames written in pieces by 3 processes must equal one process's.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = ["run", "-n", "3000", "-s", "60", "-q", "--save-every", "20"];
    for ext in ["dump", "xyz"] {
        let many = format!("many.{ext}");
        let one = format!("one.{ext}");
        let mut a = args.to_vec();
        a.extend(["-o", &many]);
        ok(&mpirun(d, 3, &a), &many);
        let mut b = args.to_vec();
        b.extend(["-o", &one, "--engine", "cpu-grid"]);
        ok(&common::jostle(d, &b), &one);
        let info = common::jostle(d, &["info", &many]);
        ok(&info, "info");
        let text = String::from_utf8_lossy(&info.stdout);
        assert!(
            text.contains("frames      4") && text.contains("particles   3000"),
            "{text}"
        );
        let (tm, to) = (
            Trajectory::open(&d.join(&many), None).unwrap(),
            Trajectory::open(&d.join(&one), None).unwrap(),
        );
        assert_eq!(tm.wait_indexed(true), 4);
        for k in 0..4 {
            let (fm, fo) = (tm.read(k).unwrap(), to.read(k).unwrap());
            assert_eq!(fm.timestep, Some(20 * k as i64), "{ext} frame {k}");
            assert_eq!(fm.timestep, fo.timestep);
            assert_eq!(fm.bbox, fo.bbox, "{ext} frame {k}: the box");
            assert_eq!(rows_by_id(&fm), rows_by_id(&fo), "{ext} frame {k}");
        }
    }
}

#[test]
fn a_final_state_in_pieces_from_three_processes_is_one_process_state() {
    // `none`: positions do not depend on the order of any sum.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = ["run", "-n", "3000", "-s", "40", "-q"];
    let mut one = args.to_vec();
    one.extend(["-o", "one.vtu", "--engine", "cpu-grid"]);
    ok(&common::jostle(d, &one), "one process");
    let reference = jostle::io::read_frame(&d.join("one.vtu"), None, 0).unwrap();
    for (name, ext) in [("many.pvtu", "vtu"), ("many.pvtp", "vtp")] {
        let mut a = args.to_vec();
        a.extend(["-o", name]);
        let o = mpirun(d, 3, &a);
        ok(&o, name);
        for r in 0..3 {
            let piece = d.join(format!("many/many_p{r}.{ext}"));
            assert!(piece.is_file(), "{}", piece.display());
        }
        let f = jostle::io::read_frame(&d.join(name), None, 0).unwrap();
        assert_eq!(f.len(), 3000, "{name}");
        assert_eq!(f.timestep, Some(40));
        assert_eq!(rows_by_id(&f), rows_by_id(&reference), "{name}");
    }
}

#[test]
fn an_error_on_the_processes_ends_the_run_with_its_message() {
    let dir = tempfile::tempdir().unwrap();
    let o = mpirun(
        dir.path(),
        2,
        &["run", "-n", "100", "-s", "5", "--engine", "gpu-brute"],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--engine gpu-brute is not distributed"),
        "{err}"
    );
    let o = mpirun(
        dir.path(),
        3,
        &["run", "-n", "100", "-s", "5", "--radius", "-1"],
    );
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    ); // A malformed start file: rank 0 alone reads it, says why once, and
    // every process ends with its code.
    std::fs::write(
        dir.path().join("bad.csv"),
        "x,y,z,r\n0,1,0,0.1\n0,oops,0,0.1\n",
    )
    .unwrap();
    let o = mpirun(
        dir.path(),
        3,
        &["run", "--init", "bad.csv", "-s", "5", "-o", "out.csv"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.matches("bad.csv").count(), 1, "{err}");
    assert!(!err.contains("rank"), "{err}");
    assert!(!dir.path().join("out.csv").exists());
}

#[test]
fn a_killed_process_ends_the_whole_run_and_the_frames_stay_readable() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = mpirun_command(
        dir.path(),
        3,
        &[
            "run",
            "-n",
            "5000",
            "-s",
            "40000",
            "-q",
            "--save-every",
            "10",
            "-o",
            "t.xyz",
        ],
    )
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let traj = dir.path().join("t.xyz");
    wait_for_bytes(&mut child, &traj, 3 * 5000 * 40);
    let (status, err) = signal_ranks(&mut child, &[1], "-KILL");
    assert!(!status.success(), "{status}");
    assert!(err.contains("rank 1"), "{err}");
    let t = Trajectory::open(&traj, None).unwrap();
    let frames = t.wait_indexed(true);
    assert!(frames >= 2, "{frames} frames");
    for k in 0..frames {
        assert_eq!(t.read(k).unwrap().len(), 5000, "frame {k}");
    }
}

/// Waits (2 minutes at most) until `path` holds `bytes`; fails, with the
/// run's errors, if the run ends first.
fn wait_for_bytes(child: &mut std::process::Child, path: &Path, bytes: u64) {
    let t0 = Instant::now();
    while std::fs::metadata(path).map_or(0, |m| m.len()) < bytes {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "{} stays short",
            path.display()
        );
        if child.try_wait().unwrap().is_some() {
            let mut err = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
            panic!("the run ended early: {err}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Sends `signal` (a `kill` option) to the processes of `ranks`, then
/// waits (a minute at most: a hang fails) for mpirun: its status and
/// stderr.
fn signal_ranks(
    child: &mut std::process::Child,
    ranks: &[usize],
    signal: &str,
) -> (std::process::ExitStatus, String) {
    for &rank in ranks {
        let pid = rank_pid(child.id(), rank).expect("the rank's process");
        Command::new("kill")
            .args([signal, &pid.to_string()])
            .status()
            .unwrap();
    }
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the run hangs after {signal}"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    (status, err)
}

/// The process of rank `rank` among the descendants of `mpirun` (the
/// `timeout` that runs it).
fn rank_pid(mpirun: u32, rank: usize) -> Option<u32> {
    let want = format!("OMPI_COMM_WORLD_RANK={rank}");
    let parent = |pid: u32| -> Option<u32> {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        stat.rsplit(')')
            .next()?
            .split_whitespace()
            .nth(1)?
            .parse()
            .ok()
    };
    std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
        let pid: u32 = e.file_name().to_str()?.parse().ok()?;
        let env = std::fs::read(format!("/proc/{pid}/environ")).ok()?;
        let has = env.split(|&b| b == 0).any(|v| v == want.as_bytes());
        let mut p = pid;
        let mut under = false;
        for _ in 0..4 {
            match parent(p) {
                Some(q) if q == mpirun => {
                    under = true;
                    break;
                }
                Some(q) if q > 1 => p = q,
                _ => break,
            }
        }
        (has && under).then_some(pid)
    })
}

#[test]
fn a_pvd_from_three_processes_is_written_in_pieces_and_reads_back_whole() {
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &str| {
        let o = mpirun(
            dir.path(),
            3,
            &[
                "run",
                "-n",
                "3000",
                "-s",
                "40",
                "-q",
                "--save-every",
                "20",
                "-o",
                out,
            ],
        );
        ok(&o, out);
    };
    run("t.pvd");
    run("t.dump");
    // One .vtp a process and a .pvtp over them, per frame.
    for k in 0..3 {
        for p in 0..3 {
            assert!(dir.path().join(format!("t/t_{k:06}_p{p}.vtp")).is_file());
        }
        assert!(dir.path().join(format!("t/t_{k:06}.pvtp")).is_file());
    }
    let info = common::jostle(dir.path(), &["info", "t.pvd"]);
    ok(&info, "info");
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(
        text.contains("frames      3") && text.contains("particles   3000"),
        "{text}"
    );
    // The same frames as the gathered dump, sphere by sphere.
    let (pieces, whole) = (
        Trajectory::open(&dir.path().join("t.pvd"), None).unwrap(),
        Trajectory::open(&dir.path().join("t.dump"), None).unwrap(),
    );
    assert_eq!(pieces.wait_indexed(true), 3);
    for k in 0..3 {
        let (a, b) = (
            rows_by_id(&pieces.read(k).unwrap()),
            rows_by_id(&whole.read(k).unwrap()),
        );
        assert_eq!(a.len(), 3000);
        assert!(
            a.iter().enumerate().all(|(i, r)| r.0 == i as i64 + 1),
            "ids 1..N once each"
        );
        for (x, y) in a.iter().zip(&b) {
            for d in 0..3 {
                assert!(
                    (x.1[d] - y.1[d]).abs() <= 1e-6 * (1.0 + y.1[d].abs()),
                    "frame {k}: {x:?} {y:?}"
                );
            }
        }
    }
}

/// The walled bed's model for the checkpoint tests: history, friction,
/// rolling resistance, walls.
const WALLED_MODEL: [&str; 14] = [
    "--response",
    "dem",
    "--tangential",
    "history",
    "--friction",
    "0.4",
    "--rolling-friction",
    "0.1",
    "--density",
    "1000",
    "--dt",
    "2e-5",
    "--walls",
    "0.4",
];

/// A sheared bed seeded by `label`, written to `d/start.csv`.
fn walled_bed_start(d: &Path, label: &str) {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed(label));
    let start = sheared_bed(&mut rng, 20, 5, 12, 0.02);
    StateCsvWriter::create(d.join("start.csv"))
        .unwrap()
        .write(&start)
        .unwrap();
}

#[test]
fn a_checkpoint_over_mpi_restarts_on_any_number_of_processes_or_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    walled_bed_start(d, "mpi checkpoint");
    let with = |extra: &[&str]| -> Vec<String> {
        extra
            .iter()
            .chain(&WALLED_MODEL)
            .map(|s| s.to_string())
            .collect()
    };
    // 300 steps straight through on 2 processes, checkpoints every 150.
    let a = with(&[
        "run",
        "--init",
        "start.csv",
        "-s",
        "300",
        "-q",
        "-o",
        "a.csv",
        "--checkpoint",
        "a.ckpt",
        "--checkpoint-every",
        "150",
    ]);
    ok(&mpirun(d, 2, &strs(&a)), "straight");
    // 150 steps, then the checkpoint restarted on 3 processes, and on one.
    let half = with(&[
        "run",
        "--init",
        "start.csv",
        "-s",
        "150",
        "-q",
        "-o",
        "h.csv",
        "--checkpoint",
        "h.ckpt",
    ]);
    ok(&mpirun(d, 2, &strs(&half)), "first half");
    // The checkpoint, streamed to rank 0 a range of ids at a time, holds
    // the state that -o gathered at the same step, bit for bit, and the
    // contacts' history.
    let c = jostle::io::Checkpoint::read(&d.join("h.ckpt")).unwrap();
    let gathered = read_state_csv(&d.join("h.csv")).unwrap();
    assert_eq!(c.state.positions, gathered.positions);
    // (The CSV keeps no mass: velocities by their xyz.)
    let xyz = |v: &[Vec4]| v.iter().map(|x| x.truncate()).collect::<Vec<_>>();
    assert_eq!(xyz(&c.state.velocities), xyz(&gathered.velocities));
    assert_eq!(xyz(&c.state.omegas), xyz(&gathered.omegas));
    let contacts = c.history.ids.iter().filter(|&&i| i != u32::MAX).count();
    assert!(
        contacts > c.state.len(),
        "{contacts} contacts in the checkpoint"
    );
    let info = common::jostle(d, &["info", "h.ckpt"]);
    ok(&info, "info");
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(
        text.contains("processes over MPI") && text.contains("150"),
        "{text}"
    );
    let o = mpirun(
        d,
        3,
        &[
            "run",
            "--restart",
            "h.ckpt",
            "-s",
            "150",
            "-q",
            "-o",
            "b.csv",
        ],
    );
    ok(&o, "restart over 3");
    assert!(String::from_utf8_lossy(&o.stdout).contains("after step 150"));
    ok(
        &common::jostle(
            d,
            &[
                "run",
                "--restart",
                "h.ckpt",
                "-s",
                "150",
                "-q",
                "-o",
                "c.csv",
                "--engine",
                "cpu-grid",
            ],
        ),
        "restart in one process",
    );
    let params = SimParams {
        response: Response::Dem.code(),
        ..SimParams::default()
    };
    let tol = Tolerance::for_response(300, params.response());
    let reference = read_state_csv(&d.join("a.csv")).unwrap();
    for f in ["b.csv", "c.csv"] {
        let c = compare_states(&reference, &read_state_csv(&d.join(f)).unwrap(), tol);
        assert!(c.agrees(), "{f}: {c:?}");
    }
    // Scene options cannot be changed at a restart.
    let o = mpirun(
        d,
        2,
        &["run", "--restart", "h.ckpt", "-s", "5", "--dt", "1e-5"],
    );
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn a_checkpoint_of_gpu_grid_processes_names_partners_globally_and_restarts_anywhere() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    walled_bed_start(d, "mpi gpu checkpoint");
    let with = |extra: &[&str]| -> Vec<String> {
        extra
            .iter()
            .chain(&WALLED_MODEL)
            .chain(&["-q"])
            .map(|s| s.to_string())
            .collect()
    };
    let init = ["run", "--init", "start.csv"];
    let a = with(&[&init[..], &["-s", "300", "-o", "a.csv"]].concat());
    ok(&mpirun(d, 2, &strs(&a)), "straight on cpu-grid");
    let half = with(
        &[
            &init[..],
            &[
                "-s",
                "150",
                "-o",
                "h.csv",
                "--checkpoint",
                "h.ckpt",
                "--engine",
                "gpu-grid",
            ],
        ]
        .concat(),
    );
    ok(&mpirun(d, 2, &strs(&half)), "first half on gpu-grid");
    // The tables name partners by global id: every contact is listed by
    // both of its spheres, whichever process held them.
    let c = jostle::io::Checkpoint::read(&d.join("h.ckpt")).unwrap();
    let (n, k) = (c.state.len(), c.history.slots);
    let partners = |i: usize| {
        c.history.ids[i * k..(i + 1) * k]
            .iter()
            .copied()
            .filter(|&j| (j as usize) < n)
            .collect::<Vec<u32>>()
    };
    let mut contacts = 0;
    for i in 0..n {
        for j in partners(i) {
            contacts += 1;
            assert!(
                partners(j as usize).contains(&(i as u32)),
                "sphere {i} lists {j}, which does not list it"
            );
        }
    }
    assert!(contacts > n, "{contacts} sphere contacts in the checkpoint");
    let info = common::jostle(d, &["info", "h.ckpt"]);
    assert!(
        String::from_utf8_lossy(&info.stdout).contains("gpu-grid"),
        "{info:?}"
    );
    let go_on = |engine: &str, out: &str| -> Vec<String> {
        [
            "run",
            "--restart",
            "h.ckpt",
            "-s",
            "150",
            "-q",
            "-o",
            out,
            "--engine",
            engine,
        ]
        .map(String::from)
        .to_vec()
    };
    ok(
        &mpirun(d, 2, &strs(&go_on("gpu-grid", "g.csv"))),
        "restart on gpu-grid",
    );
    ok(
        &common::jostle(d, &strs(&go_on("cpu-grid", "c.csv"))),
        "restart in one cpu-grid process",
    );
    let tol = Tolerance::for_response(300, Response::Dem);
    let reference = read_state_csv(&d.join("a.csv")).unwrap();
    for f in ["g.csv", "c.csv"] {
        let c = compare_states(&reference, &read_state_csv(&d.join(f)).unwrap(), tol);
        assert!(c.agrees(), "{f}: {c:?}");
    }
}

#[test]
fn sigterm_to_the_processes_stops_them_at_one_step_with_state_and_checkpoint() {
    // What Slurm's scancel does: SIGTERM to every process of the run.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut child = mpirun_command(
        d,
        2,
        &[
            "run",
            "-n",
            "5000",
            "-s",
            "40000",
            "-q",
            "--save-every",
            "10",
            "-o",
            "t.dump",
            "--checkpoint",
            "t.ckpt",
        ],
    )
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    wait_for_bytes(&mut child, &d.join("t.dump"), 2 * 5000 * 40);
    let (status, err) = signal_ranks(&mut child, &[0, 1], "-TERM");
    assert_eq!(status.code(), Some(143), "{err}");
    assert_eq!(err.matches("interrupted by SIGTERM").count(), 1, "{err}");
    // The checkpoint is of the step the frames end at, and goes on.
    let info = common::jostle(d, &["info", "t.ckpt"]);
    ok(&info, "info");
    let t = Trajectory::open(&d.join("t.dump"), None).unwrap();
    let frames = t.wait_indexed(true);
    let last = t.read(frames - 1).unwrap();
    assert_eq!(last.len(), 5000);
    let step = last.timestep.unwrap();
    assert!(
        String::from_utf8_lossy(&info.stdout).contains(&step.to_string()),
        "the checkpoint is not of step {step}"
    );
    let o = mpirun(
        d,
        2,
        &[
            "run",
            "--restart",
            "t.ckpt",
            "-s",
            "10",
            "-q",
            "-o",
            "u.csv",
        ],
    );
    ok(&o, "restart");
}

#[test]
fn bench_mpi_quick_writes_its_report() {
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_jostle"))
        .args(["bench", "mpi", "--quick", "-o", "b.csv"])
        .current_dir(dir.path())
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .unwrap();
    ok(&o, "bench mpi --quick");
    let csv = std::fs::read_to_string(dir.path().join("b.csv")).unwrap();
    // Four runs: the chute on 1 and on 2 processes (one row a process),
    // the heap cut two ways on 2.
    assert_eq!(csv.lines().count(), 1 + 1 + 2 + 2 + 2, "{csv}");
    let md = std::fs::read_to_string(dir.path().join("b.md")).unwrap();
    assert!(
        md.contains("Weak-scaling projection") && md.contains("| 1024 |"),
        "{md}"
    );
    for ext in ["png", "svg"] {
        assert!(
            dir.path()
                .join(format!("b.{ext}"))
                .metadata()
                .unwrap()
                .len()
                > 1000
        );
    }
}

#[test]
fn a_sphere_that_flies_past_the_neighbouring_boxes_in_one_step_migrates() {
    // A gas stretched along x, so the boxes are slabs; one sphere crosses
    // every slab in a single step, to a box that is no neighbour of its own.
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("mpi far flight"));
    let mut start = gas(&mut rng, 2000, 1.0);
    for p in &mut start.positions {
        p.x *= 8.0;
    }
    start.positions[0].x = -3.9;
    start.velocities[0].x = 8000.0;
    let params = SimParams::default();
    agree(dir.path(), &start, &["--dt", "1e-3"], &params, 30);
}

/// The pour scene over 1…3 processes (rank 0 places each batch among the
/// spheres gathered from every process near the region) against one
/// process: the same count every step and positions within tolerance
/// over 1400 steps (three batches, contacts from step ~960 on; a heap's
/// contacts turn chaotic near step 1850, where the processes' different
/// summation orders first flip a contact, so the comparison stops short
/// of that), the spheres inserted by then, and a checkpoint halfway
/// restarted on 3 processes and on one goes on to the same pour.
#[test]
fn a_pour_over_the_processes_inserts_as_one_process_and_restarts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let seed = (common::fresh_seed("mpi pour") % 1_000_000).to_string();
    let pour: Vec<&str> = vec![
        "--scene",
        "pour",
        "-n",
        "800",
        "--pour-rate",
        "150",
        "--pour-width",
        "1",
        "--radius",
        "0.05",
        "--dt",
        "5e-4",
        "--response",
        "dem",
        "--normal",
        "hertz",
        "--youngs",
        "2e5",
        "--poisson",
        "0.3",
        "--tangential",
        "history",
        "--rolling-friction",
        "0.1",
        "--density",
        "1000",
        "--seed",
        &seed,
        "-q",
    ];
    let run = |steps: &str, extra: &[&str]| -> Vec<String> {
        ["run", "-s", steps]
            .iter()
            .chain(&pour)
            .chain(extra)
            .map(|s| s.to_string())
            .collect()
    };
    let one = run(
        "1400",
        &[
            "--engine",
            "cpu-grid",
            "-o",
            "one.csv",
            "--step-log",
            "one.log",
        ],
    );
    ok(&common::jostle(d, &strs(&one)), "one process");
    let reference = read_state_csv(&d.join("one.csv")).unwrap();
    // Batches of 48 (150/s) at steps 0, 639 and 1278.
    assert_eq!(reference.len(), 144, "spheres poured in one process");
    let counts = colliding(&d.join("one.log"));
    assert!(counts.iter().map(|&c| u64::from(c)).sum::<u64>() > 2000);
    let params = SimParams {
        response: Response::Dem.code(),
        ..SimParams::default()
    };
    let tol = Tolerance::for_response(1400, params.response());
    for p in 1..=3 {
        let many = run(
            "1400",
            &[
                "--balance-every",
                "200",
                "-o",
                "many.csv",
                "--step-log",
                "many.log",
            ],
        );
        let o = mpirun(d, p, &strs(&many));
        ok(&o, &format!("{p} processes"));
        let log = String::from_utf8_lossy(&o.stdout);
        assert!(log.contains("144 of 800 spheres inserted"), "{log}");
        assert_eq!(
            colliding(&d.join("many.log")),
            counts,
            "P = {p}: colliding per step"
        );
        let c = compare_states(
            &reference,
            &read_state_csv(&d.join("many.csv")).unwrap(),
            tol,
        );
        assert!(c.agrees(), "P = {p}: {c:?}");
    }
    // Halfway on 2 processes, then on 3, and in one process.
    let half = run("700", &["-o", "h.csv", "--checkpoint", "h.ckpt"]);
    ok(&mpirun(d, 2, &strs(&half)), "first half");
    let info = common::jostle(d, &["info", "h.ckpt"]);
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(text.contains("pour"), "{text}");
    let go_on = |engine: &[&str], out: &str| -> Vec<String> {
        ["run", "--restart", "h.ckpt", "-s", "700", "-q", "-o", out]
            .iter()
            .chain(engine)
            .map(|s| s.to_string())
            .collect()
    };
    ok(&mpirun(d, 3, &strs(&go_on(&[], "b.csv"))), "restart over 3");
    ok(
        &common::jostle(d, &strs(&go_on(&["--engine", "cpu-grid"], "c.csv"))),
        "restart in one process",
    );
    for f in ["b.csv", "c.csv"] {
        let s = read_state_csv(&d.join(f)).unwrap();
        assert_eq!(s.len(), 144, "{f}: the pour went on after the restart");
        let c = compare_states(&reference, &s, tol);
        assert!(c.agrees(), "{f}: {c:?}");
    }
}

/// A process that owns no sphere still takes part in a checkpoint (its
/// ranges are empty), and the file, with its contacts' history, restarts.
#[test]
fn a_checkpoint_with_processes_that_own_no_sphere_restarts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Two spheres meeting in the air, each on its own process and the
    // third process owning none: one contact, held for the 10 steps.
    let mut start = ParticleState::default();
    let params = SimParams::default();
    for (x, vx) in [(-0.0245f32, 0.1f32), (0.0245, -0.1)] {
        start.positions.push(Vec4::new(x, 0.5, 0.0, 0.025));
        start
            .velocities
            .push(Vec4::new(vx, 0.0, 0.0, params.mass_of(0.025)));
        start.colours.push(Vec4::ZERO);
        start.omegas.push(Vec4::ZERO);
    }
    StateCsvWriter::create(d.join("two.csv"))
        .unwrap()
        .write(&start)
        .unwrap();
    let model = ["--response", "dem", "--tangential", "history", "-q"];
    let mut first: Vec<&str> = vec![
        "run",
        "--init",
        "two.csv",
        "-s",
        "10",
        "--dt",
        "1e-6",
        "--checkpoint",
        "t.ckpt",
    ];
    first.extend(model);
    ok(&mpirun(d, 3, &first), "three processes, two spheres");
    let c = jostle::io::Checkpoint::read(&d.join("t.ckpt")).unwrap();
    assert_eq!(c.state.len(), 2);
    // Each sphere's table names the other.
    let k = c.history.slots;
    assert_eq!(
        (c.history.ids[0], c.history.ids[k]),
        (1, 0),
        "{:?}",
        c.history.ids
    );
    let o = mpirun(d, 3, &["run", "--restart", "t.ckpt", "-s", "5", "-q"]);
    ok(&o, "restart on three");
}

/// A bed in a shaking box on a turning dome under a servo lid
/// (`[[walls]]` of three shapes, every kind of motion) over MPI: on one
/// process the same bits as without MPI (the walls at the run's time
/// across the processes' rebuilds, the loads summed, the servo moved as
/// one process moves it); on three the same colliding count each step
/// (a tenth of the steps may differ by rounding), positions within the
/// cross-engine tolerance and each wall's force and torque, summed over
/// the processes, within 10⁻³ of its largest; and a checkpoint of two
/// processes goes on on three with the servo where it stood.
#[test]
fn walls_that_move_shake_and_servo_over_the_processes_agree_with_one_process() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("box.toml"), WALLED_BOX).unwrap();
    let run = |label: &str, p: Option<usize>, args: &[&str]| {
        let full: Vec<&str> = [
            "run",
            "box.toml",
            "-e",
            "cpu-grid",
            "-q",
            "--wall-forces-every",
            "100",
            "--balance-every",
            "40",
        ]
        .into_iter()
        .chain(args.iter().copied())
        .collect();
        let o = match p {
            Some(p) => mpirun(d, p, &full),
            None => common::jostle(d, &full),
        };
        ok(&o, label);
        String::from_utf8_lossy(&o.stdout).to_string()
    };
    // `steps` steps, the state, wall forces and step log as `name`.*.
    let outputs = |name: &str, steps: u32| -> Vec<String> {
        [
            "-s".to_string(),
            steps.to_string(),
            "-o".into(),
            format!("{name}.csv"),
            "--wall-forces".into(),
            format!("{name}-w.csv"),
            "--step-log".into(),
            format!("{name}.log"),
        ]
        .to_vec()
    };
    run("one process", None, &strs(&outputs("one", 600)));
    let np1 = run("mpirun -np 1", Some(1), &strs(&outputs("np1", 600)));
    assert!(np1.contains("summed over the processes"), "{np1}");
    let read = |f: &str| std::fs::read(d.join(f)).unwrap();
    assert!(
        read("one.csv") == read("np1.csv"),
        "one MPI process differs from no MPI"
    );
    assert!(
        read("one-w.csv") == read("np1-w.csv"),
        "the wall forces differ on one MPI process"
    );
    let np3 = run("mpirun -np 3", Some(3), &strs(&outputs("np3", 600)));
    let migrated = migrated(&np3);
    assert!(migrated > 100, "{migrated} migrated\n{np3}");
    let (a, b) = (colliding(&d.join("one.log")), colliding(&d.join("np3.log")));
    let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert!(
        a.len() == 600 && differing <= 60,
        "colliding counts differ in {differing} of 600 steps"
    );
    let tol = Tolerance::for_response(600, Response::Dem);
    let reference = read_state_csv(&d.join("one.csv")).unwrap();
    let c = compare_states(
        &reference,
        &read_state_csv(&d.join("np3.csv")).unwrap(),
        tol,
    );
    assert!(c.agrees(), "P = 3: {c:?}");
    let loads = |f: &str| -> Vec<(String, [f64; 7])> {
        std::fs::read_to_string(d.join(f))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| {
                let w: Vec<&str> = l.split(',').collect();
                let v: Vec<f64> = [3, 4, 5, 6, 7, 8, 12]
                    .map(|k| w[k].parse().unwrap())
                    .to_vec();
                (format!("{} {}", w[0], w[2]), v.try_into().unwrap())
            })
            .collect()
    };
    let same_loads = |x: &[(String, [f64; 7])], y: &[(String, [f64; 7])], what: &str| {
        assert_eq!(x.len(), y.len(), "{what}");
        for ((k, u), (l, v)) in x.iter().zip(y) {
            assert_eq!(k, l, "{what}");
            let big = u[..6].iter().fold(1.0f64, |m, a| m.max(a.abs()));
            for q in 0..6 {
                assert!(
                    (u[q] - v[q]).abs() <= 1e-3 * big,
                    "{what}, {k}: {u:?} vs {v:?}"
                );
            }
        }
    };
    let one = loads("one-w.csv");
    // Every wall carried the bed somewhere in the run (so its load was
    // summed from the processes' shares).
    for wall in ["box", "dome", "lid"] {
        assert!(
            one.iter().any(|(k, v)| k.ends_with(wall) && v[6] >= 1.0),
            "{wall} touched nothing: {one:?}"
        );
    }
    same_loads(&one, &loads("np3-w.csv"), "P = 3");
    // Half the run on two processes, the rest on three from its
    // checkpoint.
    run(
        "mpirun -np 2, first half",
        Some(2),
        &["-s", "300", "-o", "half.csv", "--checkpoint", "h.ckpt"],
    );
    let full: Vec<&str> = [
        "run",
        "--restart",
        "h.ckpt",
        "-s",
        "300",
        "-q",
        "-o",
        "resumed.csv",
        "--wall-forces",
        "resumed-w.csv",
        "--wall-forces-every",
        "100",
    ]
    .to_vec();
    ok(&mpirun(d, 3, &full), "mpirun -np 3 --restart");
    let c = compare_states(
        &reference,
        &read_state_csv(&d.join("resumed.csv")).unwrap(),
        tol,
    );
    assert!(c.agrees(), "restarted: {c:?}");
    let after: Vec<_> = one
        .iter()
        .filter(|(k, _)| k.split(' ').next().unwrap().parse::<u64>().unwrap() > 300)
        .cloned()
        .collect();
    same_loads(&after, &loads("resumed-w.csv"), "restarted");
    // A checkpoint of a run with outlets does not restart over MPI (the
    // outlets would be lost): refused, naming them.
    std::fs::write(
        d.join("out.toml"),
        "[model]\nresponse = 'dem'\n[[outlets]]\nshape = 'block'\nlo = [-10, -1, -10]\n\
         hi = [10, 0.2, 10]\n",
    )
    .unwrap();
    let args = [
        "run",
        "out.toml",
        "-n",
        "20",
        "-s",
        "10",
        "-q",
        "--checkpoint",
        "o.ckpt",
    ];
    ok(
        &common::jostle(d, &args),
        "a run with outlets and a checkpoint",
    );
    let o = mpirun(d, 1, &["run", "--restart", "o.ckpt", "-s", "10", "-q"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("outlets ([[outlets]]), which do not run over MPI yet"),
        "{err}"
    );
    // gpu-grid's servo pass runs on the GPU before the processes' sum is
    // known: servo walls are refused, naming the engine that takes them.
    let o = mpirun(
        d,
        1,
        &["run", "box.toml", "-e", "gpu-grid", "-s", "1", "-q"],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("gpu-grid does not take servo walls over MPI") && err.contains("cpu-grid"),
        "{err}"
    );
    // Without the lid, gpu-grid on two processes (its ghosts' wall
    // contacts left out of the loads) agrees with one cpu-grid process.
    let lid = WALLED_BOX.find("[[walls]]\nname = \"lid\"").unwrap();
    std::fs::write(d.join("box.toml"), &WALLED_BOX[..lid]).unwrap();
    run("one process, no lid", None, &strs(&outputs("cpu", 300)));
    let gpu_out = outputs("gpu", 300);
    let full: Vec<&str> = [
        &[
            "run",
            "box.toml",
            "-e",
            "gpu-grid",
            "-q",
            "--wall-forces-every",
            "100",
        ][..],
        &strs(&gpu_out),
    ]
    .concat();
    let o = mpirun(d, 2, &full);
    ok(&o, "mpirun -np 2 gpu-grid");
    assert!(String::from_utf8_lossy(&o.stdout).contains("gpu-grid over MPI: 2 processes"));
    let (a, b) = (colliding(&d.join("cpu.log")), colliding(&d.join("gpu.log")));
    let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    assert!(
        differing <= 30,
        "gpu-grid: colliding counts differ in {differing} of 300 steps"
    );
    let c = compare_states(
        &read_state_csv(&d.join("cpu.csv")).unwrap(),
        &read_state_csv(&d.join("gpu.csv")).unwrap(),
        Tolerance::for_response(300, Response::Dem),
    );
    assert!(c.agrees(), "gpu-grid on 2 processes: {c:?}");
    let cpu = loads("cpu-w.csv");
    assert!(
        cpu.iter().any(|(k, v)| k.ends_with("dome") && v[6] >= 1.0),
        "{cpu:?}"
    );
    same_loads(&cpu, &loads("gpu-w.csv"), "gpu-grid on 2 processes");
}

/// The case of the walled-box test above.
const WALLED_BOX: &str = r#"
[run]
spheres = 600

[scene]
kind = "lattice"
radius = 0.015

[model]
response = "dem"
tangential = "history"
dt = 2e-4

[material]
stiffness = 2000.0
density = 2500.0

[[walls]]
name = "box"
shape = "block"
lo = [-0.16, -0.1, -0.16]
hi = [0.16, 0.6, 0.16]
wiggle = { amplitude = [0.004, 0.0, 0.0], period = 0.01 }

[[walls]]
name = "dome"
shape = "sphere"
side = "out"
centre = [0.0, -0.25, 0.0]
radius = 0.26
rotate = { point = [0.0, -0.25, 0.0], axis = [0.0, 1.0, 0.0], period = 0.5 }

[[walls]]
name = "lid"
shape = "plane"
point = [0.0, 0.3, 0.0]
normal = [0.0, -1.0, 0.0]
servo = { force = 2.0, max_speed = 1.0 }
"#;
