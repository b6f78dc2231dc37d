//! Checkpoints: a restart goes on bit for bit (every engine whose
//! arithmetic is deterministic; gpu-grid within tolerance), damaged files
//! are refused, and `run` keeps its files valid through --restart, Ctrl-C,
//! SIGTERM and kill -9.

mod common;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use jostle::engines::{AnyEngine, EngineKind};
use jostle::io::{Checkpoint, CheckpointReader, Trajectory};
use jostle::sim::contact::Ledger;
use jostle::sim::{
    Material, ParticleState, Physics, RadiusDistribution, Response, SceneKind, SceneSpec, Settings,
    SimParams, Tolerance, compare_states,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The state's bits, so -0.0 ≠ 0.0 and NaNs compare.
fn bits(s: &ParticleState) -> Vec<u32> {
    [&s.positions, &s.velocities, &s.colours, &s.omegas]
        .iter()
        .flat_map(|v| bytemuck::cast_slice::<_, u32>(v).to_vec())
        .collect()
}

fn checkpoint_of(e: &mut dyn AnyEngine, params: impl Into<Physics>, steps: u64) -> Checkpoint {
    Checkpoint::of(e, params, steps, "a test").unwrap()
}

/// A checkpoint read back holds what was written: the state to the bit,
/// the occupied history slots (empty slots' stale values are not kept:
/// a new contact starts from zero), the rest equal.
fn assert_same_checkpoint(got: &Checkpoint, want: &Checkpoint, what: &str) {
    assert!(bits(&got.state) == bits(&want.state), "{what}: state");
    assert_eq!(got.history.slots, want.history.slots, "{what}: slots");
    assert_eq!(got.history.ids, want.history.ids, "{what}: partners");
    for (k, &id) in want.history.ids.iter().enumerate() {
        if id != u32::MAX {
            for h in [2 * k, 2 * k + 1] {
                assert_eq!(
                    got.history.hist[h].to_array().map(f32::to_bits),
                    want.history.hist[h].to_array().map(f32::to_bits),
                    "{what}: history slot {k}"
                );
            }
        }
    }
    assert_eq!(got.resume, want.resume, "{what}: resume data");
    assert_eq!(
        (got.steps, got.time, &got.engine, &got.origin, &got.params),
        (
            want.steps,
            want.time,
            &want.engine,
            &want.origin,
            &want.params
        ),
        "{what}: bookkeeping"
    );
}

/// An end state and its contact partners.
type End = (ParticleState, Vec<u32>);

/// Runs `first` steps, checkpoints through a file, resumes with the same
/// engine and runs `second` more; returns (straight, resumed) end states.
fn straight_and_resumed(
    kind: EngineKind,
    build: &dyn Fn() -> Box<dyn AnyEngine>,
    params: &Physics,
    first: u32,
    second: u32,
    dir: &Path,
) -> (End, End, Checkpoint) {
    let ctx = common::gpu();
    let mut straight = build();
    straight.run(first + second).unwrap();
    let a = straight.read_state().unwrap();
    let ha = straight.read_history().unwrap().ids;

    let mut e = build();
    e.run(first).unwrap();
    let c = checkpoint_of(e.as_mut(), params, u64::from(first));
    let path = dir.join(format!("{}.ckpt", kind.name()));
    c.write(&path).unwrap();
    let back = Checkpoint::read(&path).unwrap();
    assert_same_checkpoint(&back, &c, kind.name());
    let history = (back.history.slots > 0).then_some(&back.history);
    let mut resumed = kind
        .resume(Some(&ctx), &back.params, &back.state, history, &back.resume)
        .unwrap();
    resumed.run(second).unwrap();
    let b = resumed.read_state().unwrap();
    let hb = resumed.read_history().unwrap().ids;
    ((a, ha), (b, hb), back)
}

#[test]
fn a_restart_goes_on_bit_for_bit_on_every_deterministic_engine() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("exact restart"));
    let params = common::full_model(rng.random());
    // Pressed together (spacing 1.9 radii), so contacts, history and
    // cpu-grid's list rebuilds all cross the checkpoint.
    let start = common::dense_heap(&mut rng, 600, &params, 1.9);
    let dir = tempfile::tempdir().unwrap();
    for kind in EngineKind::ALL {
        let build = || kind.build(Some(&ctx), params, &start).unwrap();
        let ((a, ha), (b, hb), c) =
            straight_and_resumed(kind, &build, &params.into(), 150, 150, dir.path());
        let contacts = c.history.ids.iter().filter(|&&i| i != u32::MAX).count();
        assert!(
            contacts > 1000,
            "{}: only {contacts} contacts at the checkpoint",
            kind.name()
        );
        if kind == EngineKind::CpuGrid {
            let lists = c.resume.lists.as_ref().expect("cpu-grid keeps its lists");
            assert!(lists.rebuilds >= 1 && !lists.anchor.is_empty(), "{lists:?}");
        }
        if kind == EngineKind::GpuGrid {
            // Its counting sort places spheres within a cell with atomics, so
            // the order of each force sum (and so the last bits) may differ
            // from run to run: the restart agrees within the cross-engine
            // tolerance, not bit for bit.
            let cmp = compare_states(&a, &b, Tolerance::for_response(300, Response::Dem));
            assert!(cmp.agrees(), "gpu-grid restart: {cmp:?}");
        } else {
            assert!(
                bits(&a) == bits(&b),
                "{}: the restart is not bit for bit",
                kind.name()
            );
            assert_eq!(ha, hb, "{}: contact partners differ", kind.name());
        }
    }
}

