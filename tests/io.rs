//! Particle files: every format round-trips random frames (attributes,
//! boxes and times included where the format holds them); trajectories
//! index and read frame by frame; bad input gets an error naming the file,
//! frame and line.

use std::path::{Path, PathBuf};

use jostle::io::{
    Attribute, Commit, Format, Frame, SimBox, Trajectory, TrajectoryWriter, Values, WriteOptions,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod common;

/// A random frame with every kind of column.
fn random_frame(rng: &mut ChaCha8Rng, n: usize, step: i64) -> Frame {
    let f = |rng: &mut ChaCha8Rng| rng.random_range(-1e3..1e3f64);
    let species = ["Ar", "He", "C"];
    let tilted = rng.random_bool(0.5);
    let (xy, xz, yz) = if tilted {
        (f(rng) * 1e-3, f(rng) * 1e-3, f(rng) * 1e-3)
    } else {
        (0.0, 0.0, 0.0)
    };
    Frame {
        timestep: Some(step),
        time: Some(step as f64 * 0.25 + 1.0 / 3.0),
        bbox: Some(SimBox {
            origin: [f(rng), f(rng), f(rng)],
            cell: [[5.5, 0.0, 0.0], [xy, 6.25, 0.0], [xz, yz, 7.0 + 1.0 / 7.0]],
            pbc: [true, rng.random_bool(0.5), false],
        }),
        positions: (0..n).map(|_| [f(rng), f(rng), f(rng)]).collect(),
        radii: Some((0..n).map(|_| rng.random_range(0.01..2.0)).collect()),
        velocities: Some((0..n).map(|_| [f(rng), f(rng), f(rng)]).collect()),
        attributes: vec![
            Attribute {
                name: "id".into(),
                values: Values::Int((1..=n as i64).map(|i| i * 7).collect()),
            },
            Attribute {
                name: "type".into(),
                values: Values::Int((0..n).map(|_| rng.random_range(1..4)).collect()),
            },
            Attribute {
                name: "species".into(),
                values: Values::Text(
                    (0..n)
                        .map(|_| species[rng.random_range(0..3)].to_string())
                        .collect(),
                ),
            },
            Attribute {
                name: "c_pe".into(),
                values: Values::Float((0..n).map(|_| f(rng) * 1e-7).collect()),
            },
            Attribute {
                name: "force[1]".into(),
                values: Values::Float((0..n).map(|_| f(rng)).collect()),
            },
            Attribute {
                name: "force[2]".into(),
                values: Values::Float((0..n).map(|_| f(rng)).collect()),
            },
            Attribute {
                name: "force[3]".into(),
                values: Values::Float((0..n).map(|_| f(rng)).collect()),
            },
        ],
    }
}

/// What `format` is expected to keep of `f` (`dump_time`: LAMMPS dumps
/// written with `ITEM: TIME`).
fn expected(f: &Frame, format: Format, dump_time: bool) -> Frame {
    let mut e = f.clone();
    if format == Format::Lammps && !dump_time {
        e.time = None;
    }
    if !format.keeps_text() {
        e.attributes.retain(|a| a.values.is_numeric());
    }
    if !format.keeps_box() {
        e.bbox = None;
    }
    if format == Format::Csv {
        e.time = None;
        e.timestep = None;
    }
    e
}

/// Compares frames: attributes in any order, boxes to rounding.
fn assert_same(got: &Frame, want: &Frame, what: &str) {
    let sorted = |f: &Frame| {
        let mut a = f.attributes.clone();
        a.sort_by(|x, y| x.name.cmp(&y.name));
        a
    };
    assert_eq!(got.len(), want.len(), "{what}: count");
    assert_eq!(got.positions, want.positions, "{what}: positions");
    assert_eq!(got.radii, want.radii, "{what}: radii");
    assert_eq!(got.velocities, want.velocities, "{what}: velocities");
    assert_eq!(got.timestep, want.timestep, "{what}: timestep");
    assert_eq!(got.time, want.time, "{what}: time");
    let (ga, wa) = (sorted(got), sorted(want));
    let names = |a: &[Attribute]| a.iter().map(|x| x.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&ga), names(&wa), "{what}: attribute names");
    for (g, w) in ga.iter().zip(&wa) {
        assert_eq!(g.values, w.values, "{what}: attribute {}", g.name);
    }
    match (&got.bbox, &want.bbox) {
        (None, None) => {}
        (Some(g), Some(w)) => {
            assert_eq!(g.pbc, w.pbc, "{what}: periodic flags");
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
            for d in 0..3 {
                assert!(
                    close(g.origin[d], w.origin[d]),
                    "{what}: box origin {g:?} vs {w:?}"
                );
                for e in 0..3 {
                    assert!(
                        close(g.cell[d][e], w.cell[d][e]),
                        "{what}: box cell {g:?} vs {w:?}"
                    );
                }
            }
        }
        (g, w) => panic!("{what}: box {g:?}, expected {w:?}"),
    }
}

