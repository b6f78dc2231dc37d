//! The binary with particle files: `convert`, `run --init`, `run
//! --save-every` (an interrupted run keeps its finished frames), `render
//! FILE` (a frame, a sequence, and a 1,000,000-particle file drawn
//! offscreen), and the errors for bad files and impossible requests.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use jostle::io::{Commit, Frame, Trajectory, TrajectoryWriter, WriteOptions};

mod common;
use common::{assert_error, jostle};

fn ok(o: &Output) -> String {
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "stdout: {out}\nstderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// Exit code 2 (bad input) and one error line naming `needle`.
fn input_error(o: &Output, needle: &str) {
    assert_error(o, 2, needle);
}

fn frames(path: &Path) -> usize {
    Trajectory::open(path, None).unwrap().wait_indexed(true)
}

#[test]
fn save_every_then_convert_between_every_format_and_init_from_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&jostle(
        d,
        &[
            "run",
            "-n",
            "300",
            "-s",
            "25",
            "--save-every",
            "10",
            "--out",
            "t.dump",
            "-q",
        ],
    ));
    // Start, steps 10 and 20, and the end (25).
    assert_eq!(frames(&d.join("t.dump")), 4);
    let first = Trajectory::open(&d.join("t.dump"), None).unwrap();
    let last = first.read(3).unwrap();
    assert_eq!(last.timestep, Some(25));
    assert_eq!(last.len(), 300);

    for out in ["t.xyz", "t.pvd"] {
        let o = ok(&jostle(d, &["convert", "t.dump", out, "-q"]));
        assert!(o.contains("4 frames"), "{o}");
        assert_eq!(frames(&d.join(out)), 4, "{out}");
    }
    for out in ["f.ply", "f.vtk", "f.vtu", "f.csv"] {
        ok(&jostle(d, &["convert", "t.xyz", out, "--frame", "3", "-q"]));
        let f = Trajectory::open(&d.join(out), None)
            .unwrap()
            .read(0)
            .unwrap();
        assert_eq!(f.positions, last.positions, "{out}: same positions");
        assert_eq!(f.radii, last.radii, "{out}: same radii");
    }
    ok(&jostle(
        d,
        &["convert", "f.ply", "back.dump", "-q", "--ascii"],
    ));

    // A run from the file's last frame continues from its positions.
    let o = ok(&jostle(
        d,
        &[
            "run",
            "--init",
            "t.pvd",
            "--init-frame",
            "3",
            "-s",
            "1",
            "--out",
            "next.xyz",
            "-q",
        ],
    ));
    assert!(o.contains("t.pvd frame 3, N = 300"), "{o}");
    let next = Trajectory::open(&d.join("next.xyz"), None)
        .unwrap()
        .read(0)
        .unwrap();
    let moved = next
        .positions
        .iter()
        .zip(&last.positions)
        .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(
        moved > 0.0 && moved < 0.1,
        "one step from the file's state moved {moved}"
    );
}

#[test]
fn run_writes_its_final_state_in_pieces_as_pvtp_or_pvtu() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = |out: &str| {
        ok(&jostle(
            d,
            &[
                "run", "-n", "300", "-s", "20", "--engine", "cpu-seq", "-q", "--out", out,
            ],
        ))
    };
    run("one.vtp");
    let one = jostle::io::read_frame(&d.join("one.vtp"), None, 0).unwrap();
    for (name, piece) in [
        ("final.pvtp", "final/final_p0.vtp"),
        ("final.pvtu", "final/final_p0.vtu"),
    ] {
        run(name);
        assert!(d.join(piece).is_file(), "{piece}");
        let f = jostle::io::read_frame(&d.join(name), None, 0).unwrap();
        assert_eq!(f.positions, one.positions, "{name}");
        assert_eq!(f.timestep, Some(20), "{name}");
        // `info` reads it as any frame.
        let text = ok(&jostle(d, &["info", name]));
        assert!(text.contains("300"), "{text}");
    }
    input_error(
        &jostle(
            d,
            &["run", "-s", "4", "--save-every", "2", "--out", "t.pvtp"],
        ),
        "name it .pvd",
    );
    input_error(&jostle(d, &["convert", "one.vtp", "x.pvtu"]), "jostle run");
}

