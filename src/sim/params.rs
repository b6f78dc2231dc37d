//! The simulation parameters, shared with the shaders as a uniform.

use bytemuck::{Pod, Zeroable};

use super::contact::{CohesionModel, DampingForm, DampingMode, NormalModel, TangentialModel};
use crate::Error;

/// The largest `contact_slots` accepted.
pub const MAX_CONTACT_SLOTS: u32 = 128;

/// Physical parameters of a step, and the few settings that shape a run.
///
/// This struct is `#[repr(C)]` and [`Pod`]: the GPU engines upload it as is,
/// and `src/gpu/common.wgsl` declares `struct SimParams` field for field
/// (a test checks the two stay in step). Units are SI.
///
/// | field | default |
/// |---|---|
/// | `gravity` | (0, −9.81, 0) m/s² |
/// | `dt` | 0.005 s |
/// | `ground_height` | 0 m |
/// | `restitution` | 0.8 |
/// | `radius` | 0.05 m |
/// | `workgroup_size` | 128 |
/// | `seed` | 1 |
/// | `response` | 0 (`none`: detection only, as in the paper) |
/// | `stiffness` | 8000 N/m |
/// | `damping` | 2 N·s/m |
/// | `tangential_damping` | 1 N·s/m |
/// | `friction` | 0.5 |
/// | `density` | 3.7302 kg/m³ (a 0.1 m sphere weighs 1/64 kg, as in `bench fall`) |
/// | `wall_half_extent` | 0 (no walls) |
/// | `normal_model` | 0 (`hooke`) |
/// | `tangential_model` | 0 (`viscous`) |
/// | `damping_mode` | 0 (`closing`: dashpot while the contact closes) |
/// | `damping_form` | 0 (`absolute`: γ in N·s/m) |
/// | `tangential_stiffness` | 2/7 of the default k: 2285.714 N/m |
/// | `youngs` | 1e7 Pa |
/// | `poisson` | 0.3 |
/// | `rolling_friction` | 0 (no rolling resistance) |
/// | `rolling_stiffness` | 0 (EPSD: 2.25·μr²·kn) |
/// | `rolling_damping` | 0 N·s/m |
/// | `contact_slots` | 16 contacts per sphere |
/// | `periodic` | 0 (no periodic axis) |
/// | `period` | (0, 0) m |
/// | `twisting_friction` | 0 (no twisting resistance) |
/// | `twisting_stiffness` | 0 (Marshall: 0.5·kt·a²) |
/// | `twisting_damping` | 0 (Marshall: 0.5·γt·a²) |
/// | `cohesion_model` | 0 (`none`) |
/// | `surface_energy` | 0 J/m² (not cohesive) |
/// | `cohesion_energy_density` | 0 J/m³ (not cohesive) |
/// | `cohesion_reach` | 0 m (set by the engines from the radii) |
///
/// The contact law itself (how these combine, every formula and sign) is
/// documented in [`super::contact`].
///
/// ## Choosing dt for `dem`
///
/// A contact between spheres of mass m lasts about t_c = π·√(m_eff/k), with
/// m_eff = m/2 for two equal spheres (m for a sphere on the ground).
/// Symplectic Euler needs many steps per contact to be accurate and blows
/// up beyond dt ≈ t_c/1.6; jostle asks for dt ≤ t_c/10
/// ([`SimParams::dem_dt_bound`]) and warns above it. The bench-fall spheres
/// (r = 0.1 m, m = 1/64 kg, k = 8000 N/m) have t_c ≈ 3.1 ms, so dt = 1e-4 s.
/// The dashpots are explicit too: with γ N·s/m per contact and a dozen
/// contacts, dt must stay under m_eff/(12·γ) (3.3e-4 s there).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SimParams {
    /// Gravitational acceleration, m/s². Default (0, −9.81, 0).
    pub gravity: [f32; 3],
    /// Time step of the explicit Euler integration, s. Default 0.005.
    pub dt: f32,
    /// Height h of the ground plane y = h, m. Default 0.
    pub ground_height: f32,
    /// Coefficient of restitution of the ground bounce: the normal velocity
    /// is reversed and scaled by this. 1 is perfectly elastic, 0 stops the
    /// sphere dead. Default 0.8.
    pub restitution: f32,
    /// Radius given to every sphere by the built-in scenes, m. The state
    /// keeps a radius per sphere (`position.w`), so loaded or later
    /// polydisperse scenes may differ. Default 0.05.
    pub radius: f32,
    /// Invocations per workgroup (n in the paper's m×n) for the GPU engines,
    /// a power of two; also how the `aligned` scene groups its spheres.
    /// Default 128.
    pub workgroup_size: u32,
    /// Seed of the scene generator: the same seed gives the same scene on
    /// every engine. Default 1.
    pub seed: u32,
    /// Sphere–sphere response: [`Response::None`] (0, the paper's
    /// detection only, ground bounce by restitution) or [`Response::Dem`]
    /// (1, spring–dashpot contact forces for spheres, ground and walls).
    pub response: u32,
    /// `dem`: normal spring stiffness k, N/m. Default 8000.
    pub stiffness: f32,
    /// `dem`: normal dashpot γn, N·s/m, acting while the contact closes
    /// (so a contact never pulls). Default 2.
    pub damping: f32,
    /// `dem`: tangential viscous coefficient γt, N·s/m, the tangential
    /// force capped by Coulomb friction μ·|Fn|. Default 1.
    pub tangential_damping: f32,
    /// `dem`: Coulomb friction coefficient μ. Default 0.5.
    pub friction: f32,
    /// Density the scenes give spheres their mass from (velocity.w =
    /// ρ·4/3·π·r³), kg/m³. Default 3.7302.
    pub density: f32,
    /// `dem`: half-width of optional box walls at |x| = |z| = L around the
    /// origin, m; 0 means open sides. Default 0.
    pub wall_half_extent: f32,
    /// `dem`: normal force model, [`NormalModel`] code: 0 `hooke` (linear
    /// spring k = `stiffness`), 1 `hertz` (from `youngs` and `poisson`).
    /// Default 0.
    pub normal_model: u32,
    /// `dem`: tangential model, [`TangentialModel`] code: 0 `viscous`
    /// (−γt·vt capped by μ·|Fn|, LAMMPS `linear_nohistory`), 1 `history`
    /// (a spring on the accumulated tangential displacement, kept per
    /// contact: Cundall–Strack for hooke, Mindlin for hertz). Default 0.
    pub tangential_model: u32,
    /// `dem`: when the normal dashpot acts, [`DampingMode`] code: 0
    /// `closing` (only while the contact closes), 1 `always` (the force may
    /// pull at the end of a contact, LAMMPS' default), 2 `no-tension`
    /// (always, but the total normal force is clamped at ≥ 0, LAMMPS
    /// `limit_damping`). Default 0.
    pub damping_mode: u32,
    /// `dem`: what `damping` and `tangential_damping` hold, [`DampingForm`]
    /// code: 0 `absolute` (N·s/m), 1 `per-mass` (1/s, multiplied by the
    /// contact's effective mass m*, LAMMPS' γ form), 2 `ratio` (a
    /// dimensionless ζ: γ = 2ζ·√(k·m*), the form `--restitution-coeff`
    /// sets). Default 0.
    pub damping_form: u32,
    /// `dem` + hooke + `history`: tangential spring stiffness kt, N/m.
    /// Default 2/7 of the default normal stiffness (2285.714), as LAMMPS
    /// `gran/hooke/history` with `kt NULL`.
    pub tangential_stiffness: f32,
    /// `dem` + hertz: Young's modulus E of the spheres (and walls), Pa.
    /// Default 1e7.
    pub youngs: f32,
    /// `dem` + hertz: Poisson's ratio ν, in (−1, 0.5). Default 0.3.
    pub poisson: f32,
    /// `dem`: rolling friction coefficient μr (a torque opposing relative
    /// rolling, capped at μr·R*·|Fn|); 0 turns rolling resistance off.
    /// Default 0.
    pub rolling_friction: f32,
    /// `dem`: rolling spring stiffness kr, N/m; 0 takes the EPSD value
    /// 2.25·μr²·kn (Wensrich & Katterfeld 2012), kn the normal secant
    /// stiffness of the contact. Default 0.
    pub rolling_stiffness: f32,
    /// `dem`: rolling dashpot γr, N·s/m. Default 0.
    pub rolling_damping: f32,
    /// `dem`: capacity of each sphere's contact table (contacts with
    /// history, walls included). A sphere that touches more is reported as
    /// an error naming it. Default 16 (12 equal neighbours, the kissing
    /// number, plus a corner of ground and two walls).
    pub contact_slots: u32,
    /// Periodic horizontal axes, a bit mask: 1 = x, 2 = z. Along a
    /// periodic axis positions wrap into [−L/2, L/2) (L from `period`),
    /// contacts use the minimum image, and the walls of that axis are
    /// off. Default 0.
    pub periodic: u32,
    /// Lengths (Lx, Lz) of the periodic domain, m, centred on the origin;
    /// each at least two largest diameters. Default (0, 0).
    pub period: [f32; 2],
    /// `dem`: twisting friction coefficient μtw: the torque about the
    /// contact normal that resists relative spin about it is capped at
    /// μtw·a·|Fn| (a the contact radius; Marshall's model takes
    /// μtw = 2/3·μ). 0 turns twisting resistance off. Default 0.
    pub twisting_friction: f32,
    /// `dem`: twisting spring stiffness ktw, N·m/rad; 0 takes Marshall's
    /// 0.5·kt·a² (kt the tangential stiffness of the contact). Default 0.
    pub twisting_stiffness: f32,
    /// `dem`: twisting dashpot γtw, N·m·s/rad; 0 takes Marshall's
    /// 0.5·γt·a². Default 0.
    pub twisting_damping: f32,
    /// `dem`: cohesion, 0 none, 1 jkr, 2 dmt, 3 sjkr
    /// ([`super::contact::CohesionModel`]). Default 0.
    pub cohesion_model: u32,
    /// `dem` + jkr or dmt: the single material's surface energy γ, J/m²
    /// (LAMMPS' `jkr`/`dmt` coefficient; work of adhesion 2γ). Default 0.
    pub surface_energy: f32,
    /// `dem` + sjkr: the single material's cohesion energy density k,
    /// J/m³. Default 0.
    pub cohesion_energy_density: f32,
    /// How far beyond touching detection looks, m: the deepest JKR snap
    /// of the run's pairs at its largest radius
    /// ([`super::contact::cohesion::jkr_reach`]), set by each engine from
    /// its spheres; 0 without JKR. Default 0.
    pub cohesion_reach: f32,
    /// Keeps the struct a multiple of 16 bytes, as the uniform needs.
    pub _pad: [u32; 3],
}

