//! The numbers of a contact, per pair of bodies: [`PairCoeffs`], and the
//! run's table of them, [`PairTable`], which the GPU engines upload as a
//! uniform (`struct PairTable` in `src/gpu/common.wgsl`).
//!
//! A body is a sphere of a type (0, 1, …, `types` − 1: a sphere's type is
//! its `omega.w`) or a wall material (`types`, …): the ground and the box
//! walls are one rigid wall material, body `types`. Entry (i, j) is
//! `entries[i·bodies + j]` for sphere type i. Derived quantities (E*, G*)
//! are computed once here in f64, so no contact recomputes them.

use bytemuck::{Pod, Zeroable};

use super::ContactModel;
use crate::Error;
use crate::sim::{Response, SimParams};

/// The most bodies (sphere types and wall materials together) a table
/// holds: 31, so that the table (31 × 31 entries of 64 bytes and a
/// 16-byte header, 61,520 bytes) fits the 64 KiB uniform binding every
/// WebGPU device provides. A uniform, not a storage buffer: the contact
/// passes already bind the 10 storage buffers a browser allows a stage.
pub const MAX_MATERIALS: usize = 31;

/// Entries of the GPU table, whatever the run's bodies.
pub const TABLE_ENTRIES: usize = MAX_MATERIALS * MAX_MATERIALS;

/// The coefficients of contacts between two bodies. `#[repr(C)]` and
/// 64 bytes: `struct PairCoeffs` in `src/gpu/common.wgsl` declares it
/// field for field.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PairCoeffs {
    /// hooke: normal stiffness kn, N/m.
    pub stiffness: f32,
    /// hooke + `history`: tangential stiffness kt, N/m.
    pub tangential_stiffness: f32,
    /// hertz: the pair's effective Young's modulus E*, Pa.
    pub e_star: f32,
    /// hertz: the pair's effective shear modulus G*, Pa.
    pub g_star: f32,
    /// Normal damping, in the run's damping form.
    pub damping: f32,
    /// Tangential damping, in the run's damping form.
    pub tangential_damping: f32,
    /// Coulomb friction μ.
    pub friction: f32,
    /// Rolling friction μr; 0 no rolling resistance.
    pub rolling_friction: f32,
    /// Rolling stiffness kr, N/m; 0 EPSD.
    pub rolling_stiffness: f32,
    /// Rolling damping γr, N·s/m.
    pub rolling_damping: f32,
    /// Twisting friction μtw; 0 no twisting resistance.
    pub twisting_friction: f32,
    /// Twisting stiffness, N·m/rad; 0 Marshall.
    pub twisting_stiffness: f32,
    /// Twisting damping, N·m·s/rad; 0 Marshall.
    pub twisting_damping: f32,
    /// jkr, dmt: surface energy γ, J/m²; 0 not cohesive.
    pub surface_energy: f32,
    /// sjkr: cohesion energy density k, J/m³; 0 not cohesive.
    pub cohesion_energy_density: f32,
    pub _pad: f32,
}

/// Effective moduli (E*, G*) of a contact between materials (E, ν) `a`
/// and `b`, `b` = `None` for a rigid body: 1/E* = (1−νa²)/Ea + (1−νb²)/Eb
/// and 1/G* = (2−νa)/Ga + (2−νb)/Gb, G = E/(2(1+ν)), in f64.
pub fn effective_moduli(a: (f32, f32), b: Option<(f32, f32)>) -> (f32, f32) {
    let compliance = |(e, nu): (f32, f32)| {
        let (e, nu) = (f64::from(e), f64::from(nu));
        let g = e / (2.0 * (1.0 + nu));
        ((1.0 - nu * nu) / e, (2.0 - nu) / g)
    };
    let (ea, ga) = compliance(a);
    let (eb, gb) = b.map_or((0.0, 0.0), compliance);
    ((1.0 / (ea + eb)) as f32, (1.0 / (ga + gb)) as f32)
}

/// The GPU table's header (`struct PairTable` in `common.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct PairHeader {
    pub types: u32,
    pub bodies: u32,
    pub history: u32,
    pub _pad: u32,
}

/// The pair coefficients of a run: `types` sphere types, `bodies` −
/// `types` wall materials.
#[derive(Clone, Debug, PartialEq)]
pub struct PairTable {
    /// Sphere types (at least 1).
    pub types: u32,
    /// Sphere types and wall materials.
    pub bodies: u32,
    /// 1 when some contact keeps history under the run's model (a
    /// tangential spring, or some pair with rolling or twisting
    /// resistance): the engines then keep a contact table per sphere.
    pub history: u32,
    /// `types × bodies` entries, row i the contacts of a sphere of type i.
    pub entries: Vec<PairCoeffs>,
}

