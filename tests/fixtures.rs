//! Files written by other tools (LAMMPS, ASE, plyfile, meshio, VTK; see
//! tests/fixtures/make.sh) read by jostle, checked against the values
//! those tools report for themselves (the `*.expected.json` files).

use std::path::{Path, PathBuf};

use jostle::io::{Format, Trajectory, Values};
use serde_json::Value;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn expected(name: &str) -> Value {
    let text = std::fs::read_to_string(fixture(name)).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn num(v: &Value) -> f64 {
    v.as_f64().expect("a number")
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

fn open(name: &str) -> (Trajectory, usize) {
    let t = Trajectory::open(&fixture(name), None).unwrap();
    let n = t.wait_indexed(true);
    assert!(t.problem().is_none(), "{name}: {:?}", t.problem());
    (t, n)
}

#[test]
fn lammps_granular_dump() {
    let e = expected("granular.expected.json");
    let (t, frames) = open("granular.dump");
    assert_eq!(t.format(), Format::Lammps);
    assert_eq!(frames as u64, e["frames"].as_u64().unwrap());
    let last = t.read(frames - 1).unwrap();
    assert_eq!(last.timestep, e["last_step"].as_i64());
    assert_eq!(last.len() as u64, e["atoms"].as_u64().unwrap());
    let b = last.bbox.unwrap();
    assert_eq!(b.bounds(), ([0.0; 3], [8.0, 8.0, 16.0]));
    assert_eq!(b.pbc, [true, true, false], "boundary p p fm");
    // The dump is sorted by id, so atom 1 is the first row. LAMMPS prints
    // six significant digits in dumps, more in `print`.
    assert_eq!(last.attribute("id").unwrap().number(0), Some(1.0));
    let p = last.positions[0];
    assert!(close(p[0], num(&e["x1"]), 1e-5), "{p:?} vs {e}");
    assert!(close(p[2], num(&e["z1"]), 1e-5), "{p:?} vs {e}");
    let v = last.velocities.as_ref().unwrap()[0];
    assert!(close(v[2], num(&e["vz1"]), 1e-4), "{v:?} vs {e}");
    // The radius LAMMPS used: its mass is density 1.9 × 4/3 π r³.
    let r = (3.0 * num(&e["m1"]) / (4.0 * std::f64::consts::PI * 1.9)).cbrt();
    assert!(close(last.radii.as_ref().unwrap()[0], r, 1e-6));
    assert!(matches!(last.attribute("c_ke"), Some(Values::Float(_))));
}

/// A `fix pour` trajectory written by LAMMPS: frame 0 holds no atoms, and
/// the dump has `vz` alone of the velocities, plus the angular velocities
/// (`dump custom … radius xs ys zs id type vz omegax omegay omegaz`).
/// Regression: such a dump was refused ("attribute vz has the name of one
/// of the frame's own columns") and `info` printed `inf … -inf`.
#[test]
fn lammps_pour_with_partial_velocities_and_an_empty_first_frame() {
    let e = expected("pour_partial.expected.json");
    let (t, frames) = open("pour_partial.dump");
    assert_eq!(frames as u64, e["frames"].as_u64().unwrap());
    assert_eq!(t.read(0).unwrap().len(), 0, "fix pour starts empty");
    let last = t.read(frames - 1).unwrap();
    assert_eq!(last.len() as u64, e["atoms"].as_u64().unwrap());
    assert_eq!(last.attribute("id").unwrap().number(0), Some(1.0));
    let v = last.velocities.as_ref().expect("vz alone makes velocities")[0];
    assert!(close(v[2], num(&e["vz1"]), 1e-4), "{v:?} vs {e}");
    assert_eq!((v[0], v[1]), (0.0, 0.0), "missing components are zero");
    assert!(close(last.positions[0][2], num(&e["z1"]), 1e-5));
    // The spins reach the simulation state.
    let state = last.to_state(&jostle::sim::SimParams::default());
    let wx = last.attribute("omegax").unwrap().number(0).unwrap();
    assert!(wx != 0.0 && (f64::from(state.omegas[0].x) - wx).abs() <= 1e-6 * wx.abs().max(1.0));
}

#[test]
fn lammps_triclinic_scaled_and_atom_style_dumps() {
    let e = expected("triclinic.expected.json");
    let (t, frames) = open("triclinic.lammpstrj");
    assert_eq!(frames as u64, e["frames"].as_u64().unwrap());
    let f = t.read(frames - 1).unwrap();
    assert_eq!(f.len() as u64, e["atoms"].as_u64().unwrap());
    let b = f.bbox.unwrap();
    assert!(close(b.cell[0][0], num(&e["lx"]), 1e-12));
    assert!(close(b.cell[1][0], num(&e["xy"]), 1e-12));
    assert!(close(b.cell[2][0], num(&e["xz"]), 1e-12));
    assert!(close(b.cell[2][1], num(&e["yz"]), 1e-12));
    // xs ys zs through the tilted box give LAMMPS' x and y: the same
    // point, up to the periodic image in x that LAMMPS wraps it into after
    // the run.
    let p = f.positions[0];
    let images = (p[0] - num(&e["x1"])) / num(&e["lx"]);
    assert!((images - images.round()).abs() < 1e-5, "{p:?} vs {e}");
    assert!(close(p[1], num(&e["y1"]), 1e-5), "{p:?} vs {e}");
    assert!(f.attribute("xu").is_some(), "unwrapped columns kept");

    let (t, frames) = open("atom.dump");
    assert_eq!(frames, 3);
    let a = t.read(frames - 1).unwrap();
    for (got, want) in a.positions[0].iter().zip(p) {
        assert!(close(*got, want, 1e-5), "dump atom: scaled xs ys zs");
    }
}

#[test]
fn ase_extended_and_plain_xyz() {
    let e = expected("ase.expected.json");
    let (t, frames) = open("ase.extxyz");
    assert_eq!(frames as u64, e["frames"].as_u64().unwrap());
    let f = t.read(frames - 1).unwrap();
    assert_eq!(f.len() as u64, e["atoms"].as_u64().unwrap());
    let cell = f.bbox.unwrap().cell;
    for d in 0..3 {
        for k in 0..3 {
            assert!(close(cell[d][k], num(&e["cell"][d][k]), 1e-9));
        }
    }
    let last = f.positions[f.len() - 1];
    for d in 0..3 {
        assert!(
            close(last[d], num(&e["x_last"][d]), 1e-7),
            "{last:?} vs {e}"
        );
    }
    for d in 0..3 {
        let m = f.attribute(&format!("momenta[{}]", d + 1)).unwrap();
        assert!(close(m.number(0).unwrap(), num(&e["momenta0"][d]), 1e-7));
    }
    let q = f.attribute("initial_charges").unwrap().number(0).unwrap();
    assert!(close(q, num(&e["charge0"]), 1e-7));
    let Some(Values::Text(species)) = f.attribute("species") else {
        panic!("species")
    };
    assert!(species.iter().all(|s| s == "Cu"));
    assert_eq!(f.timestep, Some(20), "ASE's step= key");

    let (t, _) = open("ase_plain.xyz");
    let f = t.read(0).unwrap();
    for d in 0..3 {
        assert!(close(f.positions[0][d], num(&e["plain_x0"][d]), 1e-7));
    }
}

#[test]
fn plyfile_binary_and_ascii() {
    let e = expected("plyfile.expected.json");
    let (t, _) = open("plyfile.ply");
    let f = t.read(0).unwrap();
    assert_eq!(f.len() as u64, e["vertices"].as_u64().unwrap());
    // serde_json may round the last bit of a decimal: compare to 1e-15.
    assert!(close(f.positions[0][0], num(&e["x0"]), 1e-15));
    assert_eq!(
        f.attribute("red").unwrap().number(5),
        Some(num(&e["red5"])),
        "uchar colours"
    );
    let i = f
        .attribute("intensity")
        .unwrap()
        .number(f.len() - 1)
        .unwrap();
    assert!(close(i, num(&e["intensity_last"]), 1e-15));
    let (t, _) = open("plyfile_ascii.ply");
    let a = t.read(0).unwrap();
    assert_eq!(a.len(), 8);
    assert!(close(a.positions[0][0], num(&e["x0"]), 1e-6));
}

#[test]
fn meshio_vtu_and_vtk() {
    let e = expected("meshio.expected.json");
    for name in [
        "meshio.vtu",
        "meshio_ascii.vtu",
        "meshio.vtk",
        "meshio42.vtk",
    ] {
        let (t, _) = open(name);
        let f = t.read(0).unwrap_or_else(|err| panic!("{name}: {err}"));
        assert_eq!(f.len() as u64, e["points"].as_u64().unwrap(), "{name}");
        let p = f.positions[f.len() - 1];
        let v = f.velocities.as_ref().expect("velocity array")[0];
        for d in 0..3 {
            assert!(close(p[d], num(&e["p_last"][d]), 1e-12), "{name}: {p:?}");
            assert!(close(v[d], num(&e["v0"][d]), 1e-12), "{name}: {v:?}");
        }
        assert!(
            close(f.radii.as_ref().unwrap()[3], num(&e["r3"]), 1e-12),
            "{name}"
        );
    }
}

#[test]
fn vtk_library_writers_in_every_mode() {
    let e = expected("vtk.expected.json");
    for name in e["files"].as_array().unwrap() {
        let name = name.as_str().unwrap();
        let (t, _) = open(name);
        let f = t.read(0).unwrap_or_else(|err| panic!("{name}: {err}"));
        assert_eq!(f.len() as u64, e["points"].as_u64().unwrap(), "{name}");
        let p = f.positions[7];
        let v = f.velocities.as_ref().expect("velocity")[f.len() - 1];
        for d in 0..3 {
            assert!(close(p[d], num(&e["p7"][d]), 1e-12), "{name}: {p:?}");
            assert!(close(v[d], num(&e["v_last"][d]), 1e-12), "{name}: {v:?}");
        }
        assert!(
            close(f.radii.as_ref().unwrap()[0], num(&e["r0"]), 1e-12),
            "{name}"
        );
        assert_eq!(
            f.attribute("kind").and_then(|k| k.number(3)),
            Some(num(&e["kind3"])),
            "{name}: an Int32 array"
        );
    }
}
