//! Per-type materials and the mixing rule that turns them into the run's
//! [`PairTable`].
//!
//! A run's spheres are of types 0, 1, … (a sphere's type is its
//! `omega.w`; a file's `type` column k is type k − 1, its `species` the
//! material of that name), each made of one [`Material`]. The
//! coefficients of a pair of types are mixed from the two materials:
//!
//! - **E\* and G\* exactly**: 1/E* = (1−νᵢ²)/Eᵢ + (1−νⱼ²)/Eⱼ, 1/G* =
//!   2(2−νᵢ)(1+νᵢ)/Eᵢ + the same of j (a rigid body adds nothing);
//! - **everything else by the geometric mean** √(xᵢ·xⱼ), as LAMMPS `pair
//!   granular` mixes its coefficients (`mix_geom`): hooke stiffnesses,
//!   dampings, restitution, friction, rolling and twisting coefficients (a
//!   rolling or twisting stiffness or damping of 0, "the default", mixes
//!   to 0, the default again; so do surface energies and cohesion energy
//!   densities: a cohesive material with a non-cohesive one mixes to a
//!   non-cohesive pair unless a pair override gives it a strength, as
//!   LAMMPS' `in.pour.flatwall` gives its pair 1–2).
//!
//! A restitution e (either material's, or the pair's override) is turned
//! into the dashpot ratio ζ that rebounds with exactly e under the run's
//! normal model and damping mode
//! ([`damping_ratio_for`](super::analytic::damping_ratio_for)), used
//! normally and tangentially: the run's damping form is then `ratio`.
//!
//! Any coefficient of a pair may be overridden ([`PairOverride`]). The
//! ground and the box walls are one body: [`WallMaterial::Rigid`] (the
//! default: E = ∞, every other coefficient the sphere's own),
//! [`WallMaterial::Particles`] (each sphere meets a wall of its own
//! material, as LAMMPS `fix wall/gran` does: half the rigid wall's E*
//! under hertz) or a named material, mixed like a sphere of it.

use serde::{Deserialize, Serialize};

use super::analytic::damping_ratio_for;
use super::contact::pair::effective_moduli;
use super::{ContactModel, DampingForm, PairCoeffs, PairTable, SimParams};
use crate::Error;

/// The name a [`PairOverride`] gives the ground and the walls.
pub const WALL: &str = "wall";

/// What one type of sphere is made of. Every field but `name` has the
/// default of the matching run option (`--density`, `--youngs`, …).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// The material's name: what a file's `species` column and a pair
    /// override call it.
    pub name: String,
    /// kg/m³. Default 3.7302.
    #[serde(default = "defaults::density")]
    pub density: f32,
    /// hertz: Young's modulus E, Pa. Default 1e7.
    #[serde(default = "defaults::youngs")]
    pub youngs: f32,
    /// hertz: Poisson's ratio ν ∈ (−1, 0.5). Default 0.3.
    #[serde(default = "defaults::poisson")]
    pub poisson: f32,
    /// hooke: normal stiffness k, N/m. Default 8000.
    #[serde(default = "defaults::stiffness")]
    pub stiffness: f32,
    /// hooke + history: tangential stiffness kt, N/m. Default 2/7 of
    /// `stiffness`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangential_stiffness: Option<f32>,
    /// Coefficient of restitution e ∈ [0, 1] of a normal impact, instead
    /// of `damping` and `tangential_damping`. Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restitution: Option<f32>,
    /// Normal damping, in the run's damping form. Default 2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f32>,
    /// Tangential damping, in the run's damping form. Default 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangential_damping: Option<f32>,
    /// Coulomb friction μ. Default 0.5.
    #[serde(default = "defaults::friction")]
    pub friction: f32,
    /// Rolling friction μr. Default 0.
    #[serde(default)]
    pub rolling_friction: f32,
    /// Rolling stiffness, N/m; 0 EPSD. Default 0.
    #[serde(default)]
    pub rolling_stiffness: f32,
    /// Rolling damping, N·s/m. Default 0.
    #[serde(default)]
    pub rolling_damping: f32,
    /// Twisting friction μtw. Default 0.
    #[serde(default)]
    pub twisting_friction: f32,
    /// Twisting stiffness, N·m/rad; 0 Marshall. Default 0.
    #[serde(default)]
    pub twisting_stiffness: f32,
    /// Twisting damping, N·m·s/rad; 0 Marshall. Default 0.
    #[serde(default)]
    pub twisting_damping: f32,
    /// jkr, dmt cohesion: surface energy γ, J/m². Default 0.
    #[serde(default)]
    pub surface_energy: f32,
    /// sjkr cohesion: cohesion energy density k, J/m³. Default 0.
    #[serde(default)]
    pub cohesion_energy_density: f32,
    /// The built-in scenes' and the pour's share of this material, by
    /// number or by mass (`[scene] fraction_by`); the fractions of a list
    /// sum to 1. Default: none (with no fractions every sphere is of the
    /// first material).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fraction: Option<f32>,
    /// The radii of this material's spheres in the built-in scenes and the
    /// pour (`{ kind = "uniform", min = …, max = … }`, `normal` with
    /// `mean`/`std`, `log-normal` with `median`/`sigma`, `discrete` with
    /// `radii` and `weights`, `fixed` with `radius`). Default: the scene's
    /// `radius` or `radius_range`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<super::RadiusDistribution>,
}