fn write_frames(path: &Path, frames: &[Frame], commit: Commit, options: WriteOptions) -> PathBuf {
    let mut w = TrajectoryWriter::create(path, None, commit, options).expect("create");
    for f in frames {
        w.write(f).expect("write");
    }
    w.finish().expect("finish")
}

#[test]
fn every_format_round_trips_random_frames() {
    let seed = common::fresh_seed("every_format_round_trips_random_frames");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dir = tempfile::tempdir().unwrap();
    for format in Format::ALL {
        for (ascii, dump_time) in [(false, false), (true, true), (true, false)] {
            if dump_time != ascii && format != Format::Lammps {
                continue;
            }
            for n in [0, 1, 57] {
                if n == 0 && matches!(format, Format::Ply) {
                    // An empty PLY is valid but carries no columns to compare.
                    continue;
                }
                let frames: Vec<Frame> = if format.is_trajectory() {
                    (0..3).map(|k| random_frame(&mut rng, n, 10 * k)).collect()
                } else {
                    vec![random_frame(&mut rng, n, 5)]
                };
                let path = dir
                    .path()
                    .join(format!("t{n}{ascii}{dump_time}.{}", format.extension()));
                let options = WriteOptions { ascii, dump_time };
                write_frames(&path, &frames, Commit::AtEnd, options);
                let t = Trajectory::open(&path, None).expect("open");
                assert_eq!(t.format(), format);
                assert_eq!(t.wait_indexed(true), frames.len(), "{format:?} frame count");
                assert!(t.problem().is_none(), "{:?}", t.problem());
                for (k, f) in frames.iter().enumerate() {
                    let got = t.read(k).expect("read");
                    let what = format!(
                        "{format:?} ascii={ascii} dump_time={dump_time} n={n} frame {k} (seed {seed})"
                    );
                    let mut want = expected(f, format, dump_time);
                    if n == 0 {
                        // Columns of an empty frame read back empty; compare the rest.
                        want.radii = got.radii.clone();
                        want.velocities = got.velocities.clone();
                        want.attributes = got.attributes.clone();
                    }
                    assert_same(&got, &want, &what);
                }
            }
        }
    }
}

#[test]
fn per_frame_commit_keeps_finished_frames_and_pvd_lists_them() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("per_frame_commit"));
    let dir = tempfile::tempdir().unwrap();
    for ext in ["dump", "xyz", "pvd"] {
        let path = dir.path().join(format!("run.{ext}"));
        let mut w =
            TrajectoryWriter::create(&path, None, Commit::PerFrame, Default::default()).unwrap();
        for k in 0..2 {
            w.write(&random_frame(&mut rng, 10, k)).unwrap();
            // Without finish (an interrupted run), the frames so far load.
            let t = Trajectory::open(&path, None).unwrap();
            assert_eq!(t.wait_indexed(true), k as usize + 1, "{ext}");
        }
        drop(w);
        assert_eq!(Trajectory::open(&path, None).unwrap().wait_indexed(true), 2);
    }
    assert!(dir.path().join("run").join("run_000001.vtp").is_file());
}