#[test]
fn a_pour_restarts_bit_for_bit_across_insertions() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("pour restart"));
    let params = SimParams {
        seed: rng.random(),
        ..common::full_model(0)
    };
    let spec = SceneSpec {
        pour_rate: Some(700.0),
        ..SceneSpec::new(SceneKind::Pour, 2000)
    };
    let dir = tempfile::tempdir().unwrap();
    let kind = EngineKind::CpuGrid;
    let build = || kind.build_scene(None, params, &spec).unwrap().0;
    let ((a, ha), (b, hb), c) =
        straight_and_resumed(kind, &build, &params.into(), 3000, 3000, dir.path());
    let pour = c.resume.pour.expect("a pour keeps its schedule");
    assert!(
        c.state.len() < a.len() && a.len() as u32 <= pour.spec.total,
        "spheres were inserted after the checkpoint ({} then {})",
        c.state.len(),
        a.len()
    );
    assert!(
        bits(&a) == bits(&b),
        "the pour's restart is not bit for bit"
    );
    assert_eq!(ha, hb);
}

#[test]
fn a_mixture_pours_and_restarts_bit_for_bit() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("mixture pour restart"));
    let mut s = Settings::default();
    s.model.response = Some(Response::Dem);
    s.model.tangential_model = Some(jostle::sim::TangentialModel::History);
    s.model.dt = Some(5e-5);
    s.scene.seed = Some(rng.random());
    s.scene.pour_rate = Some(700.0);
    let base = Material::of_params("", &SimParams::default());
    s.materials = vec![
        Material {
            name: "large".into(),
            fraction: Some(0.3),
            density: 2000.0,
            radius: Some(RadiusDistribution::Normal {
                mean: 0.04,
                std: 0.004,
            }),
            friction: 0.3,
            ..base.clone()
        },
        Material {
            name: "small".into(),
            fraction: Some(0.7),
            radius: Some(RadiusDistribution::Discrete {
                radii: vec![0.015, 0.02],
                weights: vec![],
            }),
            density: 1000.0,
            stiffness: 16000.0,
            rolling_friction: 0.1,
            ..base
        },
    ];
    let physics = s.physics().unwrap();
    let spec = SceneSpec {
        kind: SceneKind::Pour,
        ..s.scene(1500).unwrap()
    };
    let dir = tempfile::tempdir().unwrap();
    let kind = EngineKind::CpuGrid;
    let build = || kind.build_scene(None, &physics, &spec).unwrap().0;
    let ((a, ha), (b, hb), c) =
        straight_and_resumed(kind, &build, &physics, 6000, 6000, dir.path());
    // It keeps the pair table, and goes on at the run's step.
    let going_on = Physics {
        first_step: 6000,
        ..physics.clone()
    };
    assert_eq!(c.params, going_on, "the checkpoint keeps the pair table");
    assert_eq!(
        c.resume.pour.unwrap().spec.mixture,
        spec.mixture,
        "and the pour's mixture"
    );
    assert!(
        c.state.len() < a.len(),
        "spheres were inserted after the checkpoint"
    );
    let types: Vec<f32> = a.omegas.iter().map(|w| w.w).collect();
    assert!(
        types.contains(&0.0) && types.contains(&1.0),
        "both materials poured"
    );
    assert!(
        bits(&a) == bits(&b),
        "the mixture's restart is not bit for bit"
    );
    assert_eq!(ha, hb);
}

/// A small real checkpoint's bytes.
fn sample_bytes(dir: &Path) -> Vec<u8> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let params = common::full_model(3);
    let start = common::dense_heap(&mut rng, 64, &params, 1.9);
    let mut e = EngineKind::CpuGrid.build(None, params, &start).unwrap();
    e.run(20).unwrap();
    let path = dir.join("s.ckpt");
    checkpoint_of(e.as_mut(), params, 20).write(&path).unwrap();
    std::fs::read(&path).unwrap()
}

#[test]
fn a_damaged_checkpoint_is_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = sample_bytes(dir.path());
    let p = Path::new("x.ckpt");
    assert!(Checkpoint::from_bytes(p, &bytes).is_ok());
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("damaged checkpoint"));
    for _ in 0..300 {
        let mut b = bytes.clone();
        let i = rng.random_range(0..b.len());
        b[i] ^= 1 << rng.random_range(0..8);
        let e = Checkpoint::from_bytes(p, &b).expect_err("a flipped bit must be refused");
        assert!(
            e.to_string().contains("x.ckpt is not a usable checkpoint"),
            "{e}"
        );
    }
    for _ in 0..100 {
        let cut = rng.random_range(0..bytes.len());
        let e = Checkpoint::from_bytes(p, &bytes[..cut]).expect_err("a cut file must be refused");
        assert!(e.to_string().contains("not a usable checkpoint"), "{e}");
    }
    let mut other = bytes.clone();
    other[18] = 9;
    let e = Checkpoint::from_bytes(p, &other).unwrap_err().to_string();
    assert!(e.contains("format version 9"), "{e}");
    let e = Checkpoint::from_bytes(p, b"ITEM: TIMESTEP\n0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("does not start like a jostle checkpoint"), "{e}");
}