pub(crate) mod defaults {
    use crate::sim::SimParams;

    pub fn density() -> f32 {
        SimParams::default().density
    }
    pub fn youngs() -> f32 {
        SimParams::default().youngs
    }
    pub fn poisson() -> f32 {
        SimParams::default().poisson
    }
    pub fn stiffness() -> f32 {
        SimParams::default().stiffness
    }
    pub fn friction() -> f32 {
        SimParams::default().friction
    }
}

impl Material {
    /// The material `p`'s own fields describe (the single material of a
    /// run without a material list), named `name`.
    pub fn of_params(name: &str, p: &SimParams) -> Self {
        Material {
            name: name.into(),
            density: p.density,
            youngs: p.youngs,
            poisson: p.poisson,
            stiffness: p.stiffness,
            tangential_stiffness: Some(p.tangential_stiffness),
            restitution: None,
            damping: Some(p.damping),
            tangential_damping: Some(p.tangential_damping),
            friction: p.friction,
            rolling_friction: p.rolling_friction,
            rolling_stiffness: p.rolling_stiffness,
            rolling_damping: p.rolling_damping,
            twisting_friction: p.twisting_friction,
            twisting_stiffness: p.twisting_stiffness,
            twisting_damping: p.twisting_damping,
            surface_energy: p.surface_energy,
            cohesion_energy_density: p.cohesion_energy_density,
            fraction: None,
            radius: None,
        }
    }