impl PairTable {
    /// One sphere type and one wall material from `p`'s single material:
    /// every number as `p` gives it, E* and G* of two spheres of the
    /// material and of a sphere against a rigid wall.
    pub fn of(p: &SimParams) -> Self {
        let material = (p.youngs, p.poisson);
        let coeffs = |rigid: bool| {
            let (e_star, g_star) =
                effective_moduli(material, if rigid { None } else { Some(material) });
            PairCoeffs {
                stiffness: p.stiffness,
                tangential_stiffness: p.tangential_stiffness,
                e_star,
                g_star,
                damping: p.damping,
                tangential_damping: p.tangential_damping,
                friction: p.friction,
                rolling_friction: p.rolling_friction,
                rolling_stiffness: p.rolling_stiffness,
                rolling_damping: p.rolling_damping,
                twisting_friction: p.twisting_friction,
                twisting_stiffness: p.twisting_stiffness,
                twisting_damping: p.twisting_damping,
                surface_energy: p.surface_energy,
                cohesion_energy_density: p.cohesion_energy_density,
                _pad: 0.0,
            }
        };
        Self::new(p, 1, vec![coeffs(false), coeffs(true)])
    }

    /// The table of `types` sphere types whose rows are `entries` (each
    /// `entries.len() / types` bodies long), for a run with `p`.
    pub fn new(p: &SimParams, types: u32, entries: Vec<PairCoeffs>) -> Self {
        let bodies = (entries.len() / types.max(1) as usize) as u32;
        PairTable {
            types,
            bodies,
            history: 0,
            entries,
        }
        .for_params(p)
    }

    /// The table with its history flag set for a run with `p`: whether
    /// some contact keeps history under `p`'s model.
    pub fn for_params(mut self, p: &SimParams) -> Self {
        let model = ContactModel::of(p);
        let history =
            p.response() == Response::Dem && self.entries.iter().any(|k| model.needs_history(k));
        self.history = u32::from(history);
        self
    }

    /// The body index of the ground and the box walls.
    pub fn wall_body(&self) -> u32 {
        self.types
    }

    /// The type of a sphere whose `omega.w` is `w` (clamped into the
    /// table, as the shaders clamp it).
    #[inline]
    pub fn type_of(&self, w: f32) -> u32 {
        (w.max(0.0) as u32).min(self.types - 1)
    }

    /// The coefficients between a sphere of type `i` and body `j`.
    #[inline]
    pub fn get(&self, i: u32, j: u32) -> &PairCoeffs {
        &self.entries[(i * self.bodies + j) as usize]
    }

    /// [`PairTable::get`] by value, for a sphere–sphere pair.
    pub fn sphere(&self, i: u32, j: u32) -> PairCoeffs {
        *self.get(i, j)
    }

    /// Checks the table fits the GPU's ([`MAX_MATERIALS`]).
    pub fn validate(&self) -> Result<(), Error> {
        if self.types == 0
            || self.bodies < self.types
            || self.entries.len() != (self.types * self.bodies) as usize
        {
            return Err(Error::invalid(format!(
                "a pair table needs at least one sphere type and no fewer bodies than types \
                 (got {} types, {} bodies)",
                self.types, self.bodies
            )));
        }
        if self.bodies as usize > MAX_MATERIALS {
            return Err(Error::invalid(format!(
                "{} sphere types and wall materials are more than the {MAX_MATERIALS} a run \
                 may have (the pair table is a 64 KiB GPU uniform): merge materials",
                self.bodies
            )));
        }
        Ok(())
    }

    /// The GPU uniform: the header, then every entry, padded to
    /// [`TABLE_ENTRIES`].
    pub fn uniform_bytes(&self) -> Vec<u8> {
        let header = PairHeader {
            types: self.types,
            bodies: self.bodies,
            history: self.history,
            _pad: 0,
        };
        let mut bytes = bytemuck::bytes_of(&header).to_vec();
        let mut entries = self.entries.clone();
        entries.resize(TABLE_ENTRIES, PairCoeffs::default());
        bytes.extend_from_slice(bytemuck::cast_slice(&entries));
        bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moduli_of_two_spheres_and_of_a_rigid_wall() {
        let (e, nu) = (7e10_f32, 0.25_f32);
        let (es, gs) = effective_moduli((e, nu), Some((e, nu)));
        let (ew, gw) = effective_moduli((e, nu), None);
        let (e64, nu64) = (f64::from(e), f64::from(nu));
        let g = e64 / (2.0 * (1.0 + nu64));
        assert!((f64::from(es) - e64 / (2.0 * (1.0 - nu64 * nu64))).abs() < 1e-6 * e64);
        assert!((f64::from(gs) - g / (2.0 * (2.0 - nu64))).abs() < 1e-6 * g);
        assert_eq!(ew, 2.0 * es);
        assert_eq!(gw, 2.0 * gs);
        // Glass on steel: the softer material dominates.
        let (gl, st) = ((6.3e10, 0.24), (2.0e11, 0.3));
        let (mixed, _) = effective_moduli(gl, Some(st));
        let inv = (1.0 - 0.24f64 * 0.24) / 6.3e10 + (1.0 - 0.09) / 2.0e11;
        assert!((f64::from(mixed) * inv - 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_uniform_is_the_header_and_a_full_table_within_64_kib() {
        let t = PairTable::of(&SimParams::default());
        t.validate().unwrap();
        assert_eq!((t.types, t.bodies, t.wall_body()), (1, 2, 1));
        let bytes = t.uniform_bytes();
        assert_eq!(bytes.len(), 16 + TABLE_ENTRIES * 64);
        assert!(bytes.len() <= 65536);
        assert_eq!(std::mem::size_of::<PairCoeffs>(), 64);
        assert_eq!(t.type_of(0.0), 0);
        assert_eq!(t.type_of(7.0), 0, "clamped into the table");
    }
}