#[test]
fn a_checkpoint_is_read_a_range_of_spheres_at_a_time_as_it_is_read_whole() {
    // What a run over MPI starts from: rank 0 reads each process's range
    // of ids from the file in turn.
    let dir = tempfile::tempdir().unwrap();
    let bytes = sample_bytes(dir.path());
    let p = Path::new("r.ckpt");
    let whole = Checkpoint::from_bytes(p, &bytes).unwrap();
    let n = whole.state.len();
    assert!(
        whole.history.ids.iter().filter(|&&i| i != u32::MAX).count() > n,
        "the sample holds few contacts"
    );
    let mut r = CheckpointReader::new(p, std::io::Cursor::new(&bytes)).unwrap();
    assert_eq!((r.spheres(), r.steps(), r.params()), (n, 20, &whole.params));
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("checkpoint ranges"));
    let mut cuts: Vec<usize> = (0..4).map(|_| rng.random_range(0..=n)).collect();
    cuts.extend([0, n]);
    cuts.sort_unstable();
    // Consecutive ranges (one of them possibly empty), then one past the
    // end (clamped) and the whole, out of order.
    let mut ranges: Vec<std::ops::Range<usize>> = cuts.windows(2).map(|w| w[0]..w[1]).collect();
    ranges.extend([n / 2..n + 10, 0..n]);
    for range in ranges {
        let ids: Vec<u32> = (range.start as u32..range.end.min(n) as u32).collect();
        let (state, history) = r.read_range(range.clone()).unwrap();
        assert!(
            bits(&state) == bits(&whole.state.gathered(&ids)),
            "{range:?}: state"
        );
        assert_eq!(history, whole.history.gathered(&ids), "{range:?}: history");
    }
    assert_eq!(
        r.smallest().unwrap(),
        (whole.state.min_mass(), whole.state.min_radius())
    );
}

#[test]
fn a_checkpoint_whose_history_is_out_of_sphere_order_is_refused() {
    // Every writer puts the entries in sphere then slot order, and reading
    // a range finds its entries by bisection: a file otherwise valid (its
    // checksum sealed over it) with two entries swapped is refused.
    use jostle::io::CheckpointWriter;
    use jostle::io::checkpoint::{entry_bytes, occupied};
    let dir = tempfile::tempdir().unwrap();
    let c = Checkpoint::from_bytes(Path::new("s"), &sample_bytes(dir.path())).unwrap();
    let write = |path: &Path, swap: bool| {
        let resume = jostle::sim::Resume::default();
        let mut entries: Vec<_> = occupied(&c.history).collect();
        let head = jostle::io::CheckpointHead {
            engine: &c.engine,
            device: &c.device,
            steps: c.steps,
            time: c.time,
            origin: &c.origin,
            params: &c.params,
            spheres: c.state.len() as u64,
            history_slots: c.history.slots,
            history_entries: entries.len() as u64,
            resume: &resume,
            case: None,
        };
        if swap {
            let last = entries.len() - 1;
            entries.swap(last / 2, last);
        }
        let mut w = CheckpointWriter::create(path, &head).unwrap();
        for v in [
            &c.state.positions,
            &c.state.velocities,
            &c.state.colours,
            &c.state.omegas,
        ] {
            w.write(bytemuck::cast_slice(v)).unwrap();
            w.end_section().unwrap();
        }
        for (i, s, id, a, b) in entries {
            w.write(&entry_bytes(i, s, id, a, b)).unwrap();
        }
        w.end_section().unwrap();
        w.finish().unwrap();
    };
    let (good, bad) = (dir.path().join("good.ckpt"), dir.path().join("bad.ckpt"));
    write(&good, false);
    write(&bad, true);
    let back = Checkpoint::read(&good).unwrap();
    assert_eq!(back.history, c.history, "the hand-written file reads back");
    let e = Checkpoint::read(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad.ckpt is not a usable checkpoint") && e.contains("not in sphere order"),
        "{e}"
    );
}

// --- the command line ---------------------------------------------------------

const DEM: &[&str] = &[
    "--response",
    "dem",
    "--normal",
    "hertz",
    "--youngs",
    "2e5",
    "--tangential",
    "history",
    "--rolling-friction",
    "0.1",
    "--dt",
    "2e-5",
    "--scene",
    "lattice",
];

fn run(dir: &Path, args: &[&str]) -> std::process::Output {
    common::jostle(dir, &[&["run"], args].concat())
}

#[test]
fn a_checkpoint_records_the_case_that_runs_the_run_again() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("mix.toml"),
        r#"
[run]
engine = "cpu-grid"
spheres = 400
steps = 60

[scene]
kind = "lattice"
radius = 0.02

[model]
response = "dem"
tangential = "history"
dt = 5e-5

[[materials]]
name = "a"
density = 1000.0
fraction = 0.5

