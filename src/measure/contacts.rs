//! The contacts of a state one by one (`run --contacts-out`): the two
//! bodies, the contact point and normal, the overlap, the normal and
//! tangential force and whether it slides — the forces the law gives at
//! that state with the history as the tables hold it (what the next step
//! applies) — written as a LAMMPS `dump local` (OVITO reads it as bonds)
//! or as VTK PolyData lines from centre to centre (or to the wall's contact
//! point) with the forces as cell data (force chains in ParaView).

use std::io::Write;

use glam::{Vec3, Vec4Swizzles};

use super::census::{Other, each_contact};
use crate::sim::contact::{contact_force, pair_force};
use crate::sim::geometry::Placed;
use crate::sim::history::ContactHistory;
use crate::sim::{ParticleState, Physics};

/// One contact of a state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRecord {
    /// The sphere (its index in the state) and what it touches.
    pub a: u32,
    pub other: Other,
    /// The contact point, m, and the unit normal from the other body into
    /// sphere `a`.
    pub point: Vec3,
    pub normal: Vec3,
    /// Overlap, m.
    pub overlap: f32,
    /// The force on sphere `a`, N: along the normal, and in the tangent
    /// plane.
    pub normal_force: Vec3,
    pub tangential_force: Vec3,
    /// Whether the tangential force is at the Coulomb limit.
    pub sliding: bool,
    /// The torque on sphere `a` and, for a sphere pair, on the other
    /// sphere (zero for a wall), N·m.
    pub torque_a: Vec3,
    pub torque_b: Vec3,
}

impl ContactRecord {
    /// The body column of the files: 0 another sphere, 1 the ground, 2 a
    /// box wall, 3 + k the wall k of `[[walls]]`.
    pub fn body(&self) -> u32 {
        match self.other {
            Other::Sphere(_) => 0,
            Other::Boundary(0) => 1,
            Other::Boundary(_) => 2,
            Other::Wall(k) => 3 + k,
        }
    }

    /// The other sphere's index, where it is one.
    pub fn b(&self) -> Option<u32> {
        match self.other {
            Other::Sphere(j) => Some(j as u32),
            _ => None,
        }
    }
}