#[test]
fn convert_and_run_refuse_what_cannot_be_done() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&jostle(
        d,
        &[
            "run",
            "-n",
            "50",
            "-s",
            "4",
            "--save-every",
            "2",
            "--out",
            "t.xyz",
            "-q",
        ],
    ));
    input_error(&jostle(d, &["convert", "t.xyz", "one.ply"]), "--frame K");
    input_error(
        &jostle(d, &["convert", "t.xyz", "t.xyz"]),
        "both input and output",
    );
    input_error(
        &jostle(d, &["convert", "t.xyz", "x.bin"]),
        "cannot tell the format",
    );
    input_error(
        &jostle(d, &["convert", "t.xyz", "o.dump", "--frame", "9"]),
        "frame 9 does not exist",
    );
    input_error(&jostle(d, &["convert", "missing.xyz", "o.dump"]), "");
    input_error(
        &jostle(
            d,
            &["run", "-s", "4", "--save-every", "2", "--out", "t.ply"],
        ),
        "holds one frame",
    );
    input_error(
        &jostle(
            d,
            &["run", "-s", "4", "--save-every", "0", "--out", "t.dump"],
        ),
        "--save-every 0",
    );
    std::fs::write(d.join("bad.dump"), "ITEM: TIMESTEP\nzero\n").unwrap();
    input_error(
        &jostle(d, &["run", "--init", "bad.dump", "-s", "1"]),
        "bad.dump: frame 0, line 2",
    );
    input_error(
        &jostle(d, &["render", "t.xyz", "--color-by", "nope"]),
        "no numeric column \"nope\"",
    );
    input_error(
        &jostle(d, &["render", "t.xyz", "--frame", "7"]),
        "frame 7 does not exist",
    );
    assert!(
        !d.join("o.dump").exists() && !d.join("one.ply").exists(),
        "no output left"
    );
}

#[test]
fn an_interrupted_run_keeps_every_finished_frame() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut child = Command::new(env!("CARGO_BIN_EXE_jostle"))
        // Steps enough to outlast the test, few enough that the disk check
        // (every frame at 130 B a sphere) passes on a disk with 3 GB free.
        .args(["run", "-n", "2000", "-s", "50000", "--save-every", "5"])
        .args(["--out", "long.xyz", "-q", "--engine", "cpu-grid"])
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let path = d.join("long.xyz");
    let t0 = Instant::now();
    // Frames are about 260 kB: kill it once at least three are written.
    while std::fs::metadata(&path).map_or(0, |m| m.len()) < 1_000_000 {
        assert!(t0.elapsed() < Duration::from_secs(120), "no frames written");
        if child.try_wait().unwrap().is_some() {
            let mut err = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
            panic!("the run ended before it was killed: {err}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let t = Trajectory::open(&path, None).unwrap();
    let n = t.wait_indexed(true);
    assert!(n >= 3, "{n} frames kept");
    // Every indexed frame reads whole; a partial last one is reported.
    for k in 0..n {
        assert_eq!(t.read(k).unwrap().len(), 2000);
    }
    if let Some(p) = t.problem() {
        assert!(p.contains("truncated"), "{p}");
    }
}

fn non_background_pixels(png: &Path) -> usize {
    let img = image::open(png).unwrap().to_rgba8();
    let bg = img.get_pixel(img.width() - 1, 0).0;
    img.pixels()
        .filter(|p| p.0.iter().zip(bg).any(|(a, b)| a.abs_diff(b) > 24))
        .count()
}

#[test]
fn render_draws_a_frame_a_sequence_and_a_million_particles() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    ok(&jostle(
        d,
        &[
            "run",
            "-n",
            "400",
            "-s",
            "6",
            "--save-every",
            "3",
            "--out",
            "t.dump",
            "-q",
        ],
    ));
    let o = ok(&jostle(
        d,
        &[
            "render",
            "t.dump",
            "--frame",
            "1",
            "--color-by",
            "vy",
            "-o",
            "one.png",
            "--width",
            "320",
            "--height",
            "240",
        ],
    ));
    assert!(o.contains("1 frame from 1"), "{o}");
    assert!(non_background_pixels(&d.join("one.png")) > 2000);
    let o = ok(&jostle(
        d,
        &[
            "render",
            "t.dump",
            "--all-frames",
            "-o",
            "seq.png",
            "--width",
            "160",
            "--height",
            "120",
            "-q",
        ],
    ));
    assert!(o.contains("3 frames"), "{o}");
    for k in 0..3 {
        assert!(d.join(format!("seq_{k:04}.png")).is_file());
    }

    // A million particles on a jittered lattice, written as binary VTU.
    let n = 1_000_000usize;
    let side = 100;
    let frame = Frame {
        positions: (0..n)
            .map(|i| {
                let (x, y, z) = (i % side, i / side % side, i / (side * side));
                let j = ((i * 2_654_435_761) % 1000) as f64 * 1e-4;
                [x as f64 + j, y as f64, z as f64 - j]
            })
            .collect(),
        ..Default::default()
    };
    let big = d.join("big.vtu");
    let mut w =
        TrajectoryWriter::create(&big, None, Commit::AtEnd, WriteOptions::default()).unwrap();
    w.write(&frame).unwrap();
    w.finish().unwrap();
    let o = ok(&jostle(
        d,
        &[
            "render",
            "big.vtu",
            "--color-by",
            "z",
            "-o",
            "big.png",
            "--width",
            "320",
            "--height",
            "240",
        ],
    ));
    assert!(o.contains("1000000 particles"), "{o}");
    let lit = non_background_pixels(&d.join("big.png"));
    assert!(
        lit > 320 * 240 / 4,
        "a million spheres cover the view: {lit} lit pixels"
    );
}

#[test]
fn info_describes_a_file_and_bench_io_quick_measures_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/granular.dump");
    let o = ok(&jostle(d, &["info", fixture.to_str().unwrap()]));
    for want in [
        "format      lammps",
        "frames      6",
        "particles   245",
        "c_ke",
        "periodic [true, true, false]",
    ] {
        assert!(o.contains(want), "{want:?} in {o}");
    }
    // A fix pour trajectory starts with no atoms; a dump with vz alone
    // converts (regression: both were refused or printed inf ranges).
    let pour = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/pour_partial.dump");
    let o = ok(&jostle(d, &["info", pour.to_str().unwrap()]));
    assert!(o.contains("no particles") && !o.contains("inf"), "{o}");
    let other = tempfile::tempdir().unwrap();
    let out = other.path().join("pour.xyz");
    ok(&jostle(
        d,
        &["convert", pour.to_str().unwrap(), out.to_str().unwrap()],
    ));
    assert!(std::fs::read_to_string(&out).unwrap().contains("omegax"));

    let o = ok(&jostle(
        d,
        &[
            "bench",
            "io",
            "--quick",
            "--scratch",
            d.to_str().unwrap(),
            "-o",
            "io.csv",
        ],
    ));
    assert!(o.contains("CPU figures"), "lavapipe rows are labelled: {o}");
    let csv = std::fs::read_to_string(d.join("io.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    for format in ["lammps", "xyz", "ply", "vtk", "vtu", "pvd", "csv"] {
        for what in ["write", "read"] {
            let row = rows
                .iter()
                .find(|r| r[0] == what && r[1] == format)
                .unwrap_or_else(|| panic!("no {what} row for {format}: {csv}"));
            assert_eq!(row[2], "20000");
            let seconds: f64 = row[5].parse().unwrap();
            let bytes: u64 = row[4].parse().unwrap();
            assert!(seconds > 0.0 && bytes > 20000 * 12, "{row:?}");
        }
    }
    let index = rows.iter().find(|r| r[0] == "index").expect("index row");
    assert!(index[3].parse::<usize>().unwrap() >= 2, "{index:?}");
    assert!(rows.iter().any(|r| r[0] == "view"), "{csv}");
    // Nothing left in the scratch folder but the CSV.
    let left: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("io.csv")], "{left:?}");
}