[[materials]]
name = "b"
density = 3000.0
friction = 0.2
fraction = 0.5
radius = { kind = "uniform", min = 0.01, max = 0.02 }
"#,
    )
    .unwrap();
    let o = run(
        d,
        &["mix.toml", "-q", "--checkpoint", "c.ckpt", "--out", "a.csv"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = common::jostle(d, &["info", "c.ckpt"]);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("case"),
        "info names the case"
    );
    let o = common::jostle(d, &["info", "--case", "c.ckpt"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let case = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        case.contains("[[materials]]") && case.contains("fraction = 0.5"),
        "{case}"
    );
    std::fs::write(d.join("again.toml"), &case).unwrap();
    let o = run(d, &["again.toml", "-q", "--out", "b.csv"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, b) = (
        std::fs::read_to_string(d.join("a.csv")).unwrap(),
        std::fs::read_to_string(d.join("b.csv")).unwrap(),
    );
    assert_eq!(a, b, "the recorded case runs the same run");
    // The comparison can fail: another seed is another run.
    let o = run(d, &["again.toml", "-q", "--out", "c.csv", "--seed", "9"]);
    assert!(o.status.success());
    assert_ne!(a, std::fs::read_to_string(d.join("c.csv")).unwrap());
}

#[test]
fn run_then_restart_equals_one_run_and_refuses_new_physics() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for engine in ["cpu-seq", "cpu-grid"] {
        let base = [&["-n", "400", "-e", engine, "-q"], DEM].concat();
        let straight = run(
            d,
            &[&base[..], &["-s", "300", "--out", "straight.csv"]].concat(),
        );
        assert!(straight.status.success(), "{:?}", common::text(&straight));
        let half = run(
            d,
            &[
                &base[..],
                &["-s", "150", "--out", "half.csv", "--checkpoint", "h.ckpt"],
            ]
            .concat(),
        );
        assert!(half.status.success(), "{:?}", common::text(&half));
        let resumed = run(
            d,
            &[
                "--restart",
                "h.ckpt",
                "-s",
                "150",
                "-q",
                "--out",
                "resumed.dump",
                "--save-every",
                "50",
            ],
        );
        let (out, err) = common::text(&resumed);
        assert!(resumed.status.success(), "{out}{err}");
        assert!(out.contains("steps 151…300 of the run"), "{out}");
        let t = Trajectory::open(&d.join("resumed.dump"), None).unwrap();
        assert_eq!(t.wait_indexed(true), 4);
        assert_eq!(t.read(0).unwrap().timestep, Some(150));
        assert_eq!(t.read(3).unwrap().timestep, Some(300));
        // The same state as one run of 300 steps, to the bit.
        let again = run(
            d,
            &[
                "--restart",
                "h.ckpt",
                "-s",
                "150",
                "-q",
                "--out",
                "resumed.csv",
            ],
        );
        assert!(again.status.success());
        assert_eq!(
            std::fs::read(d.join("straight.csv")).unwrap(),
            std::fs::read(d.join("resumed.csv")).unwrap(),
            "{engine}: restart differs from one run"
        );
        let info = common::jostle(d, &["info", "h.ckpt"]);
        let (out, _) = common::text(&info);
        assert!(
            out.contains("jostle checkpoint") && out.contains(engine),
            "{out}"
        );
    }
    let o = run(
        d,
        &["--restart", "h.ckpt", "--stiffness", "9000", "-s", "5"],
    );
    common::assert_error(&o, 2, "--stiffness cannot be given");
    std::fs::write(d.join("bad.ckpt"), b"JOSTLE-CHECKPOINT\nnot really").unwrap();
    let o = run(d, &["--restart", "bad.ckpt", "-s", "5"]);
    common::assert_error(&o, 2, "not a usable checkpoint");
}

#[test]
fn walls_that_shake_and_a_servo_lid_restart_bit_for_bit() {
    // A bed in a shaking box pressed by a servo lid: a restart from half
    // way reads the walls again from the checkpoint's case, starts them at
    // the run's time, the servo where it stood and cpu-grid's lists with
    // the walls where they were, so it ends as one run does, to the bit,
    // with the same forces on the walls.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("box.toml"),
        r#"
[run]
spheres = 200

[scene]
kind = "lattice"
radius = 0.02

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
name = "lid"
shape = "plane"
point = [0.0, 0.3, 0.0]
normal = [0.0, -1.0, 0.0]
servo = { force = 2.0, max_speed = 1.0 }
"#,
    )
    .unwrap();
    for engine in ["cpu-seq", "cpu-grid"] {
        let go = |args: &[&str]| {
            let o = run(
                d,
                &[&["-e", engine, "-q", "--wall-forces-every", "50"], args].concat(),
            );
            assert!(o.status.success(), "{engine}: {:?}", common::text(&o));
        };
        go(&[
            "box.toml",
            "-s",
            "600",
            "--out",
            "straight.csv",
            "--wall-forces",
            "a.csv",
        ]);
        go(&[
            "box.toml",
            "-s",
            "300",
            "--out",
            "half.csv",
            "--checkpoint",
            "h.ckpt",
        ]);
        go(&[
            "--restart",
            "h.ckpt",
            "-s",
            "300",
            "--out",
            "resumed.csv",
            "--wall-forces",
            "b.csv",
        ]);
        assert!(
            std::fs::read(d.join("straight.csv")).unwrap()
                == std::fs::read(d.join("resumed.csv")).unwrap(),
            "{engine}: the restart differs from one run"
        );
        // The lid pressed on the bed (so where its servo stood mattered),
        // and the walls' loads after the restart are the run's.
        let rows = |f: &str| -> Vec<String> {
            let text = std::fs::read_to_string(d.join(f)).unwrap();
            text.lines().skip(1).map(str::to_string).collect()
        };
        let (a, b) = (rows("a.csv"), rows("b.csv"));
        assert_eq!(a[a.len() - b.len()..], b[..], "{engine}: wall loads differ");
        let lid = a
            .iter()
            .rev()
            .find(|r| r.split(',').nth(2) == Some("lid"))
            .unwrap();
        let contacts: u32 = lid.rsplit(',').next().unwrap().parse().unwrap();
        assert!(
            contacts > 0,
            "{engine}: the lid never reached the bed: {lid}"
        );
    }
    // gpu-grid goes on from its own checkpoint with the servo where it
    // stood (not bit for bit: its sort's atomics order the force sums): the
    // lid pushes as in one straight run, within 2 %.
    let go = |args: &[&str]| {
        let o = run(
            d,
            &[&["-e", "gpu-grid", "-q", "--wall-forces-every", "50"], args].concat(),
        );
        assert!(o.status.success(), "gpu-grid: {:?}", common::text(&o));
    };
    go(&["box.toml", "-s", "600", "--wall-forces", "ga.csv"]);
    go(&["box.toml", "-s", "300", "--checkpoint", "g.ckpt"]);
    go(&[
        "--restart",
        "g.ckpt",
        "-s",
        "300",
        "--wall-forces",
        "gb.csv",
    ]);
    let lid_push = |f: &str| -> (f64, u32) {
        let text = std::fs::read_to_string(d.join(f)).unwrap();
        let row: Vec<String> = text
            .lines()
            .rev()
            .find(|r| r.split(',').nth(2) == Some("lid"))
            .unwrap()
            .split(',')
            .map(str::to_string)
            .collect();
        (row[4].parse().unwrap(), row[12].parse().unwrap())
    };
    let ((a, na), (b, nb)) = (lid_push("ga.csv"), lid_push("gb.csv"));
    assert!(na > 0 && nb > 0, "the lid reached the bed: {na}, {nb}");
    assert!(
        (a - b).abs() <= 0.02 * a.abs(),
        "gpu-grid: the lid pushes {a} N straight, {b} N restarted"
    );
}