/// Bit of [`SimParams::periodic`] for x.
pub const PERIODIC_X: u32 = 1;
/// Bit of [`SimParams::periodic`] for z.
pub const PERIODIC_Z: u32 = 2;

/// Sphere–sphere response.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Response {
    /// Detection only, as in the paper; the ground bounces by restitution.
    None,
    /// Linear spring–dashpot contact forces (sphere–sphere, ground, walls),
    /// semi-implicit Euler.
    Dem,
}

impl Response {
    pub fn code(self) -> u32 {
        match self {
            Response::None => 0,
            Response::Dem => 1,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Response::None => "none",
            Response::Dem => "dem",
        }
    }
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            gravity: [0.0, -9.81, 0.0],
            dt: 0.005,
            ground_height: 0.0,
            restitution: 0.8,
            radius: 0.05,
            workgroup_size: 128,
            seed: 1,
            response: 0,
            stiffness: 8000.0,
            damping: 2.0,
            tangential_damping: 1.0,
            friction: 0.5,
            density: 3.7302,
            wall_half_extent: 0.0,
            normal_model: 0,
            tangential_model: 0,
            damping_mode: 0,
            damping_form: 0,
            tangential_stiffness: 8000.0 * 2.0 / 7.0,
            youngs: 1e7,
            poisson: 0.3,
            rolling_friction: 0.0,
            rolling_stiffness: 0.0,
            rolling_damping: 0.0,
            contact_slots: 16,
            periodic: 0,
            period: [0.0; 2],
            twisting_friction: 0.0,
            twisting_stiffness: 0.0,
            twisting_damping: 0.0,
            cohesion_model: 0,
            surface_energy: 0.0,
            cohesion_energy_density: 0.0,
            cohesion_reach: 0.0,
            _pad: [0; 3],
        }
    }
}