    /// Checks every value; the message names the material, the key, the
    /// value and the limit.
    pub fn validate(&self) -> Result<(), Error> {
        if let Some(f) = self.fraction
            && !(f.is_finite() && (0.0..=1.0).contains(&f))
        {
            return Err(Error::invalid(format!(
                "material {:?}: fraction = {f} must lie in [0, 1]",
                self.name
            )));
        }
        if let Some(r) = &self.radius {
            r.validate(&format!("material {:?}", self.name))?;
        }
        let bad = |key: &str, v: f32, limit: &str| {
            Err(Error::invalid(format!(
                "material {:?}: {key} = {v} {limit}",
                self.name
            )))
        };
        if self.name.is_empty() || self.name == WALL {
            return Err(Error::invalid(format!(
                "a material needs a name other than {:?} and \"{WALL}\" (the ground and walls' name)",
                self.name
            )));
        }
        for (key, v) in [
            ("density", self.density),
            ("youngs", self.youngs),
            ("stiffness", self.stiffness),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(key, v, "must be positive and finite");
            }
        }
        if let Some(kt) = self.tangential_stiffness
            && !(kt.is_finite() && kt > 0.0)
        {
            return bad("tangential_stiffness", kt, "must be positive and finite");
        }
        if !(self.poisson.is_finite() && self.poisson > -1.0 && self.poisson < 0.5) {
            return bad("poisson", self.poisson, "must lie in (−1, 0.5)");
        }
        if let Some(e) = self.restitution {
            if !(e.is_finite() && (0.0..=1.0).contains(&e)) {
                return bad("restitution", e, "must lie in [0, 1]");
            }
            if self.damping.is_some() || self.tangential_damping.is_some() {
                return Err(Error::invalid(format!(
                    "material {:?}: restitution sets the dampings: give it or damping / \
                     tangential_damping, not both",
                    self.name
                )));
            }
        }
        let optional = [
            ("damping", self.damping),
            ("tangential_damping", self.tangential_damping),
        ];
        let plain = [
            ("friction", self.friction),
            ("rolling_friction", self.rolling_friction),
            ("rolling_stiffness", self.rolling_stiffness),
            ("rolling_damping", self.rolling_damping),
            ("twisting_friction", self.twisting_friction),
            ("twisting_stiffness", self.twisting_stiffness),
            ("twisting_damping", self.twisting_damping),
            ("surface_energy", self.surface_energy),
            ("cohesion_energy_density", self.cohesion_energy_density),
        ];
        for (key, v) in optional
            .into_iter()
            .filter_map(|(k, v)| v.map(|v| (k, v)))
            .chain(plain)
        {
            if !(v.is_finite() && v >= 0.0) {
                return bad(key, v, "must be zero or positive and finite");
            }
        }
        Ok(())
    }

    /// The sphere's mass at radius `r`, kg.
    pub fn mass_of(&self, r: f32) -> f32 {
        self.density * 4.0 / 3.0 * std::f32::consts::PI * r * r * r
    }
}

/// What the ground and the box walls are made of.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WallMaterial {
    /// Infinitely stiff (E = ∞); every other coefficient the sphere's own.
    #[default]
    Rigid,
    /// Each sphere meets a wall of its own material (LAMMPS `fix
    /// wall/gran`).
    Particles,
    /// The named material of the list, mixed with the sphere's like a
    /// sphere pair.
    #[serde(untagged)]
    Named(String),
}

/// Coefficients of one pair of materials (or a material and `"wall"`)
/// that replace what the mixing rule gives. Unset fields keep the mixed
/// value.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairOverride {
    /// The two materials' names (either may be `"wall"`).
    pub materials: [String; 2],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangential_stiffness: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restitution: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangential_damping: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling_friction: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling_stiffness: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling_damping: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twisting_friction: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twisting_stiffness: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twisting_damping: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface_energy: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cohesion_energy_density: Option<f32>,
}

/// A run's materials: one per sphere type, the walls', the overrides.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Materials {
    pub list: Vec<Material>,
    pub wall: WallMaterial,
    pub pairs: Vec<PairOverride>,
}

/// The geometric mean, in f64.
fn geom(a: f32, b: f32) -> f32 {
    (f64::from(a) * f64::from(b)).sqrt() as f32
}

/// The mixed value of an optional coefficient: the geometric mean when
/// both give one, else `default` for each side missing.
fn geom_or(a: Option<f32>, b: Option<f32>, default: f32) -> f32 {
    geom(a.unwrap_or(default), b.unwrap_or(default))
}

/// How a pair's dashpots are given: by restitution or by dampings.
enum Dashpots {
    Restitution(f32),
    Dampings(f32, f32),
}