/// Starts a long `run` writing a trajectory and checkpoints.
fn long_run(dir: &Path, tag: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_jostle"))
        .args([
            "run",
            "-n",
            "3000",
            "-e",
            "cpu-grid",
            "-s",
            "20000",
            "--response",
            "dem",
            "--save-every",
            "20",
            "--checkpoint-every",
            "30",
            "-q",
        ])
        .args([
            "--out",
            &format!("{tag}.dump"),
            "--checkpoint",
            &format!("{tag}.ckpt"),
        ])
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start jostle")
}

/// Waits until `path` holds at least `frames` frames.
fn wait_for_frames(path: &Path, frames: usize) {
    let t0 = Instant::now();
    loop {
        if let Ok(t) = Trajectory::open(path, None)
            && t.wait_indexed(true) >= frames
        {
            return;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no frames in {}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn signal(child: &Child, name: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// Every file a stopped run left must load: the trajectory up to its last
/// complete frame, and the checkpoint, which is one of the periodic ones
/// (every 30 steps) unless the run wrote one as it stopped.
fn files_still_valid(dir: &Path, tag: &str, periodic: bool) {
    let traj = dir.join(format!("{tag}.dump"));
    if traj.exists() {
        let t = Trajectory::open(&traj, None).unwrap();
        let n = t.wait_indexed(true);
        for k in 0..n {
            assert_eq!(t.read(k).unwrap().len(), 3000, "{tag}: frame {k}");
        }
    }
    let ckpt = dir.join(format!("{tag}.ckpt"));
    if ckpt.exists() {
        let c = Checkpoint::read(&ckpt).unwrap_or_else(|e| panic!("{tag}: {e}"));
        assert_eq!(c.state.len(), 3000);
        if periodic {
            assert!(
                c.steps > 0 && c.steps.is_multiple_of(30),
                "{tag}: step {}",
                c.steps
            );
        }
    }
}

#[test]
fn ctrl_c_and_sigterm_write_the_checkpoint_and_exit_130_and_143() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (sig, code) in [("INT", 130), ("TERM", 143)] {
        let tag = format!("sig{sig}");
        let child = long_run(d, &tag);
        wait_for_frames(&d.join(format!("{tag}.dump")), 3);
        signal(&child, sig);
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "{err}");
        assert!(err.contains(&format!("interrupted by SIG{sig}")), "{err}");
        assert!(err.contains("go on with --restart"), "{err}");
        files_still_valid(d, &tag, false);
        let c = Checkpoint::read(&d.join(format!("{tag}.ckpt"))).unwrap();
        // The checkpoint is the state at the interrupt: the dump's last frame.
        let t = Trajectory::open(&d.join(format!("{tag}.dump")), None).unwrap();
        let last = t.read(t.wait_indexed(true) - 1).unwrap();
        assert_eq!(last.timestep, Some(c.steps as i64));
        let o = run(
            d,
            &[
                "--restart",
                &format!("{tag}.ckpt"),
                "-s",
                "3",
                "-q",
                "--out",
                "more.csv",
            ],
        );
        assert!(o.status.success(), "{:?}", common::text(&o));
    }
    // A second Ctrl-C exits at once, with 130, leaving every file valid.
    let child = long_run(d, "twice");
    wait_for_frames(&d.join("twice.dump"), 2);
    signal(&child, "INT");
    signal(&child, "INT");
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    files_still_valid(d, "twice", false);
}

#[test]
fn kill_9_at_any_moment_leaves_a_loadable_checkpoint_and_a_readable_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("kill -9"));
    let mut restarted = 0;
    for k in 0..20 {
        let tag = format!("k{k}");
        let mut child = long_run(d, &tag);
        std::thread::sleep(Duration::from_millis(rng.random_range(100..2500)));
        child.kill().unwrap();
        child.wait().unwrap();
        files_still_valid(d, &tag, true);
        if d.join(format!("{tag}.ckpt")).exists() {
            let o = run(
                d,
                &[
                    "--restart",
                    &format!("{tag}.ckpt"),
                    "-s",
                    "2",
                    "-q",
                    "--out",
                    "r.csv",
                ],
            );
            assert!(o.status.success(), "{:?}", common::text(&o));
            restarted += 1;
        }
    }
    assert!(
        restarted >= 5,
        "only {restarted} of 20 kills came after a checkpoint"
    );
}