#[test]
fn a_followed_trajectory_finds_frames_appended_later() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("followed"));
    let dir = tempfile::tempdir().unwrap();
    for ext in ["dump", "xyz"] {
        let path = dir.path().join(format!("live.{ext}"));
        let mut w =
            TrajectoryWriter::create(&path, None, Commit::PerFrame, Default::default()).unwrap();
        w.write(&random_frame(&mut rng, 30, 0)).unwrap();
        drop(w);
        let t = Trajectory::open_following(&path, None).unwrap();
        assert_eq!(
            t.wait_indexed(true),
            1,
            "returns at once with the frames so far"
        );
        // Half a frame first (a writer mid-frame), then the rest, then one
        // more, all appended as a simulation would.
        let mut bytes = Vec::new();
        let mut more = Vec::new();
        if ext == "dump" {
            jostle::io::lammps::write_frame(&random_frame(&mut rng, 30, 1), 1, true, &mut bytes)
                .unwrap();
            jostle::io::lammps::write_frame(&random_frame(&mut rng, 30, 2), 2, true, &mut more)
                .unwrap();
        } else {
            jostle::io::xyz::write_frame(&random_frame(&mut rng, 30, 1), &mut bytes).unwrap();
            jostle::io::xyz::write_frame(&random_frame(&mut rng, 30, 2), &mut more).unwrap();
        }
        use std::io::Write;
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap();
        f.write_all(&bytes[..bytes.len() / 2]).unwrap();
        f.flush().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(500));
        assert_eq!(
            t.frames_known(),
            1,
            "{ext}: a half-written frame is not a frame"
        );
        f.write_all(&bytes[bytes.len() / 2..]).unwrap();
        f.write_all(&more).unwrap();
        f.flush().unwrap();
        let t0 = std::time::Instant::now();
        while t.frames_known() < 3 {
            assert!(
                t0.elapsed().as_secs() < 20,
                "{ext}: new frames not found ({} known, {:?})",
                t.frames_known(),
                t.problem()
            );
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        assert!(!t.is_indexed() && t.problem().is_none());
        assert_eq!(t.read(1).unwrap().timestep, Some(1));
        assert_eq!(t.read(2).unwrap().len(), 30);
    }
}

#[test]
fn an_unfinished_convert_to_pvd_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let path = dir.path().join("s.pvd");
    let mut w = TrajectoryWriter::create(&path, None, Commit::AtEnd, Default::default()).unwrap();
    for k in 0..3 {
        w.write(&random_frame(&mut rng, 4, k)).unwrap();
    }
    assert!(dir.path().join("s").join("s_000002.vtp").is_file());
    drop(w);
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "no .pvd, no frame files"
    );
}

#[test]
fn single_frame_formats_refuse_a_second_frame() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let path = dir.path().join("a.ply");
    let mut w = TrajectoryWriter::create(&path, None, Commit::AtEnd, Default::default()).unwrap();
    w.write(&random_frame(&mut rng, 3, 0)).unwrap();
    let e = w
        .write(&random_frame(&mut rng, 3, 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("holds one frame"), "{e}");
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const DUMP: &str = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\nITEM: ATOMS id type x y z\n1 1 1 2 3\n2 1 4 5 6\n";

#[test]
fn a_truncated_last_frame_is_reported_and_earlier_frames_load() {
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        "{DUMP}{DUMP}ITEM: TIMESTEP\n2\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\nITEM: ATOMS id type x y z\n1 1 1 2 3\n"
    );
    let p = write(dir.path(), "t.dump", &text);
    let t = Trajectory::open(&p, None).unwrap();
    assert_eq!(t.wait_indexed(true), 2);
    let problem = t.problem().expect("reported");
    assert!(
        problem.contains("frame 2") && problem.contains("truncated"),
        "{problem}"
    );
    assert_eq!(t.read(1).unwrap().positions[1], [4.0, 5.0, 6.0]);
    let e = t.read(2).unwrap_err().to_string();
    assert!(e.contains("2 frames"), "{e}");

    let xyz = "2\n\nAr 0 0 0\nAr 1 1 1\n2\n\nAr 0 0 0\n";
    let p = write(dir.path(), "t.xyz", xyz);
    let t = Trajectory::open(&p, None).unwrap();
    assert_eq!(t.wait_indexed(true), 1);
    assert!(t.problem().unwrap().contains("truncated"));
}