impl SimParams {
    /// Checks every field, so that no engine ever sees a value it cannot
    /// handle. The message names the value, the allowed range and the flag
    /// that sets it.
    /// Every setting as (name, value) in field order, models by name: what
    /// `info` shows of a checkpoint.
    pub fn settings(&self) -> Vec<(String, String)> {
        let name = |code: u32, of: Option<&'static str>| {
            of.map_or_else(|| format!("code {code}"), str::to_string)
        };
        let v3 = |v: [f32; 3]| format!("{} {} {}", v[0], v[1], v[2]);
        vec![
            ("gravity", v3(self.gravity)),
            ("dt", self.dt.to_string()),
            ("ground_height", self.ground_height.to_string()),
            ("restitution", self.restitution.to_string()),
            ("radius", self.radius.to_string()),
            ("workgroup_size", self.workgroup_size.to_string()),
            ("seed", self.seed.to_string()),
            ("response", self.response().name().to_string()),
            ("stiffness", self.stiffness.to_string()),
            ("damping", self.damping.to_string()),
            ("tangential_damping", self.tangential_damping.to_string()),
            ("friction", self.friction.to_string()),
            ("density", self.density.to_string()),
            ("wall_half_extent", self.wall_half_extent.to_string()),
            (
                "normal_model",
                name(
                    self.normal_model,
                    NormalModel::from_code(self.normal_model).map(NormalModel::name),
                ),
            ),
            (
                "tangential_model",
                name(
                    self.tangential_model,
                    TangentialModel::from_code(self.tangential_model).map(TangentialModel::name),
                ),
            ),
            (
                "damping_mode",
                name(
                    self.damping_mode,
                    DampingMode::from_code(self.damping_mode).map(DampingMode::name),
                ),
            ),
            (
                "damping_form",
                name(
                    self.damping_form,
                    DampingForm::from_code(self.damping_form).map(DampingForm::name),
                ),
            ),
            (
                "tangential_stiffness",
                self.tangential_stiffness.to_string(),
            ),
            ("youngs", self.youngs.to_string()),
            ("poisson", self.poisson.to_string()),
            ("rolling_friction", self.rolling_friction.to_string()),
            ("rolling_stiffness", self.rolling_stiffness.to_string()),
            ("rolling_damping", self.rolling_damping.to_string()),
            ("contact_slots", self.contact_slots.to_string()),
            ("periodic", self.periodic.to_string()),
            ("period", format!("{} {}", self.period[0], self.period[1])),
            ("twisting_friction", self.twisting_friction.to_string()),
            ("twisting_stiffness", self.twisting_stiffness.to_string()),
            ("twisting_damping", self.twisting_damping.to_string()),
            (
                "cohesion_model",
                name(
                    self.cohesion_model,
                    CohesionModel::from_code(self.cohesion_model).map(CohesionModel::name),
                ),
            ),
            ("surface_energy", self.surface_energy.to_string()),
            (
                "cohesion_energy_density",
                self.cohesion_energy_density.to_string(),
            ),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
    }