/// Runs `jostle run ARGS` under a file size limit (KiB).
fn run_limited(dir: &Path, kib: u32, args: &[&str]) -> std::process::Output {
    common::jostle_limited(dir, &format!("ulimit -f {kib}"), &[&["run"], args].concat())
}

/// A run whose write failed (`what` in its one error line, naming the
/// file: `t.dump`, or `c.ckpt` when its next checkpoint was the one that
/// did not fit) left a readable trajectory and a loadable checkpoint.
fn check_stopped_by_write(d: &Path, o: &std::process::Output, what: &str) {
    common::assert_error(o, 1, what);
    let (_, err) = common::text(o);
    assert!(err.contains("t.dump") || err.contains("c.ckpt"), "{err}");
    let t = Trajectory::open(&d.join("t.dump"), None).unwrap();
    let frames = t.wait_indexed(true);
    assert!(frames >= 2, "{frames} frames");
    for k in 0..frames {
        assert_eq!(t.read(k).unwrap().len(), 300);
    }
    let c = Checkpoint::read(&d.join("c.ckpt")).unwrap();
    assert!(c.steps.is_multiple_of(2) && c.steps > 0, "{}", c.steps);
}

#[test]
fn a_full_disk_or_a_size_limit_stops_the_run_naming_the_file_and_keeps_the_old_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let frames = [
        "-n",
        "300",
        "-e",
        "cpu-grid",
        "--response",
        "dem",
        "-s",
        "5000",
        "-q",
        "--save-every",
        "1",
        "--out",
        "t.dump",
        "--checkpoint",
        "c.ckpt",
        "--checkpoint-every",
        "2",
    ];
    // EFBIG: frames of ~50 kB under a 200 KiB limit.
    let o = run_limited(d, 200, &frames);
    check_stopped_by_write(d, &o, "size limit");
    // The checkpoint's own write fails (6000 spheres do not fit the
    // limit): the error names it, and the last good one is still there.
    let before = std::fs::read(d.join("c.ckpt")).unwrap();
    let o = run_limited(
        d,
        200,
        &[
            "-n",
            "6000",
            "-e",
            "cpu-grid",
            "-s",
            "10",
            "-q",
            "--out",
            "x.csv",
            "--checkpoint",
            "c.ckpt",
            "--checkpoint-every",
            "2",
        ],
    );
    common::assert_error(&o, 1, "c.ckpt");
    assert_eq!(
        std::fs::read(d.join("c.ckpt")).unwrap(),
        before,
        "the previous checkpoint was kept"
    );
    // Outputs are ordinary files (0666 less the umask, as File::create
    // makes them), not tempfile's private 0600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::File::create(d.join("plain")).unwrap();
        let mode = |f: &str| std::fs::metadata(d.join(f)).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode("c.ckpt"), mode("plain"));
    }
    // ENOSPC: the same run on a full tmpfs, where one can be mounted here
    // (as root); otherwise say so (the size limit above still ran).
    let Some(mnt) = common::Tmpfs::mount("256m") else {
        return;
    };
    let m = mnt.path();
    // The run passes the up-front disk check (its trajectory would fit),
    // then another writer fills the disk under it.
    let child = Command::new(env!("CARGO_BIN_EXE_jostle"))
        .arg("run")
        .args(&frames[..])
        .current_dir(m)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_frames(&m.join("t.dump"), 3);
    let _ = std::fs::write(m.join("filler"), vec![0u8; 256 << 20]);
    let o = child.wait_with_output().unwrap();
    check_stopped_by_write(m, &o, "disk is full");
}