#[test]
fn bad_input_names_file_frame_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let err = |name: &str, text: &str| -> String {
        let p = write(d, name, text);
        match Trajectory::open(&p, None).and_then(|t| t.read(t.wait_indexed(true).max(1) - 1)) {
            Ok(f) => panic!("{name} read as {f:?}"),
            Err(e) => e.to_string(),
        }
    };
    let e = err("bad.dump", &DUMP.replace("4 5 6", "4 five 6"));
    assert!(
        e.contains("bad.dump: frame 0, line 11") && e.contains("\"five\""),
        "{e}"
    );
    let e = err("cols.dump", &DUMP.replace("4 5 6", "4 5"));
    assert!(
        e.contains("line 11") && e.contains("expected 5 values"),
        "{e}"
    );
    let e = err("count.dump", &(DUMP.replace("ATOMS\n2", "ATOMS\n3") + DUMP));
    assert!(
        e.contains("atom count is wrong") || e.contains("NUMBER OF ATOMS"),
        "{e}"
    );
    let e = err("nan.dump", &DUMP.replace("4 5 6", "4 nan 6"));
    assert!(e.contains("non-finite") && e.contains("particle 1"), "{e}");
    let e = err("nox.dump", &DUMP.replace("id type x y z", "id type q y z"));
    assert!(e.contains("no x column"), "{e}");
    let e = err("huge.xyz", "99999999999999\ncomment\nAr 0 0 0\n");
    assert!(e.contains("truncated") || e.contains("remain"), "{e}");
    let e = err(
        "quote.xyz",
        "1\nProperties=species:S:1:pos:R:3 Lattice=\"1 0 0\nAr 0 0 0\n",
    );
    assert!(
        e.contains("line 2") && e.contains("unterminated quote"),
        "{e}"
    );
    let e = err("count.xyz", "x\n\nAr 0 0 0\n");
    assert!(e.contains("line 1") && e.contains("atom count"), "{e}");
    let e = err("bad.csv", "x,y,z\n1,2,3\n4,,6\n");
    assert!(e.contains("line 3") && e.contains("column y"), "{e}");
    let e = err("short.csv", "x,y,z\n1,2,3\n4,5\n");
    assert!(e.contains("line 3"), "{e}");
    let e = err(
        "bad.ply",
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n",
    );
    assert!(e.contains("bad.ply"), "{e}");
    let e = err(
        "bad.vtk",
        "# vtk DataFile Version 3.0\nt\nASCII\nDATASET POLYDATA\nPOINTS 1000000000 float\n0 0 0\n",
    );
    assert!(e.contains("bytes") && e.contains("truncated"), "{e}");
    let e = err(
        "bad.vtu",
        "<VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid><Piece NumberOfPoints=\"2\"><Points><DataArray NumberOfComponents=\"3\" format=\"ascii\">0 0 0 1 1</DataArray></Points></Piece></UnstructuredGrid></VTKFile>",
    );
    assert!(e.contains("5 values, expected 6"), "{e}");
    let e = err("what.bin", "hello\n");
    assert!(e.contains("cannot tell the format"), "{e}");
    let e = err("r.csv", "x,y,z,radius\n0,0,0,-1\n");
    assert!(e.contains("radius -1"), "{e}");
}