/// Every touching contact of `state` (each pair once, in sphere order),
/// with its forces.
pub fn contact_list(
    state: &ParticleState,
    history: &ContactHistory,
    physics: &Physics,
    walls: &[Placed<'_>],
) -> Vec<ContactRecord> {
    let p = &physics.params;
    let parts = each_contact(
        state,
        history,
        physics,
        walls,
        |out: &mut Vec<ContactRecord>, s| {
            let c = &s.contact;
            let mut h = s.history;
            let (force, torque_a, torque_b) = match s.other {
                Other::Sphere(_) => pair_force(c, s.lever_b, p, s.pair, &mut h),
                _ => {
                    let (f, t) = contact_force(c, p, s.pair, &mut h);
                    (f, t, Vec3::ZERO)
                }
            };
            let along = force.dot(c.n);
            let normal_force = c.n * along;
            let tangential_force = force - normal_force;
            let limit = s.pair.friction * along.abs();
            let sliding = limit > 0.0 && tangential_force.length() >= limit * (1.0 - 1e-5);
            out.push(ContactRecord {
                a: s.i as u32,
                other: s.other,
                point: state.positions[s.i].xyz() - c.n * c.lever,
                normal: c.n,
                overlap: c.overlap,
                normal_force,
                tangential_force,
                sliding,
                torque_a,
                torque_b,
            });
        },
    );
    parts.into_iter().flatten().collect()
}

/// The columns of the dump local: the two spheres' LAMMPS ids (1-based,
/// as the particle dumps number them: OVITO's bonds' `Particle
/// Identifiers.1` and `.2`), the contact point, normal, overlap, normal
/// and tangential force on the first sphere, whether it slides.
pub const DUMP_COLUMNS: &str = "id1 id2 px py pz nx ny nz overlap fnx fny fnz ftx fty ftz sliding";

/// Appends one frame of the sphere–sphere contacts of `records` at `step`
/// as a LAMMPS `dump local` labelled `BONDS` (as `dump_modify label BONDS`
/// writes it: OVITO reads its entries as bonds; the walls' contacts, which
/// name no second sphere, are left to the VTK files), the run's box
/// `bounds` (`pp`/`ff` flags).
pub fn write_dump_local(
    w: &mut impl Write,
    step: u64,
    records: &[ContactRecord],
    (lo, hi, flags): ([f64; 3], [f64; 3], [&str; 3]),
) -> std::io::Result<()> {
    let pairs = records.iter().filter(|r| r.b().is_some()).count();
    writeln!(w, "ITEM: TIMESTEP\n{step}")?;
    writeln!(w, "ITEM: NUMBER OF BONDS\n{pairs}")?;
    writeln!(w, "ITEM: BOX BOUNDS {} {} {}", flags[0], flags[1], flags[2])?;
    for a in 0..3 {
        writeln!(w, "{} {}", lo[a], hi[a])?;
    }
    writeln!(w, "ITEM: BONDS {DUMP_COLUMNS}")?;
    for r in records {
        let Some(b) = r.b() else { continue };
        let (p, n, f, t) = (r.point, r.normal, r.normal_force, r.tangential_force);
        writeln!(
            w,
            "{} {} {} {} {} {} {} {} {} {} {} {} {} {} {} {}",
            r.a + 1,
            b + 1,
            p.x,
            p.y,
            p.z,
            n.x,
            n.y,
            n.z,
            r.overlap,
            f.x,
            f.y,
            f.z,
            t.x,
            t.y,
            t.z,
            u8::from(r.sliding)
        )?;
    }
    Ok(())
}

/// `records` of `state` as VTK PolyData (`.vtp`, ASCII XML): a line per
/// contact from sphere a's centre to sphere b's (the minimum image across
/// periodic axes: the line may leave the box) or to the contact point of a
/// boundary or wall; cell data `normal_force` (|Fn|, N), `force` (Fn + Ft,
/// N), `tangential_force` (N), `overlap` (m), `sliding` and `body`.
pub fn write_contacts_vtp(
    w: &mut impl Write,
    state: &ParticleState,
    records: &[ContactRecord],
) -> std::io::Result<()> {
    vtp_body(w, state, records)
}

fn vtp_body(
    w: &mut impl Write,
    state: &ParticleState,
    records: &[ContactRecord],
) -> std::io::Result<()> {
    let n = records.len();
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n<PolyData>"
    )?;
    writeln!(
        w,
        "<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{n}\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"0\">",
        2 * n
    )?;
    writeln!(
        w,
        "<Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">"
    )?;
    for r in records {
        let pa = state.positions[r.a as usize];
        let a = pa.xyz();
        // The other end: b's centre as the contact saw it (|a − b| = ra +
        // rb − overlap along −n: the minimum image), or the contact point.
        let end = match r.b() {
            Some(b) => a - r.normal * (pa.w + state.positions[b as usize].w - r.overlap),
            None => r.point,
        };
        writeln!(w, "{} {} {} {} {} {}", a.x, a.y, a.z, end.x, end.y, end.z)?;
    }
    writeln!(w, "</DataArray></Points>")?;
    writeln!(
        w,
        "<Lines><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">"
    )?;
    for k in 0..n {
        write!(w, "{} {} ", 2 * k, 2 * k + 1)?;
    }
    writeln!(
        w,
        "\n</DataArray><DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">"
    )?;
    for k in 0..n {
        write!(w, "{} ", 2 * k + 2)?;
    }
    writeln!(w, "\n</DataArray></Lines>")?;
    writeln!(w, "<CellData Scalars=\"normal_force\" Vectors=\"force\">")?;
    type Column = fn(&ContactRecord) -> String;
    let scalars: [(&str, &str, Column); 4] = [
        ("normal_force", "Float32", |r| {
            r.normal_force.length().to_string()
        }),
        ("overlap", "Float32", |r| r.overlap.to_string()),
        ("sliding", "UInt8", |r| u8::from(r.sliding).to_string()),
        ("body", "UInt32", |r| r.body().to_string()),
    ];
    for (name, ty, f) in scalars {
        writeln!(
            w,
            "<DataArray type=\"{ty}\" Name=\"{name}\" format=\"ascii\">"
        )?;
        for r in records {
            write!(w, "{} ", f(r))?;
        }
        writeln!(w, "\n</DataArray>")?;
    }
    type Vector = fn(&ContactRecord) -> Vec3;
    let vectors: [(&str, Vector); 2] = [
        ("force", |r| r.normal_force + r.tangential_force),
        ("tangential_force", |r| r.tangential_force),
    ];
    for (name, pick) in vectors {
        writeln!(
            w,
            "<DataArray type=\"Float32\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
        )?;
        for r in records {
            let v = pick(r);
            write!(w, "{} {} {} ", v.x, v.y, v.z)?;
        }
        writeln!(w, "\n</DataArray>")?;
    }
    writeln!(w, "</CellData>\n</Piece>\n</PolyData>\n</VTKFile>")
}