impl Materials {
    /// The index of material `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.list.iter().position(|m| m.name == name)
    }

    /// Whether any material (or override) gives a restitution, so that the
    /// run's damping form is `ratio`.
    pub fn uses_restitution(&self) -> bool {
        self.list.iter().any(|m| m.restitution.is_some())
            || self.pairs.iter().any(|p| p.restitution.is_some())
    }

    /// Checks the list: at least one material, each valid, names unique,
    /// at most [`super::contact::MAX_MATERIALS`] bodies with the walls, the wall's
    /// and the overrides' names known, restitution given by all materials
    /// or none.
    pub fn validate(&self) -> Result<(), Error> {
        if self.list.is_empty() {
            return Err(Error::invalid(
                "the material list is empty: give at least one [[materials]] entry",
            ));
        }
        for (k, m) in self.list.iter().enumerate() {
            m.validate()?;
            if self.list[..k].iter().any(|o| o.name == m.name) {
                return Err(Error::invalid(format!(
                    "material {:?} is named twice: give each material its own name",
                    m.name
                )));
            }
        }
        if self.list.len() + 1 > super::contact::MAX_MATERIALS {
            return Err(Error::invalid(format!(
                "{} materials and the walls are more bodies than the {} a run may have (the \
                 pair table is one 64 KiB GPU uniform): merge materials",
                self.list.len(),
                super::contact::MAX_MATERIALS
            )));
        }
        let with = self.list.iter().filter(|m| m.restitution.is_some()).count();
        if with != 0 && with != self.list.len() {
            return Err(Error::invalid(format!(
                "{with} of {} materials give a restitution and the rest dampings: give every \
                 material a restitution, or none (the run has one damping form)",
                self.list.len()
            )));
        }
        if let WallMaterial::Named(name) = &self.wall
            && self.index_of(name).is_none()
        {
            return Err(Error::invalid(format!(
                "the walls' material {name:?} is not in the material list ({}); use one of \
                 them, \"rigid\" or \"particles\"",
                self.names()
            )));
        }
        for p in &self.pairs {
            for name in &p.materials {
                if name != WALL && self.index_of(name).is_none() {
                    return Err(Error::invalid(format!(
                        "a pair override names material {name:?}, which is not in the \
                         material list ({}) nor \"{WALL}\"",
                        self.names()
                    )));
                }
            }
            if p.materials[0] == WALL && p.materials[1] == WALL {
                return Err(Error::invalid(
                    "a pair override of \"wall\" with \"wall\": walls do not touch each other",
                ));
            }
            let values = [
                ("stiffness", p.stiffness, true),
                ("tangential_stiffness", p.tangential_stiffness, true),
                ("restitution", p.restitution, false),
                ("damping", p.damping, false),
                ("tangential_damping", p.tangential_damping, false),
                ("friction", p.friction, false),
                ("rolling_friction", p.rolling_friction, false),
                ("rolling_stiffness", p.rolling_stiffness, false),
                ("rolling_damping", p.rolling_damping, false),
                ("twisting_friction", p.twisting_friction, false),
                ("twisting_stiffness", p.twisting_stiffness, false),
                ("twisting_damping", p.twisting_damping, false),
                ("surface_energy", p.surface_energy, false),
                ("cohesion_energy_density", p.cohesion_energy_density, false),
            ];
            for (key, v, positive) in values {
                let Some(v) = v else { continue };
                let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
                if !ok || (key == "restitution" && v > 1.0) {
                    return Err(Error::invalid(format!(
                        "the override of {:?} with {:?}: {key} = {v} must be {}",
                        p.materials[0],
                        p.materials[1],
                        if key == "restitution" {
                            "in [0, 1]"
                        } else if positive {
                            "positive and finite"
                        } else {
                            "zero or positive and finite"
                        }
                    )));
                }
            }
            if p.restitution.is_some() && (p.damping.is_some() || p.tangential_damping.is_some()) {
                return Err(Error::invalid(format!(
                    "the override of {:?} with {:?} gives a restitution and dampings: one or \
                     the other",
                    p.materials[0], p.materials[1]
                )));
            }
            if with > 0 && (p.damping.is_some() || p.tangential_damping.is_some()) {
                return Err(Error::invalid(format!(
                    "the override of {:?} with {:?} gives dampings where the materials give \
                     restitutions: give it a restitution",
                    p.materials[0], p.materials[1]
                )));
            }
        }
        Ok(())
    }

    fn names(&self) -> String {
        self.list
            .iter()
            .map(|m| format!("{:?}", m.name))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The pair table of these materials for a run with `p` (whose model
    /// codes choose how restitution becomes a dashpot): `list.len()` types
    /// and one wall body. Checks first.
    pub fn table(&self, p: &SimParams) -> Result<PairTable, Error> {
        self.table_with_walls(p, &[])
    }

    /// [`Materials::table`] with a column more for each of `walls`, the
    /// materials of walls of their own (`[[walls]]`' `material`), after
    /// the ground's.
    pub fn table_with_walls(
        &self,
        p: &SimParams,
        walls: &[WallMaterial],
    ) -> Result<PairTable, Error> {
        self.validate()?;
        for w in walls {
            if let WallMaterial::Named(name) = w
                && self.index_of(name).is_none()
            {
                return Err(Error::invalid(format!(
                    "a wall is made of {name:?}, which is not one of the materials ({})",
                    self.names()
                )));
            }
        }
        let bodies = self.list.len() + 1 + walls.len();
        if bodies > super::contact::pair::MAX_MATERIALS {
            return Err(Error::invalid(format!(
                "{} materials, the ground and {} wall materials are more bodies than the {} a \
                 run may have",
                self.list.len(),
                walls.len(),
                super::contact::pair::MAX_MATERIALS
            )));
        }
        let model = ContactModel::of(p);
        if self.uses_restitution() && model.damping_form != DampingForm::Ratio {
            return Err(Error::invalid(format!(
                "materials that give a restitution need the ratio damping form, not {}",
                model.damping_form.name()
            )));
        }
        let t = self.list.len();
        let mut entries = Vec::with_capacity(t * bodies);
        for i in 0..t {
            for j in 0..bodies {
                let wall = match j.checked_sub(t) {
                    None => None,
                    Some(0) => Some(&self.wall),
                    Some(k) => Some(&walls[k - 1]),
                };
                entries.push(self.pair(i, j, wall, &model));
            }
        }
        Ok(PairTable::new(p, t as u32, entries))
    }

    /// The coefficients of type `i` against body `j`: a sphere type, or
    /// a wall made of `wall`.
    fn pair(
        &self,
        i: usize,
        j: usize,
        wall: Option<&WallMaterial>,
        model: &ContactModel,
    ) -> PairCoeffs {
        let a = &self.list[i];
        let (b, rigid) = match wall {
            None => (&self.list[j], false),
            Some(WallMaterial::Rigid) => (a, true),
            Some(WallMaterial::Particles) => (a, false),
            Some(WallMaterial::Named(name)) => {
                (&self.list[self.index_of(name).unwrap_or(i)], false)
            }
        };
        let wall = wall.is_some();
        let (e_star, g_star) = effective_moduli(
            (a.youngs, a.poisson),
            (!rigid).then_some((b.youngs, b.poisson)),
        );
        let kt = |m: &Material| m.tangential_stiffness.unwrap_or(m.stiffness * 2.0 / 7.0);
        let defaults = SimParams::default();
        let mut dashpots = match (a.restitution, b.restitution) {
            (Some(ea), Some(eb)) => Dashpots::Restitution(geom(ea, eb)),
            _ => Dashpots::Dampings(
                geom_or(a.damping, b.damping, defaults.damping),
                geom_or(
                    a.tangential_damping,
                    b.tangential_damping,
                    defaults.tangential_damping,
                ),
            ),
        };
        let mut k = PairCoeffs {
            stiffness: geom(a.stiffness, b.stiffness),
            tangential_stiffness: geom(kt(a), kt(b)),
            e_star,
            g_star,
            damping: 0.0,
            tangential_damping: 0.0,
            friction: geom(a.friction, b.friction),
            rolling_friction: geom(a.rolling_friction, b.rolling_friction),
            rolling_stiffness: geom(a.rolling_stiffness, b.rolling_stiffness),
            rolling_damping: geom(a.rolling_damping, b.rolling_damping),
            twisting_friction: geom(a.twisting_friction, b.twisting_friction),
            twisting_stiffness: geom(a.twisting_stiffness, b.twisting_stiffness),
            twisting_damping: geom(a.twisting_damping, b.twisting_damping),
            surface_energy: geom(a.surface_energy, b.surface_energy),
            cohesion_energy_density: geom(a.cohesion_energy_density, b.cohesion_energy_density),
            _pad: 0.0,
        };
        let name_j = if wall { WALL } else { b.name.as_str() };
        for o in &self.pairs {
            let [x, y] = [o.materials[0].as_str(), o.materials[1].as_str()];
            if !((x == a.name && y == name_j) || (y == a.name && x == name_j)) {
                continue;
            }
            let set = |field: &mut f32, v: Option<f32>| {
                if let Some(v) = v {
                    *field = v;
                }
            };
            set(&mut k.stiffness, o.stiffness);
            set(&mut k.tangential_stiffness, o.tangential_stiffness);
            set(&mut k.friction, o.friction);
            set(&mut k.rolling_friction, o.rolling_friction);
            set(&mut k.rolling_stiffness, o.rolling_stiffness);
            set(&mut k.rolling_damping, o.rolling_damping);
            set(&mut k.twisting_friction, o.twisting_friction);
            set(&mut k.twisting_stiffness, o.twisting_stiffness);
            set(&mut k.twisting_damping, o.twisting_damping);
            set(&mut k.surface_energy, o.surface_energy);
            set(&mut k.cohesion_energy_density, o.cohesion_energy_density);
            match &mut dashpots {
                Dashpots::Restitution(e) => set(e, o.restitution),
                Dashpots::Dampings(n, t) => {
                    set(n, o.damping);
                    set(t, o.tangential_damping);
                }
            }
        }
        (k.damping, k.tangential_damping) = match dashpots {
            Dashpots::Restitution(e) => {
                let zeta = damping_ratio_for(model.normal, model.damping_mode, f64::from(e)) as f32;
                (zeta, zeta)
            }
            Dashpots::Dampings(n, t) => (n, t),
        };
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glass() -> Material {
        Material {
            name: "glass".into(),
            density: 2500.0,
            youngs: 6.3e10,
            poisson: 0.24,
            friction: 0.4,
            ..Material::of_params("", &SimParams::default())
        }
    }

    fn steel() -> Material {
        Material {
            name: "steel".into(),
            density: 7800.0,
            youngs: 2.0e11,
            poisson: 0.3,
            friction: 0.9,
            rolling_friction: 0.1,
            ..Material::of_params("", &SimParams::default())
        }
    }

    fn dem() -> SimParams {
        SimParams {
            response: 1,
            normal_model: 1,
            ..SimParams::default()
        }
    }

    #[test]
    fn one_material_mixes_to_the_single_material_table() {
        let p = SimParams {
            rolling_friction: 0.2,
            twisting_friction: 0.1,
            ..dem()
        };
        let m = Materials {
            list: vec![Material::of_params("a", &p)],
            ..Materials::default()
        };
        let t = m.table(&p).unwrap();
        let single = PairTable::of(&p);
        assert_eq!((t.types, t.bodies, t.history), (1, 2, 1));
        for (a, b) in t.entries.iter().zip(&single.entries) {
            // Geometric means of equal values, and the same f64 moduli.
            assert_eq!(a, b);
        }
    }

    #[test]
    fn pairs_mix_by_the_stated_rule_and_overrides_win() {
        let p = dem();
        let m = Materials {
            list: vec![glass(), steel()],
            wall: WallMaterial::Named("steel".into()),
            pairs: vec![PairOverride {
                materials: ["steel".into(), "glass".into()],
                friction: Some(0.25),
                ..PairOverride::default()
            }],
        };
        let t = m.table(&p).unwrap();
        assert_eq!((t.types, t.bodies), (2, 3));
        let gs = t.get(0, 1);
        assert_eq!(gs, t.get(1, 0), "symmetric");
        assert_eq!(gs.friction, 0.25, "overridden");
        let (e, _) = effective_moduli((6.3e10, 0.24), Some((2.0e11, 0.3)));
        assert_eq!(gs.e_star, e);
        assert!((gs.rolling_friction - 0.0).abs() < 1e-9, "√(0 · 0.1) = 0");
        let gg = t.get(0, 0);
        assert!((gg.friction - 0.4).abs() < 1e-6);
        // The walls are steel: glass meets them as it meets steel spheres,
        // less the override (which names steel spheres, not the walls).
        let gw = t.get(0, t.wall_body());
        assert_eq!(gw.e_star, e);
        assert!((gw.friction - geom(0.4, 0.9)).abs() < 1e-7);
        // Rigid walls: twice the same-material E*.
        let rigid = Materials {
            wall: WallMaterial::Rigid,
            ..m.clone()
        }
        .table(&p)
        .unwrap();
        assert_eq!(rigid.get(0, 2).e_star, 2.0 * gg.e_star);
        let particles = Materials {
            wall: WallMaterial::Particles,
            ..m
        }
        .table(&p)
        .unwrap();
        assert_eq!(particles.get(0, 2).e_star, gg.e_star);
    }

    #[test]
    fn restitution_becomes_the_ratio_of_the_pairs_e() {
        let p = SimParams {
            damping_form: DampingForm::Ratio.code(),
            ..dem()
        };
        let (mut a, mut b) = (glass(), steel());
        (a.damping, a.tangential_damping, a.restitution) = (None, None, Some(0.9));
        (b.damping, b.tangential_damping, b.restitution) = (None, None, Some(0.4));
        let m = Materials {
            list: vec![a, b],
            ..Materials::default()
        };
        let t = m.table(&p).unwrap();
        let e = geom(0.9, 0.4);
        let zeta = damping_ratio_for(p.normal_model(), p.damping_mode(), f64::from(e)) as f32;
        assert_eq!(t.get(0, 1).damping, zeta);
        assert_eq!(t.get(0, 1).tangential_damping, zeta);
        assert!(
            t.get(0, 0).damping < t.get(1, 1).damping,
            "bouncier glass damps less"
        );
        // Without the ratio form it is refused.
        let err = m.table(&dem()).unwrap_err().to_string();
        assert!(err.contains("ratio damping form"), "{err}");
    }

    #[test]
    fn bad_materials_are_refused_naming_the_key_and_the_limit() {
        let cases: Vec<(Materials, &str)> = vec![
            (Materials::default(), "empty"),
            (
                Materials {
                    list: vec![Material {
                        youngs: 0.0,
                        ..glass()
                    }],
                    ..Materials::default()
                },
                "material \"glass\": youngs = 0 must be positive",
            ),
            (
                Materials {
                    list: vec![Material {
                        poisson: 0.5,
                        ..glass()
                    }],
                    ..Materials::default()
                },
                "poisson = 0.5 must lie in (−1, 0.5)",
            ),
            (
                Materials {
                    list: vec![Material {
                        restitution: Some(1.5),
                        damping: None,
                        tangential_damping: None,
                        ..glass()
                    }],
                    ..Materials::default()
                },
                "restitution = 1.5 must lie in [0, 1]",
            ),
            (
                Materials {
                    list: vec![glass(), glass()],
                    ..Materials::default()
                },
                "named twice",
            ),
            (
                Materials {
                    list: vec![glass()],
                    pairs: vec![PairOverride {
                        materials: ["glass".into(), "brass".into()],
                        ..PairOverride::default()
                    }],
                    ..Materials::default()
                },
                "names material \"brass\"",
            ),
            (
                Materials {
                    list: vec![glass()],
                    wall: WallMaterial::Named("wood".into()),
                    ..Materials::default()
                },
                "walls' material \"wood\"",
            ),
        ];
        for (m, needle) in cases {
            let msg = m.table(&dem()).unwrap_err().to_string();
            assert!(msg.contains(needle), "{msg:?} should say {needle:?}");
        }
    }
}
