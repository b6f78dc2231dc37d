//! Every parser on mutated fixtures (proptest): bytes flipped, lines cut,
//! duplicated or dropped, numbers swapped for huge, negative or non-finite
//! ones, files truncated. Each must return a frame or an error — never
//! panic, never take long, and never grow the process's peak memory past
//! a bound (an allocation sized by a header number would break one of
//! these). Failing inputs proptest finds
//! are kept in `tests/regressions/fuzz.txt` and replayed first.

use std::path::Path;
use std::time::{Duration, Instant};

use jostle::io::Trajectory;
use proptest::prelude::*;

const FIXTURES: [&str; 15] = [
    "granular.dump",
    "triclinic.lammpstrj",
    "atom.dump",
    "ase.extxyz",
    "ase_plain.xyz",
    "plyfile.ply",
    "plyfile_ascii.ply",
    "meshio.vtu",
    "meshio_ascii.vtu",
    "meshio.vtk",
    "meshio42.vtk",
    "small.csv",
    "vtk_appended_raw_zlib.vtu",
    "vtk_appended_b64.vtu",
    "vtk_legacy_binary.vtk",
];

fn fixture(name: &str) -> Vec<u8> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    std::fs::read(p).unwrap()
}

/// One edit to a file.
#[derive(Clone, Debug)]
enum Edit {
    Byte(usize, u8),
    Truncate(usize),
    DropLine(usize),
    DupLine(usize),
    Number(usize, &'static str),
}

fn edit() -> impl Strategy<Value = Edit> {
    let numbers = prop::sample::select(vec![
        "99999999999999999999",
        "4294967297",
        "-1",
        "0",
        "nan",
        "inf",
        "1e308",
        "-0",
        "18446744073709551615",
        "abc",
        "",
    ]);
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Byte(i, b)),
        any::<usize>().prop_map(Edit::Truncate),
        any::<usize>().prop_map(Edit::DropLine),
        any::<usize>().prop_map(Edit::DupLine),
        (any::<usize>(), numbers).prop_map(|(i, n)| Edit::Number(i, n)),
    ]
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    for e in edits {
        if bytes.is_empty() {
            break;
        }
        let lines: Vec<(usize, usize)> = {
            let mut v = Vec::new();
            let mut start = 0;
            for (i, b) in bytes.iter().enumerate() {
                if *b == b'\n' {
                    v.push((start, i + 1));
                    start = i + 1;
                }
            }
            if start < bytes.len() {
                v.push((start, bytes.len()));
            }
            v
        };
        match e {
            Edit::Byte(i, b) => {
                let n = bytes.len();
                bytes[i % n] = *b;
            }
            Edit::Truncate(i) => {
                let n = bytes.len();
                bytes.truncate(i % n);
            }
            Edit::DropLine(i) => {
                let (a, b) = lines[i % lines.len()];
                bytes.drain(a..b);
            }
            Edit::DupLine(i) => {
                let (a, b) = lines[i % lines.len()];
                let line = bytes[a..b].to_vec();
                bytes.splice(a..a, line);
            }
            Edit::Number(i, n) => {
                // Replace the k-th run of digits.
                let runs: Vec<(usize, usize)> = {
                    let mut v = Vec::new();
                    let mut k = 0;
                    while k < bytes.len() {
                        if bytes[k].is_ascii_digit() {
                            let s = k;
                            while k < bytes.len() && bytes[k].is_ascii_digit() {
                                k += 1;
                            }
                            v.push((s, k));
                        } else {
                            k += 1;
                        }
                    }
                    v
                };
                if !runs.is_empty() {
                    let (a, b) = runs[i % runs.len()];
                    bytes.splice(a..b, n.bytes());
                }
            }
        }
    }
    bytes
}