#[test]
fn lammps_columns_scaled_unwrapped_diameter_and_triclinic() {
    let dir = tempfile::tempdir().unwrap();
    let text = "ITEM: TIMESTEP\n7\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS xy xz yz pp pp ff\n0 11 1\n0 10 0\n0 10 0\nITEM: ATOMS type xs ys zs diameter id c_x\n2 0.5 0.5 0.5 0.4 9 3.5\n";
    let f = jostle::io::read_frame(&write(dir.path(), "s.lammpstrj", text), None, 0).unwrap();
    let b = f.bbox.unwrap();
    assert_eq!(b.cell[1][0], 1.0, "xy tilt");
    assert_eq!(b.cell[0][0], 10.0, "lx is the bound minus the tilt");
    assert_eq!(b.pbc, [true, true, false]);
    assert_eq!(f.positions[0], [5.5, 5.0, 5.0]);
    assert_eq!(f.radii.as_deref(), Some(&[0.2][..]));
    assert_eq!(f.timestep, Some(7));
    assert_eq!(f.attribute("c_x"), Some(&Values::Float(vec![3.5])));
    assert_eq!(f.attribute("id"), Some(&Values::Int(vec![9])));

    let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ATOMS id xu yu zu x y z\n1 5 6 7 0.1 0.2 0.3\n";
    let f = jostle::io::read_frame(&write(dir.path(), "u.dump", text), None, 0).unwrap();
    assert_eq!(f.positions[0], [0.1, 0.2, 0.3], "x y z win over xu yu zu");
    assert_eq!(f.attribute("xu"), Some(&Values::Float(vec![5.0])));
}

#[test]
fn an_indexed_trajectory_reads_any_frame_on_demand() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("indexed_trajectory"));
    let dir = tempfile::tempdir().unwrap();
    let frames: Vec<Frame> = (0..40)
        .map(|k| random_frame(&mut rng, 20 + k as usize, k))
        .collect();
    let p = dir.path().join("long.xyz");
    write_frames(&p, &frames, Commit::AtEnd, WriteOptions::default());
    let t = Trajectory::open(&p, None).unwrap();
    assert_eq!(t.wait_indexed(true), 40);
    for k in [39, 0, 17] {
        assert_eq!(t.read(k).unwrap().len(), 20 + k);
    }
}

/// The three defects the users' own tools found (#15), pinned here as well
/// as in the interop suite (tests/interop), which runs the tools themselves.
#[test]
fn outputs_are_what_the_formats_reference_readers_expect() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("reference_readers"));
    let dir = tempfile::tempdir().unwrap();
    let mut frame = random_frame(&mut rng, 5, 3);
    frame.attributes.retain(|a| a.name != "species");
    assert!(matches!(frame.attribute("type"), Some(Values::Int(_))));
    let write = |name: &str, options: WriteOptions| {
        let path = dir.path().join(name);
        write_frames(&path, std::slice::from_ref(&frame), Commit::AtEnd, options);
        std::fs::read_to_string(&path).unwrap()
    };

    // ASE takes extended XYZ species as chemical symbols: never the type
    // number (ASE raised KeyError('1')); the type keeps a column of its own.
    let xyz = write("a.xyz", WriteOptions::default());
    let rows: Vec<&str> = xyz.lines().skip(2).collect();
    assert!(rows.iter().all(|r| r.starts_with("X ")), "{xyz}");
    assert!(xyz.lines().nth(1).unwrap().contains(":type:I:1"), "{xyz}");
    assert!(xyz.lines().nth(1).unwrap().contains(":velo:R:3"), "{xyz}");
    let back = Trajectory::open(&dir.path().join("a.xyz"), None)
        .unwrap()
        .read(0)
        .unwrap();
    assert_eq!(back.attribute("type"), frame.attribute("type"));
    assert_eq!(back.velocities, frame.velocities);

    // MDAnalysis wants each frame to start with ITEM: TIMESTEP: ITEM: TIME
    // only when asked, before the TIMESTEP as LAMMPS writes it.
    let dump = write("a.dump", WriteOptions::default());
    assert!(dump.starts_with("ITEM: TIMESTEP\n3\n"), "{dump}");
    assert!(!dump.contains("ITEM: TIME\n"), "{dump}");
    let timed = write(
        "t.dump",
        WriteOptions {
            dump_time: true,
            ..Default::default()
        },
    );
    assert!(
        timed.starts_with("ITEM: TIME\n1.0833333333333333\nITEM: TIMESTEP\n3\n"),
        "{timed}"
    );

    // .vtp is PolyData with one vertex per particle (VTK's
    // vtkXMLPolyDataReader read jostle's UnstructuredGrid as 0 points).
    let vtp = write("a.vtp", WriteOptions::default());
    assert!(vtp.contains("<VTKFile type=\"PolyData\""), "{vtp}");
    assert!(
        vtp.contains("NumberOfPoints=\"5\" NumberOfVerts=\"5\""),
        "{vtp}"
    );
    assert!(vtp.contains("<Verts>") && !vtp.contains("<Cells>"), "{vtp}");
    let vtu = write("a.vtu", WriteOptions::default());
    assert!(vtu.contains("<VTKFile type=\"UnstructuredGrid\""), "{vtu}");
    assert!(
        vtu.contains("NumberOfCells=\"5\"") && vtu.contains("<Cells>"),
        "{vtu}"
    );
    // Legacy VTK: an unstructured grid of vertex cells (meshio refuses
    // POLYDATA).
    let vtk = write(
        "a.vtk",
        WriteOptions {
            ascii: true,
            ..Default::default()
        },
    );
    assert!(vtk.contains("DATASET UNSTRUCTURED_GRID\n"), "{vtk}");
    assert!(
        vtk.contains("CELLS 5 10\n") && vtk.contains("CELL_TYPES 5\n1\n1\n1\n1\n1\n"),
        "{vtk}"
    );
    for name in ["a.vtp", "a.vtu", "a.vtk"] {
        let back = Trajectory::open(&dir.path().join(name), None)
            .unwrap()
            .read(0)
            .unwrap();
        assert_eq!(back.positions, frame.positions, "{name}");
    }
}