    pub fn validate(&self) -> Result<(), Error> {
        if self.gravity.iter().any(|g| !g.is_finite()) {
            return Err(Error::invalid(format!(
                "gravity {:?} is not finite: give three finite numbers (--gravity X,Y,Z)",
                self.gravity
            )));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(Error::invalid(format!(
                "dt = {} is not a positive finite time step: use e.g. --dt 0.005",
                self.dt
            )));
        }
        if !self.ground_height.is_finite() {
            return Err(Error::invalid(format!(
                "ground height {} is not finite (--ground)",
                self.ground_height
            )));
        }
        if !(self.restitution.is_finite() && (0.0..=1.0).contains(&self.restitution)) {
            return Err(Error::invalid(format!(
                "restitution = {} is outside [0, 1]: use e.g. --restitution 0.8",
                self.restitution
            )));
        }
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(Error::invalid(format!(
                "radius = {} must be a positive finite length in metres: use e.g. --radius 0.05",
                self.radius
            )));
        }
        if !self.workgroup_size.is_power_of_two() {
            return Err(Error::invalid(format!(
                "workgroup size {} is not a power of two: use one of 8, 16, 32, 64, 128, 256 (--workgroup-size)",
                self.workgroup_size
            )));
        }
        if self.response > 1 {
            return Err(Error::invalid(format!(
                "response code {} is not none (0) or dem (1)",
                self.response
            )));
        }
        let models = [
            ("normal model", self.normal_model, 1, "--normal hooke|hertz"),
            (
                "tangential model",
                self.tangential_model,
                1,
                "--tangential viscous|history",
            ),
            (
                "damping mode",
                self.damping_mode,
                2,
                "--damping-mode closing|always|no-tension",
            ),
            (
                "damping form",
                self.damping_form,
                2,
                "--damping-form absolute|per-mass|ratio",
            ),
            (
                "cohesion model",
                self.cohesion_model,
                3,
                "--cohesion none|jkr|dmt|sjkr",
            ),
        ];
        for (name, code, max, flag) in models {
            if code > max {
                return Err(Error::invalid(format!(
                    "{name} code {code} is not one of 0..={max} ({flag})"
                )));
            }
        }
        if !(self.youngs.is_finite() && self.youngs > 0.0) {
            return Err(Error::invalid(format!(
                "Young's modulus E = {} must be positive and finite, in Pa (--youngs, e.g. 7e10)",
                self.youngs
            )));
        }
        if !(self.poisson.is_finite() && self.poisson > -1.0 && self.poisson < 0.5) {
            return Err(Error::invalid(format!(
                "Poisson's ratio ν = {} must lie in (−1, 0.5) (--poisson, e.g. 0.3)",
                self.poisson
            )));
        }
        if self.periodic > (PERIODIC_X | PERIODIC_Z) {
            return Err(Error::invalid(format!(
                "periodic mask {} names axes other than x (1) and z (2) (--periodic x,z)",
                self.periodic
            )));
        }
        for (bit, axis, l) in [
            (PERIODIC_X, "x", self.period[0]),
            (PERIODIC_Z, "z", self.period[1]),
        ] {
            if self.periodic & bit != 0 && !(l.is_finite() && l > 0.0) {
                return Err(Error::invalid(format!(
                    "periodic along {axis} needs a positive domain length, not {l} (--domain Lx,Lz)"
                )));
            }
        }
        if !(1..=MAX_CONTACT_SLOTS).contains(&self.contact_slots) {
            return Err(Error::invalid(format!(
                "contact slots = {} must lie in 1..={MAX_CONTACT_SLOTS} (--contact-slots)",
                self.contact_slots
            )));
        }
        let positive = [
            ("stiffness", self.stiffness, "--stiffness"),
            ("density", self.density, "--density"),
            (
                "tangential stiffness",
                self.tangential_stiffness,
                "--tangential-stiffness",
            ),
        ];
        for (name, v, flag) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(format!(
                    "{name} = {v} must be positive and finite ({flag})"
                )));
            }
        }
        let non_negative = [
            ("damping", self.damping, "--damping"),
            (
                "tangential damping",
                self.tangential_damping,
                "--tangential-damping",
            ),
            ("friction", self.friction, "--friction"),
            ("wall half-extent", self.wall_half_extent, "--walls"),
            (
                "rolling friction μr",
                self.rolling_friction,
                "--rolling-friction",
            ),
            (
                "rolling stiffness",
                self.rolling_stiffness,
                "--rolling-stiffness",
            ),
            ("rolling damping", self.rolling_damping, "--rolling-damping"),
            (
                "twisting friction μtw",
                self.twisting_friction,
                "--twisting-friction",
            ),
            (
                "twisting stiffness",
                self.twisting_stiffness,
                "--twisting-stiffness",
            ),
            (
                "twisting damping",
                self.twisting_damping,
                "--twisting-damping",
            ),
            ("surface energy γ", self.surface_energy, "--surface-energy"),
            (
                "cohesion energy density",
                self.cohesion_energy_density,
                "--cohesion-energy-density",
            ),
            ("cohesion reach", self.cohesion_reach, "(set by the engine)"),
        ];
        for (name, v, flag) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(format!(
                    "{name} = {v} must be zero or positive and finite ({flag})"
                )));
            }
        }
        let cohesion = self.cohesion_model();
        if matches!(cohesion, CohesionModel::Jkr | CohesionModel::Dmt)
            && self.normal_model() != NormalModel::Hertz
        {
            return Err(Error::invalid(format!(
                "cohesion {} is a Hertzian theory: it needs --normal hertz",
                cohesion.name()
            )));
        }
        if cohesion != CohesionModel::None && self.damping_mode() == DampingMode::NoTension {
            return Err(Error::invalid(format!(
                "cohesion {} pulls the spheres together, which the no-tension damping mode \
                 would cut: use --damping-mode closing or always",
                cohesion.name()
            )));
        }
        Ok(())
    }

    /// The response mode.
    pub fn response(&self) -> Response {
        if self.response == 1 {
            Response::Dem
        } else {
            Response::None
        }
    }

    /// Sets the damping from a coefficient of restitution e ∈ [0, 1]: the
    /// `ratio` form with the ζ whose normal impact rebounds with e under
    /// this normal model and damping mode
    /// ([`analytic::damping_ratio_for`](super::analytic::damping_ratio_for)),
    /// the same ζ tangentially.
    pub fn set_restitution_coeff(&mut self, e: f32) -> Result<(), Error> {
        if !(e.is_finite() && (0.0..=1.0).contains(&e)) {
            return Err(Error::invalid(format!(
                "coefficient of restitution e = {e} is outside [0, 1] (--restitution-coeff)"
            )));
        }
        let zeta = super::analytic::damping_ratio_for(
            self.normal_model(),
            self.damping_mode(),
            f64::from(e),
        ) as f32;
        self.damping_form = DampingForm::Ratio.code();
        self.damping = zeta;
        self.tangential_damping = zeta;
        Ok(())
    }

    /// The normal model.
    pub fn normal_model(&self) -> NormalModel {
        NormalModel::from_code(self.normal_model).unwrap_or(NormalModel::Hooke)
    }

    /// The tangential model.
    pub fn tangential_model(&self) -> TangentialModel {
        TangentialModel::from_code(self.tangential_model).unwrap_or(TangentialModel::Viscous)
    }

    /// The cohesion model.
    pub fn cohesion_model(&self) -> CohesionModel {
        CohesionModel::from_code(self.cohesion_model).unwrap_or(CohesionModel::None)
    }

    /// When the normal dashpot acts.
    pub fn damping_mode(&self) -> DampingMode {
        DampingMode::from_code(self.damping_mode).unwrap_or(DampingMode::Closing)
    }

    /// What the damping coefficients hold.
    pub fn damping_form(&self) -> DampingForm {
        DampingForm::from_code(self.damping_form).unwrap_or(DampingForm::Absolute)
    }

    /// Whether contacts keep history (a tangential spring, or rolling
    /// resistance), so the engines keep a contact table per sphere.
    pub fn needs_history(&self) -> bool {
        self.response() == Response::Dem
            && (self.tangential_model() == TangentialModel::History
                || self.rolling_friction > 0.0
                || self.twisting_friction > 0.0
                || (self.cohesion_model() == CohesionModel::Jkr && self.surface_energy > 0.0))
    }

    /// Contact slots enough for spheres whose radii differ by `ratio` (the
    /// largest over the smallest): 12·((q + 1)/2)² small neighbours around
    /// a large one (the kissing number 12 at q = 1, growing with the
    /// surface of the large sphere), plus 4 for ground and walls, at most
    /// [`MAX_CONTACT_SLOTS`].
    pub fn contact_slots_for(ratio: f32) -> u32 {
        let q = ratio.max(1.0);
        ((12.0 * ((q + 1.0) / 2.0).powi(2)).ceil() as u32 + 4).min(MAX_CONTACT_SLOTS)
    }

    /// Whether `axis` (0 x, 2 z) is periodic, and its length.
    pub fn period_of(&self, axis: usize) -> Option<f32> {
        match axis {
            0 if self.periodic & PERIODIC_X != 0 => Some(self.period[0]),
            2 if self.periodic & PERIODIC_Z != 0 => Some(self.period[1]),
            _ => None,
        }
    }

    /// Checks the periodic lengths against the largest radius: each at
    /// least two diameters, so a sphere never meets two images of another.
    pub fn validate_period(&self, r_max: f32) -> Result<(), Error> {
        for (axis, name) in [(0, "x"), (2, "z")] {
            if let Some(l) = self.period_of(axis)
                && l < 4.0 * r_max
            {
                return Err(Error::invalid(format!(
                    "periodic length L{name} = {l} m is under two diameters of the largest sphere \
                     ({} m): use --domain with at least {} m along {name}",
                    4.0 * r_max,
                    4.0 * r_max
                )));
            }
        }
        Ok(())
    }

    /// Mass of a sphere of radius `r` at this density, kg.
    pub fn mass_of(&self, r: f32) -> f32 {
        self.density * 4.0 / 3.0 * std::f32::consts::PI * r * r * r
    }

    /// The largest dt `dem` accepts without a warning for spheres whose
    /// smallest mass is `min_mass` and smallest radius `min_radius`.
    ///
    /// - hooke: a tenth of the shortest contact time π·√(m_eff/k), m_eff =
    ///   m/2 for two equal spheres;
    /// - hertz (whose contact time depends on the impact speed): a fifth of
    ///   the Rayleigh time π·r·√(ρ/G)/(0.1631·ν + 0.8766), the usual DEM
    ///   rule;
    ///
    /// and small enough that the explicit dashpots stay stable for a sphere
    /// with a dozen contacts (12·γ·dt ≤ m_eff, γ the larger of γn and γt;
    /// with `ratio` damping the contact-time rule already covers them).
    pub fn dem_dt_bound(&self, min_mass: f32, min_radius: f32) -> f32 {
        let m_eff = 0.5 * min_mass;
        let contact = match self.normal_model() {
            NormalModel::Hooke => std::f32::consts::PI * (m_eff / self.stiffness).sqrt() / 10.0,
            NormalModel::Hertz => 0.2 * self.rayleigh_time(min_radius),
        };
        let gamma = self.damping.max(self.tangential_damping);
        let rate = match self.damping_form() {
            DampingForm::Absolute => gamma / m_eff,
            DampingForm::PerMass => gamma,
            DampingForm::Ratio => 0.0,
        };
        if rate > 0.0 {
            contact.min(1.0 / (12.0 * rate))
        } else {
            contact
        }
    }

    /// Rayleigh time of a sphere of radius `r`: π·r·√(ρ/G)/(0.1631·ν +
    /// 0.8766), G = E/(2(1+ν)), s.
    pub fn rayleigh_time(&self, r: f32) -> f32 {
        let g = self.youngs / (2.0 * (1.0 + self.poisson));
        std::f32::consts::PI * r * (self.density / g).sqrt() / (0.1631 * self.poisson + 0.8766)
    }

    /// Gravity as a vector.
    pub fn gravity(&self) -> glam::Vec3 {
        glam::Vec3::from_array(self.gravity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_as_documented() {
        let p = SimParams::default();
        p.validate().unwrap();
        assert_eq!(p.gravity, [0.0, -9.81, 0.0]);
        assert_eq!(p.dt, 0.005);
        assert_eq!(p.workgroup_size, 128);
        assert_eq!(std::mem::size_of::<SimParams>() % 16, 0);
    }

    #[test]
    fn each_bad_value_is_rejected_with_its_name() {
        let cases: Vec<(SimParams, &str)> = vec![
            (
                SimParams {
                    dt: 0.0,
                    ..Default::default()
                },
                "dt = 0",
            ),
            (
                SimParams {
                    dt: -1.0,
                    ..Default::default()
                },
                "dt = -1",
            ),
            (
                SimParams {
                    dt: f32::NAN,
                    ..Default::default()
                },
                "dt = NaN",
            ),
            (
                SimParams {
                    radius: 0.0,
                    ..Default::default()
                },
                "radius = 0",
            ),
            (
                SimParams {
                    radius: f32::INFINITY,
                    ..Default::default()
                },
                "radius = inf",
            ),
            (
                SimParams {
                    restitution: 1.5,
                    ..Default::default()
                },
                "restitution = 1.5",
            ),
            (
                SimParams {
                    workgroup_size: 96,
                    ..Default::default()
                },
                "workgroup size 96",
            ),
            (
                SimParams {
                    gravity: [0.0, f32::NAN, 0.0],
                    ..Default::default()
                },
                "gravity",
            ),
        ];
        for (p, needle) in cases {
            let msg = p.validate().unwrap_err().to_string();
            assert!(msg.contains(needle), "{msg:?} should mention {needle:?}");
        }
    }
}
