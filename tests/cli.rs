//! The `jostle` binary: the default job, `--engine all`, `verify`, `info`,
//! and one clear error with the documented exit code for each bad input.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

mod common;
use common::{assert_error, jostle, text};

/// Every line of a CSV file (header included), parsed by the csv crate.
fn rows(path: &Path) -> Vec<Vec<String>> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .from_path(path)
        .unwrap()
        .records()
        .map(|r| r.unwrap().iter().map(str::to_string).collect())
        .collect()
}

#[test]
fn default_run_exits_0_and_writes_a_readable_csv() {
    let dir = tempfile::tempdir().unwrap();
    // Exactly the defaults: random scene, 16384 spheres, 200 steps.
    let o = jostle(dir.path(), &["run"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    for needle in [
        "random, N = 16384",
        "200 × dt",
        "colliding    min",
        "sphere–sphere detection",
        "final state",
    ] {
        assert!(out.contains(needle), "summary lacks {needle:?}:\n{out}");
    }
    let csv = dir.path().join("jostle-final-state.csv");
    let state = jostle::io::read_state_csv(&csv).unwrap();
    assert_eq!(state.len(), 16384);
    state.validate().unwrap();
    assert!(
        state.positions.iter().all(|p| p.y >= p.w),
        "a sphere ended below the ground"
    );
    assert!(state.colliding_count() > 0);
}

#[test]
fn gpu_run_writes_the_state_it_simulated() {
    let dir = tempfile::tempdir().unwrap();
    let o = jostle(
        dir.path(),
        &[
            "run",
            "-e",
            "gpu-brute",
            "-n",
            "300",
            "-s",
            "20",
            "-w",
            "32",
            "--scene",
            "aligned",
            "-o",
            "g.csv",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        out.contains("gpu-brute on") && out.contains("timestamp") || out.contains("wall clock"),
        "{out}"
    );
    assert!(out.contains("10 of 32 invocations"), "{out}");
    let r = rows(&dir.path().join("g.csv"));
    assert_eq!(
        r[0],
        [
            "x", "y", "z", "r", "vx", "vy", "vz", "collided", "omegax", "omegay", "omegaz"
        ]
    );
    assert_eq!(r.len(), 301);
}

#[test]
fn engine_all_and_verify_report_agreement() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["run", "--engine", "all", "-n", "700", "-s", "30"][..],
        &[
            "verify", "-n", "500", "-s", "40", "--scene", "lattice", "-w", "16",
        ][..],
    ] {
        let o = jostle(dir.path(), args);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{args:?}\n{out}\n{err}");
        assert!(
            out.contains("AGREES") && out.contains("verdict: all engines agree"),
            "{out}"
        );
        assert!(
            out.contains("cpu-seq") && out.contains("gpu-brute"),
            "{out}"
        );
    }
}

#[test]
fn info_lists_the_adapter_and_its_limits() {
    let o = jostle(Path::new("."), &["info"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        out.contains("chosen:") && out.contains("max spheres N"),
        "{out}"
    );
}

#[test]
fn each_bad_input_gets_its_error_and_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], i32, &str)] = &[
        (&["run", "-n", "0"], 2, "N = 0"),
        (&["run", "-n", "-3"], 2, "'-3'"),
        (&["run", "-n", "many"], 2, "'many'"),
        (&["run", "--radius", "0"], 2, "radius = 0"),
        (&["run", "--radius", "-0.1"], 2, "radius = -0.1"),
        (&["run", "--dt", "0"], 2, "dt = 0"),
        (&["run", "--dt", "-1"], 2, "dt = -1"),
        (&["run", "--dt", "NaN"], 2, "dt = NaN"),
        (&["run", "--dt", "inf"], 2, "dt = inf"),
        (&["run", "--gravity", "0,nan,0"], 2, "is not finite"),
        (&["run", "--gravity", "1,2"], 2, "three numbers"),
        (&["run", "--restitution", "2"], 2, "restitution = 2"),
        (&["run", "--box", "0"], 2, "box size = 0"),
        (&["run", "--steps", "0"], 2, "steps = 0"),
        (
            &["run", "-w", "96"],
            2,
            "workgroup size 96 is not a power of two",
        ),
        (
            &["run", "-e", "gpu-brute", "-w", "4096"],
            2,
            "exceeds this adapter's limit",
        ),
        (
            &["run", "-e", "gpu-brute", "-n", "4000000000"],
            2,
            "over this adapter's limits",
        ),
        (
            &["run", "-e", "cpu-seq", "-n", "4000000000"],
            2,
            "is available here: use -n",
        ),
        (&["run", "--scene", "spiral"], 2, "spiral"),
        (
            &["run", "-o", "no/such/folder/out.csv"],
            2,
            "does not exist",
        ),
        (&["run", "-o", "."], 2, "is a folder"),
        (&["verify", "-n", "0"], 2, "N = 0"),
    ];
    for (args, code, needle) in cases {
        let t0 = Instant::now();
        let o = jostle(dir.path(), args);
        assert_error(&o, *code, needle);
        // Every one is caught before the simulation starts.
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "{args:?} took {:?}",
            t0.elapsed()
        );
    }
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert!(left.is_empty(), "a failed run left files behind: {left:?}");
}