/// Rows `r` of `f`, every column cut alike: one process's piece.
fn rows_of(f: &Frame, r: std::ops::Range<usize>) -> Frame {
    let mut piece = f.clone();
    piece.positions = f.positions[r.clone()].to_vec();
    piece.radii = f.radii.as_ref().map(|v| v[r.clone()].to_vec());
    piece.velocities = f.velocities.as_ref().map(|v| v[r.clone()].to_vec());
    for a in &mut piece.attributes {
        a.values = match &a.values {
            Values::Int(v) => Values::Int(v[r.clone()].to_vec()),
            Values::Float(v) => Values::Float(v[r.clone()].to_vec()),
            Values::Text(v) => Values::Text(v[r.clone()].to_vec()),
        };
    }
    piece
}

/// A `.pvd` of frames in pieces (as runs over MPI write it: each process
/// its `.vtp`, rank 0 a `.pvtp` over them) reads back as whole frames, and
/// bad parallel files get errors naming the problem.
#[test]
fn a_series_of_frames_in_pieces_reads_back_whole() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("pvtp pieces"));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("par.pvd");
    let mut w =
        TrajectoryWriter::create(&path, None, Commit::PerFrame, WriteOptions::default()).unwrap();
    let wanted: Vec<Frame> = (0..3).map(|k| random_frame(&mut rng, 40, 10 * k)).collect();
    let numeric = |f: &Frame| expected(f, Format::Vtp, false);
    for (k, f) in wanted.iter().enumerate() {
        // Three pieces of uneven sizes, the last empty.
        let cuts = [0, 25, 40, 40];
        let pieces: Vec<Frame> = (0..3).map(|p| rows_of(f, cuts[p]..cuts[p + 1])).collect();
        for (p, piece) in pieces.iter().enumerate() {
            TrajectoryWriter::write_piece(&path, k, p, piece).unwrap();
        }
        w.write_pieces(&pieces[0], 3).unwrap();
    }
    w.finish().unwrap();
    let t = Trajectory::open(&path, None).unwrap();
    assert_eq!(t.wait_indexed(true), 3);
    for (k, want) in wanted.iter().enumerate() {
        let mut got = t.read(k).unwrap();
        got.bbox = None;
        let mut want = numeric(want);
        want.bbox = None;
        assert_same(&got, &want, &format!("frame {k}"));
    }
    // One frame's .pvtp on its own is a frame too.
    let one = jostle::io::read_frame(&dir.path().join("par/par_000001.pvtp"), None, 0).unwrap();
    assert_eq!(one.len(), 40);
    // The same from bytes in memory, as the browser page reads them: the
    // .pvd's entries from its text, the pieces a .pvtp names, then the
    // frame with the pieces handed over.
    use jostle::io::vtk;
    let entries = vtk::pvd_entries(&path, &std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(entries, vtk::read_pvd(&path).unwrap());
    let pvtp = &entries[1].file;
    let bytes = std::fs::read(pvtp).unwrap();
    let pieces = vtk::parallel_pieces(pvtp, &bytes)
        .unwrap()
        .expect("parallel");
    assert_eq!(pieces.len(), 3);
    let mut asked = Vec::new();
    let from_memory = vtk::read_xml_with(pvtp, &bytes, &mut |p: &std::path::Path| {
        asked.push(p.to_path_buf());
        Ok(std::fs::read(p).unwrap())
    })
    .unwrap();
    assert_eq!(asked, pieces);
    assert_eq!(from_memory.positions, one.positions);
    let serial = std::fs::read(&pieces[0]).unwrap();
    assert_eq!(vtk::parallel_pieces(&pieces[0], &serial).unwrap(), None);
    // A missing piece, and a piece that is itself parallel.
    std::fs::remove_file(dir.path().join("par/par_000002_p1.vtp")).unwrap();
    let e = t.read(2).unwrap_err().to_string();
    assert!(e.contains("par_000002_p1.vtp"), "{e}");
    std::fs::copy(
        dir.path().join("par/par_000000.pvtp"),
        dir.path().join("par/par_000000_p2.vtp"),
    )
    .unwrap();
    let e = t.read(0).unwrap_err().to_string();
    assert!(e.contains("itself a parallel file"), "{e}");
    // A trajectory is not written as one parallel file (only `run --out`
    // writes one, a final frame).
    let e = TrajectoryWriter::create(
        &dir.path().join("x.pvtp"),
        None,
        Commit::AtEnd,
        WriteOptions::default(),
    )
    .err()
    .expect("refused")
    .to_string();
    assert!(e.contains("written by `jostle run --out` alone"), "{e}");
}