#[test]
fn a_lost_gpu_stops_the_run_with_the_last_good_state() {
    use jostle::Error;
    use jostle::gpu::GpuContext;
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("lost device"));
    let params = common::full_model(rng.random());
    let start = common::dense_heap(&mut rng, 200, &params, 1.95);
    for kind in [EngineKind::GpuBrute, EngineKind::GpuGrid] {
        // A device of its own (the other tests share theirs), lost on purpose.
        let ctx = std::sync::Arc::new(GpuContext::new().expect("a GPU adapter (lavapipe in CI)"));
        let mut e = kind.build(Some(&ctx), params, &start).unwrap();
        e.keep_last_good(true);
        e.run(20).unwrap();
        let good = e.read_state().unwrap();
        // This call keeps the state after step 20 as its last good one.
        e.run(1).unwrap();
        ctx.device.destroy();
        match e.run(20) {
            Err(Error::GpuFault { message }) => {
                assert!(!message.is_empty());
                let (step, state) = e.last_good().expect("the state at the start of the run");
                assert_eq!(step, 20, "{}", kind.name());
                assert!(
                    bits(&state) == bits(&good),
                    "{}: not the last good state",
                    kind.name()
                );
            }
            other => panic!("{}: {:?}", kind.name(), other.map(|s| s.len())),
        }
    }
}

/// Every frame of the dumps in `dir`, with its step.
fn soak_frames(dir: &Path) -> Vec<(i64, jostle::io::Frame)> {
    let mut frames = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "dump") {
            let t = Trajectory::open(&p, None).unwrap();
            for k in 0..t.wait_indexed(true) {
                let f = t.read(k).unwrap();
                frames.push((f.timestep.unwrap(), f));
            }
        }
    }
    frames.sort_by_key(|f| f.0);
    frames
}

#[test]
fn a_soak_killed_and_resumed_goes_on_bit_for_bit_and_keeps_its_samples() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let every = ["--checkpoint-every", "10", "--save-every", "10"];
    // Killed at some moment past its third checkpoint: its CSV is there,
    // rewritten after each sample, and its checkpoint is one of them.
    let mut child = Command::new(env!("CARGO_BIN_EXE_jostle"))
        .args(["bench", "soak", "-n", "1500", "-s", "1000000"])
        .args(every)
        .args(["--sample-seconds", "0.01", "--dir", "k", "-o", "k.csv"])
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let ckpt = d.join("k/soak.ckpt");
    while Checkpoint::read(&ckpt).map_or(true, |c| c.steps < 30) {
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoint");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(30));
    signal(&child, "KILL");
    child.wait().unwrap();
    let at = Checkpoint::read(&ckpt).unwrap().steps;
    let csv = std::fs::read_to_string(d.join("k.csv")).unwrap();
    assert!(csv.contains("# segment 0: steps 0–"), "{csv}");
    assert!(csv.contains("\n0.0,0,"), "{csv}");
    let target = at + 25;
    let resumed = common::jostle(
        d,
        &[
            &["bench", "soak", "--resume", "--dir", "k", "-o", "k.csv"][..],
            &every,
            &["-s", &target.to_string()],
        ]
        .concat(),
    );
    let (out, err) = common::text(&resumed);
    assert!(resumed.status.success(), "{out}{err}");
    assert!(out.contains(&format!("ran steps {at}–{target}")), "{out}");
    let csv = std::fs::read_to_string(d.join("k.csv")).unwrap();
    assert!(
        csv.contains(&format!("# segment 1: steps {at}–{target}")),
        "{csv}"
    );
    let rows: Vec<(u64, u32)> = csv
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("seconds"))
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[1].parse().unwrap(), f[3].parse().unwrap())
        })
        .collect();
    // The killed segment's samples up to the checkpoint (the last one it
    // wrote was at that checkpoint or the one before, if it was killed
    // between writing the checkpoint and the CSV), then the new one's.
    assert!(rows.windows(2).all(|w| w[0] <= w[1]), "{csv}");
    let killed = rows.iter().filter(|r| r.1 == 0).map(|r| r.0);
    assert!(killed.clone().max() >= Some(at - 10), "{csv}");
    assert!(killed.max() <= Some(at), "{csv}");
    assert_eq!(rows.last(), Some(&(target, 1)), "{csv}");
    // One soak straight through: the same frames, to the digit, the killed
    // run's past its checkpoint too.
    let straight = common::jostle(
        d,
        &[
            &["bench", "soak", "-n", "1500", "--dir", "s", "-o", "s.csv"][..],
            &every,
            &["-s", &target.to_string()],
        ]
        .concat(),
    );
    assert!(straight.status.success(), "{:?}", common::text(&straight));
    let want: std::collections::BTreeMap<_, _> = soak_frames(&d.join("s")).into_iter().collect();
    let got = soak_frames(&d.join("k"));
    let last = target / 10 * 10;
    assert_eq!(want.keys().last(), Some(&(last as i64)));
    assert_eq!(got.last().map(|f| f.0), Some(last as i64));
    for (step, f) in &got {
        assert!(
            want.get(step) == Some(f),
            "step {step}: a resumed soak differs from one soak"
        );
    }
    // What a resume refuses.
    let o = common::jostle(
        d,
        &["bench", "soak", "--resume", "--dir", "none", "-s", "9"],
    );
    common::assert_error(&o, 2, "no checkpoint to go on from");
    let o = common::jostle(d, &["bench", "soak", "--resume", "--dir", "k", "-s", "9"]);
    common::assert_error(&o, 2, "already at step");
    let o = common::jostle(
        d,
        &[
            "bench", "soak", "--resume", "--dir", "k", "--engine", "cpu-seq", "-s", "900",
        ],
    );
    common::assert_error(&o, 2, "--engine cpu-grid");
    let o = common::jostle(d, &["bench", "soak", "--resume", "-o", "s.csv"]);
    assert_eq!(o.status.code(), Some(2));
    std::fs::write(d.join("other.csv"), "a,b\n1,2\n").unwrap();
    let o = common::jostle(
        d,
        &[
            "bench",
            "soak",
            "--resume",
            "--dir",
            "k",
            "-o",
            "other.csv",
            "-s",
            "900",
        ],
    );
    common::assert_error(&o, 2, "expected the columns");
}