/// Opens and reads every frame of `bytes` saved as `name`; only errors
/// may come back, and quickly.
fn read_all(dir: &Path, name: &str, bytes: &[u8]) {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    let t0 = Instant::now();
    if let Ok(t) = Trajectory::open(&path, None) {
        let n = t.wait_indexed(true);
        for k in 0..n.min(8) {
            let r = t.read(k);
            if std::env::var_os("FUZZ_DEBUG").is_some() {
                eprintln!("{name} frame {k}: {:?}", r.map(|f| f.len()));
            }
        }
    }
    assert!(
        t0.elapsed() < Duration::from_secs(10),
        "{name}: reading a mutated file took {:?}",
        t0.elapsed()
    );
    // Bounded memory: the fixtures are at most 100 kB, so no reader may
    // have grown this process to a large fraction of a GB.
    if let Some(mb) = jostle::experiments::peak_memory_mb() {
        assert!(mb < 768.0, "{name}: peak memory reached {mb:.0} MB");
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        failure_persistence: Some(Box::new(
            proptest::test_runner::FileFailurePersistence::WithSource("regressions"),
        )),
        ..ProptestConfig::default()
    })]

    #[test]
    fn mutated_fixtures_never_panic(
        which in 0..FIXTURES.len(),
        edits in prop::collection::vec(edit(), 1..6),
    ) {
        let name = FIXTURES[which];
        let bytes = apply(fixture(name), &edits);
        let dir = tempfile::tempdir().unwrap();
        read_all(dir.path(), name, &bytes);
    }
}

/// Header numbers far beyond the file are refused without allocating.
#[test]
fn huge_header_counts_are_refused_quickly() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &str); 5] = [
        (
            "h.dump",
            "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n999999999999\nITEM: ATOMS id x y z\n1 0 0 0\n",
        ),
        ("h.xyz", "999999999999\n\nAr 0 0 0\n"),
        (
            "h.ply",
            "ply\nformat binary_little_endian 1.0\nelement vertex 999999999999\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
        ),
        (
            "h.vtk",
            "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET POLYDATA\nPOINTS 999999999999 double\n",
        ),
        (
            "h.vtu",
            "<VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid><Piece NumberOfPoints=\"999999999999\"><Points><DataArray NumberOfComponents=\"3\" format=\"ascii\">0 0 0</DataArray></Points></Piece></UnstructuredGrid></VTKFile>",
        ),
    ];
    for (name, text) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        let t0 = Instant::now();
        let r = Trajectory::open(&path, None).and_then(|t| t.read(0));
        assert!(r.is_err(), "{name} read");
        assert!(t0.elapsed() < Duration::from_secs(2), "{name} was slow");
    }
}

/// A small real checkpoint (cpu-grid, full model: history and lists),
/// without its trailing checksum.
fn checkpoint_body() -> Vec<u8> {
    use jostle::engines::EngineKind;
    use jostle::sim::SimParams;
    let params = SimParams {
        response: 1,
        tangential_model: 1,
        rolling_friction: 0.1,
        dt: 1e-4,
        ..Default::default()
    };
    let mut state = jostle::sim::ParticleState::default();
    for i in 0..27 {
        let c = glam::Vec3::new((i % 3) as f32, (i / 9) as f32 + 0.6, ((i / 3) % 3) as f32) * 0.095;
        state.positions.push(c.extend(0.05));
        state
            .velocities
            .push(glam::Vec4::new(0.0, 0.0, 0.0, params.mass_of(0.05)));
        state.colours.push(glam::Vec4::ZERO);
        state.omegas.push(glam::Vec4::ZERO);
    }
    let mut e = EngineKind::CpuGrid.build(None, params, &state).unwrap();
    e.run(30).unwrap();
    let c = jostle::io::Checkpoint::of(e.as_mut(), params, 30, "fuzz").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("f.ckpt");
    c.write(&p).unwrap();
    let mut bytes = std::fs::read(&p).unwrap();
    bytes.truncate(bytes.len() - 32);
    bytes
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 512,
        failure_persistence: Some(Box::new(
            proptest::test_runner::FileFailurePersistence::WithSource("regressions"),
        )),
        ..ProptestConfig::default()
    })]

    /// Mutated checkpoints, re-sealed with a valid checksum so the parser
    /// behind it sees them: a checkpoint or an error, never a panic; one
    /// that loads must restart (or be refused) without a panic too.
    #[test]
    fn mutated_checkpoints_never_panic(edits in prop::collection::vec(edit(), 1..6)) {
        use sha2::Digest;
        static BODY: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
        let mut bytes = apply(BODY.get_or_init(checkpoint_body).clone(), &edits);
        let digest = sha2::Sha256::digest(&bytes);
        bytes.extend_from_slice(&digest);
        let t0 = Instant::now();
        if let Ok(c) = jostle::io::Checkpoint::from_bytes(Path::new("m.ckpt"), &bytes) {
            let history = (c.history.slots > 0).then_some(&c.history);
            if let Ok(mut e) = jostle::engines::EngineKind::CpuGrid
                .resume(None, c.params, &c.state, history, &c.resume)
            {
                let _ = e.run(3);
            }
        }
        prop_assert!(t0.elapsed() < Duration::from_secs(10));
    }
}