/// `bench chute --write-case` writes a case (and its bed) whose `jostle
/// run` is the bench's chute bit for bit: the run's last frame is the
/// state the bench's own construction (bed, materials, physics) reaches on
/// the same engine after the warm-up and the timed steps.
#[test]
fn a_case_file_reproduces_bench_chute_exactly() {
    use jostle::engines::EngineKind;
    use jostle::experiments::chute::{chute_bed, chute_materials, chute_physics, mix_bed};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (n, steps, types) = (600, 20, 3);
    let o = ok(&jostle(
        d,
        &[
            "bench",
            "chute",
            "--engines",
            "cpu-grid",
            "--sizes",
            "600",
            "--steps",
            "20",
            "--types",
            "3",
            "--write-case",
            "chute.toml",
        ],
    ));
    assert!(o.contains("chute-bed.csv"), "{o}");
    ok(&jostle(d, &["run", "chute.toml", "--out", "end.csv", "-q"]));
    let end = Trajectory::open(&d.join("end.csv"), None).unwrap();
    let last = end.read(frames(&d.join("end.csv")) - 1).unwrap();
    // The output records its case beside it, and that case runs the same.
    let o = ok(&jostle(
        d,
        &["run", "end.csv.case.toml", "--out", "again.csv", "-q"],
    ));
    assert!(o.contains("again.csv.case.toml"), "{o}");
    let again = Trajectory::open(&d.join("again.csv"), None).unwrap();
    assert_eq!(
        again
            .read(frames(&d.join("again.csv")) - 1)
            .unwrap()
            .positions,
        last.positions
    );

    let (mut bed, side) = chute_bed(n, 2026);
    let physics = chute_physics(side, types).unwrap();
    mix_bed(&mut bed, chute_materials(side, types).as_ref());
    let mut e = EngineKind::CpuGrid.build(None, &physics, &bed).unwrap();
    e.run(32 + steps).unwrap();
    let s = e.read_state().unwrap();
    assert_eq!(last.len(), s.len());
    let moved = (0..s.len())
        .filter(|&i| s.positions[i] != bed.positions[i])
        .count();
    assert!(moved > s.len() / 2, "the chute flows ({moved} moved)");
    for i in 0..s.len() {
        let p = s.positions[i];
        // The file holds the shortest text of each f32.
        assert_eq!(
            last.positions[i].map(|x| x as f32),
            [p.x, p.y, p.z],
            "sphere {i}"
        );
    }
}