#[test]
fn without_an_adapter_auto_falls_back_and_gpu_brute_names_the_driver() {
    let dir = tempfile::tempdir().unwrap();
    let no_gpu = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_jostle"))
            .args(args)
            .current_dir(dir.path())
            // No Vulkan driver manifest, and no other backend to fall to.
            .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
            .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
            .env("WGPU_BACKEND", "vulkan")
            .output()
            .unwrap()
    };
    let o = no_gpu(&["run", "-n", "64", "-s", "3"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        err.contains("no GPU adapter found") && err.contains("falling back to cpu-grid"),
        "{err}"
    );
    assert!(out.contains("cpu-grid on CPU"), "{out}");
    // A valid gravity vector parses (negative components included).
    let o = no_gpu(&[
        "run",
        "-n",
        "8",
        "-s",
        "2",
        "--gravity",
        "0,-1.5,0.25",
        "-q",
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    assert_error(
        &no_gpu(&["run", "-e", "gpu-brute", "-n", "64"]),
        3,
        "mesa-vulkan-drivers",
    );
    assert_error(&no_gpu(&["verify", "-n", "64"]), 3, "no GPU adapter found");
}

/// A periodic domain is drawn as its box: the render differs from the same
/// scene without it, in pixels beyond the spheres (the box is wider).
#[test]
fn render_draws_the_periodic_domain() {
    let dir = tempfile::tempdir().unwrap();
    let base = [
        "render",
        "--response",
        "dem",
        "--scene",
        "lattice",
        "-n",
        "27",
        "-s",
        "0",
        "--width",
        "160",
        "--height",
        "120",
        "-q",
        "--radius",
        "0.1",
    ];
    let plain: Vec<&str> = base.iter().copied().chain(["-o", "plain.png"]).collect();
    let boxed: Vec<&str> = base
        .iter()
        .copied()
        .chain(["-o", "box.png", "--periodic", "x,z", "--domain", "2"])
        .collect();
    for args in [&plain, &boxed] {
        let o = jostle(dir.path(), args);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{out}\n{err}");
    }
    let a = image::open(dir.path().join("plain.png")).unwrap().to_rgb8();
    let b = image::open(dir.path().join("box.png")).unwrap().to_rgb8();
    let differ = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert!(differ > 200, "the domain's box changed {differ} pixels");
}

/// Every engine's state draws in every colouring: the GPU engines hand the
/// renderer their own buffers (as vertex buffers), the CPU ones upload.
#[test]
fn render_draws_every_engine_in_every_colouring() {
    let dir = tempfile::tempdir().unwrap();
    for engine in ["cpu-seq", "cpu-grid", "gpu-brute", "gpu-grid"] {
        for color_by in ["own", "speed", "collided"] {
            let o = jostle(
                dir.path(),
                &[
                    "render",
                    "-n",
                    "200",
                    "-s",
                    "2",
                    "--width",
                    "64",
                    "--height",
                    "48",
                    "-q",
                    "-e",
                    engine,
                    "--color-by",
                    color_by,
                    "-o",
                    "e.png",
                ],
            );
            let (out, err) = text(&o);
            assert!(o.status.success(), "{engine} {color_by}: {out}\n{err}");
        }
    }
}

#[test]
fn render_writes_pngs_and_rejects_bad_sizes_and_names() {
    let dir = tempfile::tempdir().unwrap();
    let o = jostle(
        dir.path(),
        &[
            "render", "-n", "300", "-s", "5", "--width", "160", "--height", "120", "-q",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let img = image::open(dir.path().join("jostle.png")).unwrap();
    assert_eq!((img.width(), img.height()), (160, 120));

    // A sequence, and an MP4 asked for where ffmpeg cannot be found.
    let o = Command::new(env!("CARGO_BIN_EXE_jostle"))
        .args([
            "render", "-n", "100", "-s", "0", "--frames", "3", "--every", "2", "--width", "64",
            "--height", "48",
        ])
        .args(["-m", "points", "-o", "seq.png", "--mp4", "seq.mp4", "-q"])
        .current_dir(dir.path())
        .env("PATH", "/nonexistent")
        .output()
        .unwrap();
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(err.contains("ffmpeg is not installed"), "{err}");
    for k in 0..3 {
        assert!(
            dir.path().join(format!("seq_{k:04}.png")).exists(),
            "frame {k}"
        );
    }
    assert!(!dir.path().join("seq.mp4").exists());

    let cases: &[(&[&str], i32, &str)] = &[
        (&["render", "--width", "0"], 2, "image size 0×720"),
        (
            &["render", "--height", "100000"],
            2,
            "pixels on this adapter",
        ),
        (&["render", "--mode", "voxels"], 2, "voxels"),
        (&["render", "--colormap", "rainbow"], 2, "rainbow"),
        (&["render", "--frames", "0"], 2, "--frames 0"),
        (
            &["render", "--range", "5,1", "--color-by", "speed"],
            2,
            "MIN < MAX",
        ),
        (
            &["render", "--mesh-slices", "2", "-m", "instanced"],
            2,
            "mesh resolution",
        ),
        (&["render", "-o", "no/such/dir/x.png"], 2, "does not exist"),
    ];
    let before: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    for (args, code, needle) in cases {
        assert_error(&jostle(dir.path(), args), *code, needle);
    }
    let after: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(before, after, "a failed render left files behind");
}

#[test]
fn bench_render_quick_measures_every_case() {
    let dir = tempfile::tempdir().unwrap();
    let o = jostle(dir.path(), &["bench", "render", "--quick", "-o", "r.csv"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(out.contains("per-draw / instanced"), "{out}");
    let r = rows(&dir.path().join("r.csv"));
    assert_eq!(
        r[0][..6],
        ["mode", "n", "width", "height", "frames", "median_ms"]
    );
    // 4 modes × 2 small N, plus instanced and impostor at the large N.
    assert_eq!(r.len() - 1, 4 * 2 + 2);
    for row in &r[1..] {
        let ms: f64 = row[5].parse().unwrap();
        assert!(ms.is_finite() && ms > 0.0, "{row:?}");
    }
}

#[test]
fn bench_paper_quick_measures_every_configuration_and_renders_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let o = jostle(
        dir.path(),
        &["bench", "paper", "--quick", "--out-dir", "bp"],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let bp = dir.path().join("bp");
    let r = rows(&bp.join("paper.csv"));
    let header = &r[0];
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    let (exp, scene, n, engine, status) = (
        col("experiment"),
        col("scene"),
        col("n"),
        col("engine"),
        col("status"),
    );
    // Every configuration of the quick grid has its row: 2 scenes × (3 N ×
    // 4 engines + 1 GPU-only N), 8 paper shapes, 4 N × 4 workgroup sizes,
    // 2 N × 4 render modes.
    assert_eq!(
        r.len() - 1,
        2 * (3 * 4 + 1) + 8 + 4 * 4 + 2 * 4,
        "{:?}",
        r.iter().map(|r| r[..4].join(" ")).collect::<Vec<_>>()
    );
    for row in &r[1..] {
        assert_eq!(row[status], "ok", "{row:?}");
        let times: &[&str] = if row[exp] == "draw" {
            &["frame_median_ms"]
        } else {
            &[
                "integrate_median_ms",
                "detect_median_ms",
                "step_wall_median_ms",
            ]
        };
        for t in times {
            let v: f64 = row[col(t)]
                .parse()
                .unwrap_or_else(|_| panic!("{t} in {row:?}"));
            assert!(v.is_finite() && v > 0.0, "{t} = {v} in {row:?}");
        }
    }
    // The engines saw the same colliding spheres on the same scene and N.
    for row in r[1..]
        .iter()
        .filter(|row| row[exp] == "simulate" && row[engine] == "cpu-seq")
    {
        for other in ["gpu-brute", "cpu-grid", "gpu-grid"] {
            let o = r[1..]
                .iter()
                .find(|g| {
                    g[exp] == "simulate"
                        && g[engine] == other
                        && g[scene] == row[scene]
                        && g[n] == row[n]
                })
                .unwrap_or_else(|| panic!("a {other} row for every cpu-seq row"));
            for c in ["colliding_min", "colliding_max"] {
                assert_eq!(
                    row[col(c)],
                    o[col(c)],
                    "{c} of {other} differs at {} N = {}",
                    row[scene],
                    row[n]
                );
            }
        }
    }
    let report = std::fs::read_to_string(bp.join("report.md")).unwrap();
    assert!(
        report.contains("| N | paper seq ms | cpu-seq ms |") && report.contains("| 1024 | 23 |"),
        "{report}"
    );
    assert!(report.contains("CPU figures") || !out.contains("software adapter"));
    for f in [
        "paper.json",
        "fig5-detection.png",
        "fig5-detection.svg",
        "fig-drawing.png",
    ] {
        assert!(std::fs::metadata(bp.join(f)).unwrap().len() > 100, "{f}");
    }
    assert!(
        !bp.join("paper.partial.csv").exists(),
        "the partial file is removed once the run completes"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(bp.join("paper.json")).unwrap()).unwrap();
    assert_eq!(json["rows"].as_array().unwrap().len(), r.len() - 1);

    // A configuration the device cannot take gets a row that says why, and
    // the rest of the run completes.
    let o = jostle(
        dir.path(),
        &[
            "bench",
            "paper",
            "--quick",
            "--scenes",
            "random",
            "--counts",
            "64",
            "--gpu-counts",
            "40000000",
            "--no-draw",
            "--out-dir",
            "bp2",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let r = rows(&dir.path().join("bp2/paper.csv"));
    let failed: Vec<_> = r[1..]
        .iter()
        .filter(|row| row[status].contains("over this adapter's limits"))
        .collect();
    assert_eq!(
        failed.len(),
        1 + 4,
        "the GPU-only N and its 4 workgroup sizes: {r:?}"
    );
    assert!(r[1..].iter().filter(|row| row[status] == "ok").count() >= 2 + 8 + 4);
    assert!(
        std::fs::read_to_string(dir.path().join("bp2/report.md"))
            .unwrap()
            .contains("could not be measured")
    );

    // Bad grids are refused before any work.
    for (args, needle) in [
        (&["bench", "paper", "--counts", "64,0"][..], "N = 0"),
        (&["bench", "paper", "--counts", "64,x"][..], "'x'"),
        (&["bench", "paper", "--scenes", "spiral"][..], "spiral"),
        (&["bench", "paper", "-w", "96"][..], "not a power of two"),
        (
            &["bench", "paper", "--shape-sizes", "4096"][..],
            "exceeds this adapter's limit",
        ),
    ] {
        assert_error(&jostle(dir.path(), args), 2, needle);
    }
}

#[test]
fn dem_response_runs_and_guards_its_time_step() {
    let dir = tempfile::tempdir().unwrap();
    let o = jostle(
        dir.path(),
        &[
            "run",
            "--response",
            "dem",
            "--scene",
            "lattice",
            "-n",
            "500",
            "-s",
            "200",
            "--radius",
            "0.1",
            "-q",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        out.contains("response     dem") && out.contains("dt 0.0001"),
        "{out}"
    );
    assert!(
        !err.contains("warning"),
        "the default dem dt is stable: {err}"
    );
    // Too large a dt: a warning naming the bound, an error with --strict.
    let args = [
        "run",
        "--response",
        "dem",
        "-n",
        "64",
        "-s",
        "2",
        "--dt",
        "0.01",
        "-q",
    ];
    let o = jostle(dir.path(), &args);
    let (_, err) = text(&o);
    assert!(
        o.status.success() && err.contains("stability bound"),
        "{err}"
    );
    let strict: Vec<&str> = args.iter().copied().chain(["--strict"]).collect();
    assert_error(&jostle(dir.path(), &strict), 2, "stability bound");
    for (arg, value, needle) in [
        ("--stiffness", "0", "stiffness = 0"),
        ("--friction", "-1", "friction = -1"),
        ("--density", "nan", "density = NaN"),
        ("--youngs", "0", "Young's modulus E = 0"),
        ("--youngs", "-5e9", "Young's modulus E = -5000000000"),
        (
            "--poisson",
            "0.5",
            "Poisson's ratio ν = 0.5 must lie in (−1, 0.5)",
        ),
        ("--poisson", "-1", "Poisson's ratio ν = -1"),
        ("--restitution-coeff", "1.2", "e = 1.2 is outside [0, 1]"),
        ("--restitution-coeff", "-0.1", "e = -0.1 is outside [0, 1]"),
        ("--rolling-friction", "-0.1", "rolling friction μr = -0.1"),
        (
            "--twisting-friction",
            "-0.2",
            "twisting friction μtw = -0.2",
        ),
        ("--contact-slots", "0", "contact slots = 0"),
        ("--periodic", "x", "required arguments were not provided"),
    ] {
        assert_error(
            &jostle(dir.path(), &["run", "--response", "dem", arg, value]),
            2,
            needle,
        );
    }
    let periodic = [
        "run",
        "-n",
        "8",
        "-s",
        "1",
        "--periodic",
        "x",
        "--domain",
        "0.15",
    ];
    let dem: Vec<&str> = periodic
        .iter()
        .copied()
        .chain(["--response", "dem"])
        .collect();
    assert_error(
        &jostle(dir.path(), &dem),
        2,
        "Lx = 0.15 m is under two diameters",
    );
    assert_error(
        &jostle(dir.path(), &periodic),
        2,
        "use them with --response dem",
    );
}

#[test]
fn bench_fall_and_scale_quick_run_and_report_a_sane_state() {
    let dir = tempfile::tempdir().unwrap();
    let o = jostle(
        dir.path(),
        &[
            "bench",
            "fall",
            "--quick",
            "--engines",
            "cpu-grid,cpu-seq",
            "-o",
            "f.csv",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let r = rows(&dir.path().join("f.csv"));
    let col = |name: &str| r[0].iter().position(|h| h == name).unwrap();
    assert_eq!(r.len(), 3, "{r:?}");
    for row in &r[1..] {
        assert_eq!(row[col("status")], "ok");
        assert_eq!(row[col("finite")], "true");
        let pss: f64 = row[col("particle_steps_per_s")].parse().unwrap();
        assert!(pss.is_finite() && pss > 0.0);
        let min_y: f32 = row[col("min_y")].parse().unwrap();
        assert!(min_y > 0.09, "a sphere went through the ground: {min_y}");
    }
    // Both engines computed the same physics (the state check agrees).
    assert_eq!(r[1][col("mean_y")], r[2][col("mean_y")]);

    let o = jostle(dir.path(), &["bench", "scale", "--quick", "-o", "s.csv"]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let r = rows(&dir.path().join("s.csv"));
    assert_eq!(r.len() - 1, 2 * 4, "two N for each of four engines: {r:?}");
    assert!(std::fs::metadata(dir.path().join("s.png")).unwrap().len() > 1000);
    assert!(std::fs::metadata(dir.path().join("s.svg")).unwrap().len() > 1000);
    assert_error(
        &jostle(dir.path(), &["bench", "fall", "--sizes", "1000"]),
        2,
        "powers of two",
    );
}

#[test]
fn a_run_that_goes_non_finite_stops_at_that_step_and_keeps_the_last_good_state() {
    let dir = tempfile::tempdir().unwrap();
    // Gravity of 3e38 m/s² along x with dt = 1 s overflows f32 in step 2.
    // Both responses: under `dem` the GPU engines see it in the next
    // step's detection pass and must still name step 2.
    for (engine, response) in ["cpu-seq", "cpu-grid", "gpu-brute", "gpu-grid"]
        .iter()
        .flat_map(|e| [(*e, "none"), (*e, "dem")])
    {
        let out = format!("{engine}-{response}.csv");
        let args = [
            "run",
            "-e",
            engine,
            "--response",
            response,
            "-n",
            "300",
            "-s",
            "10",
        ];
        let args: Vec<&str> = args
            .iter()
            .copied()
            .chain(["--dt", "1", "--gravity", "3e38,0,0", "-o", &out, "-q"])
            .collect();
        let o = jostle(dir.path(), &args);
        assert_error(&o, 1, "became non-finite at step 2");
        let (_, err) = text(&o);
        assert!(
            err.contains("sphere 0 ") && err.contains("last good state (after step 1)"),
            "{engine}: {err}"
        );
        let kept = jostle::io::read_state_csv(&dir.path().join(&out)).unwrap();
        assert_eq!(kept.len(), 300);
        kept.validate()
            .unwrap_or_else(|e| panic!("{engine}: the kept state is not good: {e}"));
    }
}

/// A build without the `mpi` feature started by mpirun refuses, rather
/// than run the whole simulation once per process.
#[cfg(not(feature = "mpi"))]
#[test]
fn a_build_without_mpi_refuses_to_run_under_an_mpi_launcher() {
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_jostle"))
        .args(["run", "-n", "10", "-s", "1"])
        .env("OMPI_COMM_WORLD_SIZE", "2")
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--features mpi"), "{err}");
    assert!(!dir.path().join("jostle-final-state.csv").exists());
}

/// `run --thermo K --thermo-out F`: a header and a line every K steps on
/// the terminal, the same rows in the CSV with every column, the balance
/// within 1% of the start; the case file keeps both keys; bad values are
/// refused before the run.
#[test]
fn thermo_prints_the_time_series_and_writes_it_as_csv() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "run",
        "--response",
        "dem",
        "--scene",
        "lattice",
        "-n",
        "343",
        "-s",
        "600",
        "--tangential",
        "history",
        "--restitution-coeff",
        "0.6",
        "--engine",
        "cpu-grid",
        "--thermo",
        "200",
        "--thermo-out",
        "energy.csv",
        "--write-case",
        "case.toml",
    ];
    let o = jostle(dir.path(), &args);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let header = out
        .lines()
        .position(|l| l.contains("KinEng") && l.contains("Balance"));
    let header = header.unwrap_or_else(|| panic!("no thermo header:\n{out}"));
    let lines: Vec<&str> = out.lines().skip(header + 1).take(4).collect();
    for (k, l) in lines.iter().enumerate() {
        let first = l.split_whitespace().next().unwrap();
        assert_eq!(first, (200 * k).to_string(), "{l}");
    }
    let table = rows(&dir.path().join("energy.csv"));
    assert_eq!(table.len(), 5, "header and 4 rows: {table:?}");
    let col = |name: &str| table[0].iter().position(|c| c == name).unwrap();
    for name in [
        "kinetic",
        "potential",
        "elastic_tangential",
        "dissipated_normal",
        "dissipated_friction",
        "balance",
        "coordination",
    ] {
        assert!(
            table[0].iter().any(|c| c == name),
            "no column {name}: {:?}",
            table[0]
        );
    }
    let value = |r: usize, name: &str| table[r][col(name)].parse::<f64>().unwrap();
    let start = value(1, "balance");
    assert!(value(4, "dissipated_normal") > 0.0);
    for (r, row) in table.iter().enumerate().skip(1) {
        assert!(
            (value(r, "balance") - start).abs() < 0.01 * start,
            "{row:?}"
        );
        assert_eq!(value(r, "step"), (200 * (r - 1)) as f64);
    }
    let case = std::fs::read_to_string(dir.path().join("case.toml")).unwrap();
    assert!(
        case.contains("thermo = 200") && case.contains("thermo_out"),
        "{case}"
    );
    // A GPU engine keeps no books: it says so, and its dissipated columns
    // are empty.
    let o = jostle(
        dir.path(),
        &[
            "run",
            "--response",
            "dem",
            "--scene",
            "lattice",
            "-n",
            "64",
            "-s",
            "20",
            "--engine",
            "gpu-grid",
            "--thermo",
            "10",
            "--thermo-out",
            "gpu.csv",
        ],
    );
    let (out, err) = text(&o);
    assert!(
        o.status.success(),
        "{out}
{err}"
    );
    assert!(err.contains("does not keep the energy books"), "{err}");
    let gpu = rows(&dir.path().join("gpu.csv"));
    let at = gpu[0]
        .iter()
        .position(|c| c == "dissipated_normal")
        .unwrap();
    assert_eq!(gpu.len(), 4);
    assert!(
        gpu[1..]
            .iter()
            .all(|r| r[at].is_empty() && !r[3].is_empty()),
        "{gpu:?}"
    );
    // Bad values.
    for (bad, needle) in [
        (&["run", "--thermo", "0"][..], "--thermo 0"),
        (
            &["run", "--thermo-out", "no/such/dir/e.csv"][..],
            "no/such/dir",
        ),
    ] {
        assert_error(&jostle(dir.path(), bad), 2, needle);
    }
}

/// `run --contacts-out`: a dump local of every sample (each frame's count
/// matching its entries, ids within N) and its summary line; a .vtp of the
/// last sample; a bad name or --contacts-every 0 refused before the run.
#[test]
fn contacts_out_writes_every_sample_and_refuses_bad_names() {
    let dir = tempfile::tempdir().unwrap();
    let run = |out: &str| {
        let args = [
            "run",
            "--response",
            "dem",
            "--scene",
            "lattice",
            "-n",
            "216",
            "-s",
            "2400",
            "--engine",
            "cpu-grid",
            "--contacts-every",
            "800",
            "--contacts-out",
            out,
            "-o",
            "end.csv",
        ];
        jostle(dir.path(), &args)
    };
    let o = run("c.dump");
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(out.contains("c.dump (4 samples, every 800 steps;"), "{out}");
    let dump = std::fs::read_to_string(dir.path().join("c.dump")).unwrap();
    let frames: Vec<&str> = dump.split("ITEM: TIMESTEP\n").skip(1).collect();
    assert_eq!(frames.len(), 4);
    let mut pairs = 0;
    for (k, f) in frames.iter().enumerate() {
        let lines: Vec<&str> = f.lines().collect();
        assert_eq!(lines[0], (800 * k).to_string());
        let count: usize = lines[2].parse().unwrap();
        assert!(
            lines[7].starts_with("ITEM: BONDS id1 id2 px"),
            "{}",
            lines[7]
        );
        assert_eq!(lines.len(), 8 + count, "frame {k}");
        for l in &lines[8..] {
            let v: Vec<f64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
            assert_eq!(v.len(), 16);
            assert!(v[0] >= 1.0 && v[0] < v[1] && v[1] <= 216.0, "{l}");
            assert!(v[8] >= 0.0, "overlap: {l}");
        }
        pairs = count;
    }
    assert!(pairs > 20, "the bed has contacts by the end: {pairs}");
    let o = run("last.vtp");
    assert!(o.status.success());
    let vtp = std::fs::read_to_string(dir.path().join("last.vtp")).unwrap();
    assert!(vtp.contains("<PolyData>") && vtp.contains("Name=\"normal_force\""));
    assert_error(&run("c.txt"), 2, "name it .dump");
    // --columns: each sphere's sums in the frames.
    let cols = [
        "run",
        "--response",
        "dem",
        "--scene",
        "lattice",
        "-n",
        "216",
        "-s",
        "2400",
        "--engine",
        "cpu-grid",
        "--columns",
        "force,contacts,stress",
        "-o",
        "bed.dump",
    ];
    let o = jostle(dir.path(), &cols);
    assert!(o.status.success(), "{:?}", text(&o));
    let bed = std::fs::read_to_string(dir.path().join("bed.dump")).unwrap();
    let header = bed.lines().find(|l| l.starts_with("ITEM: ATOMS")).unwrap();
    for c in [
        "fx", "fy", "fz", "contacts", "sxx", "syy", "szz", "sxy", "sxz", "syz",
    ] {
        assert!(header.split(' ').any(|h| h == c), "{c}: {header}");
    }
    assert!(!header.contains("tqx"), "{header}");
    let bad = |extra: &[&str]| {
        let mut a = vec!["run", "--response", "dem", "-n", "10", "-s", "1"];
        a.extend(extra);
        jostle(dir.path(), &a)
    };
    assert_error(&bad(&["--columns", "speed"]), 2, "--columns speed");
    assert_error(
        &bad(&["--columns", "stress", "-o", "s.csv"]),
        2,
        "the state CSV",
    );
    let zero = [
        "run",
        "--response",
        "dem",
        "--contacts-every",
        "0",
        "--contacts-out",
        "c.dump",
    ];
    assert_error(&jostle(dir.path(), &zero), 2, "--contacts-every 0");
    assert!(!dir.path().join("c.txt").exists());
}