#[test]
fn an_outlet_run_restarts_bit_for_bit_with_its_looks_and_reinsertions() {
    // Spheres fall into a floor outlet that puts each back in at random
    // high up: a restart from a checkpoint between two looks keeps the
    // looks so far, when the next falls, and the reinsertion stream, so it
    // ends as one run does, to the bit, with the same outlet log.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("out.toml"),
        "[model]\nresponse = 'dem'\ntangential = 'history'\n[[outlets]]\nname = 'floor'\n\
         shape = 'block'\nlo = [-10, -1, -10]\nhi = [10, 0.2, 10]\n\
         reinsert = { lo = [-0.5, 1.5, -0.5], hi = [0.5, 2.0, 0.5] }\n",
    )
    .unwrap();
    for engine in ["cpu-seq", "cpu-grid"] {
        let go = |args: &[&str]| {
            let o = run(
                d,
                &[
                    &["-e", engine, "-q", "-n", "60", "--outlet-every", "40"],
                    args,
                ]
                .concat(),
            );
            assert!(o.status.success(), "{engine}: {:?}", common::text(&o));
            common::text(&o).0
        };
        let straight = go(&[
            "out.toml",
            "-s",
            "2000",
            "--out",
            "straight.csv",
            "--outlet-log",
            "a.csv",
        ]);
        go(&[
            "out.toml",
            "-s",
            "1010",
            "--out",
            "half.csv",
            "--checkpoint",
            "h.ckpt",
        ]);
        let o = run(
            d,
            &[
                "-e",
                engine,
                "-q",
                "--restart",
                "h.ckpt",
                "-s",
                "990",
                "--out",
                "resumed.csv",
                "--outlet-log",
                "b.csv",
            ],
        );
        assert!(o.status.success(), "{engine}: {:?}", common::text(&o));
        let resumed = common::text(&o).0;
        assert!(
            std::fs::read(d.join("straight.csv")).unwrap()
                == std::fs::read(d.join("resumed.csv")).unwrap(),
            "{engine}: the restart differs from one run"
        );
        let (a, b) = (
            std::fs::read_to_string(d.join("a.csv")).unwrap(),
            std::fs::read_to_string(d.join("b.csv")).unwrap(),
        );
        assert_eq!(a, b, "{engine}: the outlet logs differ");
        // Spheres went out and came back in on both sides of the restart.
        let back = |rows: &str, lo: u64, hi: u64| -> u32 {
            rows.lines()
                .skip(1)
                .map(|l| l.split(',').collect::<Vec<_>>())
                .filter(|r| (lo..hi).contains(&r[0].parse::<u64>().unwrap()))
                .map(|r| r[5].parse::<u32>().unwrap())
                .sum()
        };
        assert!(
            back(&a, 0, 1010) > 0 && back(&a, 1010, 2001) > 0,
            "{engine}: {a}"
        );
        let totals = |s: &str| s.lines().find(|l| l.contains("floor:")).map(str::to_string);
        assert_eq!(totals(&straight), totals(&resumed), "{engine}");
    }
}

/// The energy books cross a checkpoint: a run that keeps them, stopped,
/// written, read back and resumed with its books, ends with the books of
/// the run that never stopped, to the bit, on both engines that keep them.
#[test]
fn the_energy_books_go_on_across_a_restart_bit_for_bit() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("books restart"));
    let params = common::full_model(rng.random());
    let start = common::dense_heap(&mut rng, 400, &params, 1.9);
    let dir = tempfile::tempdir().unwrap();
    for kind in [EngineKind::CpuSeq, EngineKind::CpuGrid] {
        let metered = || {
            let mut e = kind.build(None, params, &start).unwrap();
            e.meter_energy(Some(Ledger::default())).unwrap();
            e
        };
        let mut straight = metered();
        straight.run(200).unwrap();
        let want = straight.ledger().unwrap();
        let mut e = metered();
        e.run(100).unwrap();
        let path = dir.path().join(format!("{}.ckpt", kind.name()));
        checkpoint_of(e.as_mut(), params, 100).write(&path).unwrap();
        let back = Checkpoint::read(&path).unwrap();
        let kept = back.resume.ledger.expect("the checkpoint keeps the books");
        assert_eq!(
            kept,
            e.ledger().unwrap(),
            "{}: the books read back",
            kind.name()
        );
        let (mut resumed, _) = kind.restart(None, &back).unwrap();
        assert!(resumed.ledger().is_none(), "books are kept when asked");
        resumed.meter_energy(back.resume.ledger).unwrap();
        resumed.run(100).unwrap();
        let got = resumed.ledger().unwrap();
        assert!(got.normal > kept.normal && kept.normal > 0.0, "{got:?}");
        assert_eq!(got, want, "{}: the books after the restart", kind.name());
    }
}