/// One frame in pieces (`run --out x.pvtp` / `x.pvtu`): each process its
/// piece in `x/`, then the parallel file over them; it reads back whole,
/// in the pieces' order.
#[test]
fn one_frame_in_pieces_reads_back_whole_as_pvtp_and_pvtu() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("one frame in pieces"));
    let dir = tempfile::tempdir().unwrap();
    let frame = random_frame(&mut rng, 50, 7);
    for (ext, format) in [("pvtp", Format::Vtp), ("pvtu", Format::Vtu)] {
        let path = dir.path().join(format!("final.{ext}"));
        assert_eq!(jostle::io::parallel_output(&path), Some(format));
        let cuts = [0, 20, 20, 50];
        for p in 0..3 {
            let piece = rows_of(&frame, cuts[p]..cuts[p + 1]);
            jostle::io::write_parallel_piece(&path, p, &piece).unwrap();
        }
        let piece0 = jostle::io::parallel_piece_path(&path, 0);
        assert_eq!(
            piece0,
            dir.path().join(format!("final/final_p0.{}", format.name()))
        );
        jostle::io::write_parallel_file(&path, &frame, 3).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let kind = if format == Format::Vtu {
            "PUnstructuredGrid"
        } else {
            "PPolyData"
        };
        assert!(text.contains(&format!("type=\"{kind}\"")), "{text}");
        assert!(
            text.contains(&format!("Source=\"final/final_p2.{}\"", format.name())),
            "{text}"
        );
        let mut got = jostle::io::read_frame(&path, None, 0).unwrap();
        assert_eq!(got.len(), 50, "{ext}");
        got.bbox = None;
        let mut want = expected(&frame, format, false);
        want.bbox = None;
        assert_same(&got, &want, ext);
        // A missing piece is named.
        std::fs::remove_file(jostle::io::parallel_piece_path(&path, 1)).unwrap();
        let e = jostle::io::read_frame(&path, None, 0)
            .unwrap_err()
            .to_string();
        assert!(e.contains(&format!("final_p1.{}", format.name())), "{e}");
    }
}
