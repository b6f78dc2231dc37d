//! What a user sets for a run, declared once: [`Settings`] is at the same
//! time the command line's scene and physics options (`clap::Args`: `jostle
//! run`, `view`, `render`, `verify` flatten it), a case file's sections
//! (`serde`: `[scene]`, `[model]`, `[material]`, `[boundaries]`,
//! `[[materials]]`, `[[pairs]]`; see [`super::case`]), Python's keywords and
//! the browser page's address keys (both set keys of those sections by
//! name, [`Settings::set`]).
//!
//! Every field is an `Option`: `None` means "not given here", so settings
//! from several places layer (a case file, then the command line over it:
//! [`Settings::over`]); the defaults, some of which depend on other
//! settings, are filled in by [`Settings::params`], [`Settings::physics`]
//! and [`Settings::scene`], and stated on each field. Adding a parameter
//! is its field here (with its CLI help and default) and its use in
//! `params`.

use clap::Args;
use serde::{Deserialize, Serialize};

use super::geometry::{WallSpec, Walls};
use super::mixture::Radii;
use super::{
    CohesionModel, DampingForm, DampingMode, FractionBy, Material, Materials, Mixture, NormalModel,
    PERIODIC_X, PERIODIC_Z, PairOverride, ParticleState, Physics, Response, SceneKind, SceneSpec,
    SimParams, TangentialModel, WallMaterial,
};
use crate::Error;

/// Whether every field of a section is unset.
macro_rules! is_empty {
    ($t:ty) => {
        impl $t {
            /// Whether nothing in this section is set.
            pub fn is_empty(&self) -> bool {
                *self == Self::default()
            }
        }
    };
}

/// A run's settings, in the sections of a case file. Each section is a
/// group of the command line's options (`--help` shows them under their
/// section's heading).
#[derive(Args, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    #[command(flatten, next_help_heading = "Scene")]
    #[serde(default, skip_serializing_if = "SceneSettings::is_empty")]
    pub scene: SceneSettings,
    #[command(flatten, next_help_heading = "Contact model")]
    #[serde(default, skip_serializing_if = "ModelSettings::is_empty")]
    pub model: ModelSettings,
    #[command(
        flatten,
        next_help_heading = "Material (one; a case file's [[materials]] gives several)"
    )]
    #[serde(default, skip_serializing_if = "MaterialSettings::is_empty")]
    pub material: MaterialSettings,
    #[command(flatten, next_help_heading = "Boundaries")]
    #[serde(default, skip_serializing_if = "BoundarySettings::is_empty")]
    pub boundaries: BoundarySettings,
    /// Materials, one per sphere type (a case file's `[[materials]]`);
    /// empty: one material from `[material]`.
    #[arg(skip)]
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub materials: Vec<Material>,
    /// Pair overrides (a case file's `[[pairs]]`).
    #[arg(skip)]
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pairs: Vec<PairOverride>,
    /// Walls of any shape that may move (a case file's `[[walls]]`,
    /// `sim::geometry::WallSpec`); empty: the ground and box walls only.
    #[arg(skip)]
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<WallSpec>,
    /// Regions whose spheres leave the run (a case file's `[[outlets]]`,
    /// `sim::geometry::OutletSpec`); empty: none.
    #[arg(skip)]
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outlets: Vec<crate::sim::geometry::OutletSpec>,
    /// What to run: a case file's `[run]` (the command line's own options
    /// replace it).
    #[arg(skip)]
    #[serde(default, skip_serializing_if = "RunSection::is_empty")]
    pub run: RunSection,
}

/// A case file's `[run]`: what `jostle run` is asked to do with the
/// settings. Every key is the run option of the same name, which, given
/// on the command line, replaces it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// `--engine`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub engine: Option<String>,
    /// `-n`, spheres of a built-in scene.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spheres: Option<u32>,
    /// `-s`, steps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps: Option<u32>,
    /// `--init`, a file to start from (relative to the case file).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub init: Option<std::path::PathBuf>,
    /// `--init-frame`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub init_frame: Option<usize>,
    /// `--out` (relative to the case file).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub out: Option<std::path::PathBuf>,
    /// `--save-every`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub save_every: Option<u32>,
    /// `--wall-forces` (relative to the case file).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_forces: Option<std::path::PathBuf>,
    /// `--wall-forces-every`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_forces_every: Option<u32>,
    /// `--outlet-log` (relative to the case file).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outlet_log: Option<std::path::PathBuf>,
    /// `--outlet-every`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outlet_every: Option<u32>,
}
is_empty!(RunSection);

/// The start scene.
#[derive(Args, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSettings {
    /// Start scene. Default `random`.
    #[arg(long = "scene", value_enum)]
    #[serde(rename = "kind", skip_serializing_if = "Option::is_none")]
    pub scene: Option<SceneKind>,

    /// Side of the random scene's cube, in metres. Default: sized so the
    /// spheres fill 5% of it whatever N is. The paper kept a fixed box,
    /// so its colliding count grows with N.
    #[arg(long = "box", value_name = "METRES", allow_negative_numbers = true)]
    #[serde(rename = "box", skip_serializing_if = "Option::is_none")]
    pub box_size: Option<f32>,

    /// Radius of every sphere in metres. Default 0.05.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius: Option<f32>,

    /// Polydisperse built-in scenes: radii uniform in [MIN, MAX] metres
    /// (instead of --radius); masses follow from --density.
    #[arg(long, value_name = "MIN,MAX", value_parser = parse_range)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius_range: Option<(f32, f32)>,

    /// Seed of the scene generator: the same seed gives the same scene.
    /// Default 1.
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u32>,

    /// `--scene pour`: spheres inserted per second (default: N a second).
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pour_rate: Option<f32>,

    /// `--scene pour`: width (x and z) of the insertion region, metres
    /// (default 10 largest diameters; the whole domain along periodic
    /// axes). It sits 20 radii above the ground, 10 radii deep.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pour_width: Option<f32>,

    /// What a case file's material `fraction`s count: `number` (of
    /// spheres) or `mass`. Default `number`.
    #[arg(long, value_enum)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fraction_by: Option<FractionBy>,
}
is_empty!(SceneSettings);

/// The contact model and the stepping.
#[derive(Args, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSettings {
    /// Sphere–sphere response: `none` (the paper: detection only, ground
    /// bounce by restitution) or `dem` (spring–dashpot contact forces, so
    /// piles form). Default `none`.
    #[arg(long, value_enum)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub response: Option<Response>,

    /// Time step in seconds. Default 0.005 with `--response none`, 1e-4
    /// with `dem` (a tenth of the contact time is the rule: jostle warns
    /// above it).
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<f32>,

    /// `dem`: normal force model: `hooke` (linear spring --stiffness) or
    /// `hertz` (from --youngs and --poisson, LAMMPS `hertz/material`).
    /// Default `hooke`.
    #[arg(long = "normal", value_enum)]
    #[serde(rename = "normal", skip_serializing_if = "Option::is_none")]
    pub normal_model: Option<NormalModel>,

    /// `dem`: tangential model: `viscous` (−γt·vt capped by friction,
    /// LAMMPS `linear_nohistory`) or `history` (a spring on the tangential
    /// displacement kept per contact: Cundall–Strack for hooke, Mindlin
    /// 8G*a for hertz; rescaled to the Coulomb limit on slip). Default
    /// `viscous`.
    #[arg(long = "tangential", value_enum)]
    #[serde(rename = "tangential", skip_serializing_if = "Option::is_none")]
    pub tangential_model: Option<TangentialModel>,

    /// `dem`: what --damping and --tangential-damping hold: `absolute`
    /// (N·s/m), `per-mass` (1/s, times the contact's effective mass:
    /// LAMMPS' gamma_n and gamma_t), or `ratio` (ζ: γ = 2ζ√(k·m*)).
    /// Default `absolute` (`ratio` with a restitution).
    #[arg(long, value_enum)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping_form: Option<DampingForm>,

    /// `dem`: when the normal dashpot acts: `closing` (only while the
    /// contact closes, so it never pulls), `always` (LAMMPS' default; may
    /// pull as the spheres part), `no-tension` (always, the normal force
    /// clamped at ≥ 0: LAMMPS `limit_damping`). Default `closing`.
    #[arg(long, value_enum)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping_mode: Option<DampingMode>,

    /// `dem`: cohesion: `none`, `jkr` (Johnson–Kendall–Roberts, LAMMPS
    /// `jkr`: needs hertz; a contact holds in tension until the JKR curve
    /// ends, pull-off force 3πγR*), `dmt` (LAMMPS `dmt`: needs hertz; the
    /// Hertz force minus 4πγR*) or `sjkr` (LIGGGHTS `cohesion sjkr`: minus
    /// k·A, A the contact area). The strengths are --surface-energy γ and
    /// --cohesion-energy-density k. Default `none`.
    #[arg(long = "cohesion", value_enum)]
    #[serde(rename = "cohesion", skip_serializing_if = "Option::is_none")]
    pub cohesion_model: Option<CohesionModel>,

    /// Gravity vector in m/s², as X,Y,Z. Default 0,-9.81,0.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity: Option<[f32; 3]>,

    /// `dem` with history: contacts each sphere's table holds (a sphere
    /// touching more stops the run with an error naming it). Default 16,
    /// or with --radius-range enough for the size ratio (12·((q+1)/2)² + 4).
    #[arg(long)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_slots: Option<u32>,

    /// Make a `dem` dt above the stability bound an error, not a warning.
    #[arg(long)]
    #[serde(default, skip_serializing_if = "is_false")]
    pub strict: bool,

    /// Invocations per workgroup on the GPU (a power of two up to the
    /// adapter's limit, see `jostle info`); also how `aligned` groups
    /// its spheres. Default 128.
    #[arg(long, short = 'w')]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub workgroup_size: Option<u32>,
}
is_empty!(ModelSettings);

fn is_false(b: &bool) -> bool {
    !*b
}

/// The one material of a run without a material list (`[[materials]]`).
#[derive(Args, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSettings {
    /// Density giving the spheres their mass, kg/m³. Default 3.7302.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub density: Option<f32>,

    /// `dem`: normal stiffness k, N/m (hooke). Default 8000.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f32>,

    /// `dem` + hooke + history: tangential stiffness kt, N/m. Default
    /// 2/7 of --stiffness (LAMMPS `gran/hooke/history` with kt NULL).
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tangential_stiffness: Option<f32>,

    /// `dem` + hertz: Young's modulus E, Pa. Default 1e7.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub youngs: Option<f32>,

    /// `dem` + hertz: Poisson's ratio ν, in (−1, 0.5). Default 0.3.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub poisson: Option<f32>,

    /// `dem`: normal damping γn, in the --damping-form's unit (default
    /// N·s/m). Default 2.
    #[arg(
        long,
        allow_negative_numbers = true,
        conflicts_with = "restitution_coeff"
    )]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping: Option<f32>,

    /// `dem`: tangential damping γt, in the --damping-form's unit (default
    /// N·s/m). Default 1.
    #[arg(
        long,
        allow_negative_numbers = true,
        conflicts_with = "restitution_coeff"
    )]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tangential_damping: Option<f32>,

    /// `dem`: coefficient of restitution e ∈ [0, 1] of a normal impact,
    /// instead of --damping: jostle finds the dashpot ratio ζ whose contact
    /// rebounds with exactly e for the chosen --normal model and
    /// --damping-mode (by integrating the contact, so it also holds for
    /// Hertz, where the usual ln e formula misses), and uses the same ζ
    /// tangentially.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub restitution_coeff: Option<f32>,

    /// `dem`: Coulomb friction coefficient. Default 0.5.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction: Option<f32>,

    /// `dem`: rolling friction μr ≥ 0: a torque opposing relative rolling,
    /// capped at μr·R*·|Fn| (spring–dashpot–slider, EPSD stiffness).
    /// Default 0.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rolling_friction: Option<f32>,

    /// `dem`: rolling spring stiffness, N/m; 0 takes the EPSD value
    /// 2.25·μr²·kn. Default 0.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rolling_stiffness: Option<f32>,

    /// `dem`: rolling dashpot, N·s/m. Default 0.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rolling_damping: Option<f32>,

    /// `dem`: twisting friction μtw ≥ 0: a torque about the contact normal
    /// opposing relative spin about it, capped at μtw·a·|Fn| (a the contact
    /// radius; spring–dashpot–slider, LAMMPS `twisting sds`; Marshall's
    /// model is μtw = 2/3·μ with the default stiffness and damping).
    /// Default 0.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub twisting_friction: Option<f32>,

    /// `dem`: twisting spring stiffness, N·m/rad; 0 takes Marshall's
    /// 0.5·kt·a². Default 0.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub twisting_stiffness: Option<f32>,

    /// `dem`: twisting dashpot, N·m·s/rad; 0 takes Marshall's 0.5·γt·a².
    /// Default 0.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub twisting_damping: Option<f32>,

    /// `dem` + --cohesion jkr or dmt: surface energy γ, J/m² (LAMMPS'
    /// `jkr`/`dmt` coefficient; the work of adhesion is 2γ). Default 0.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub surface_energy: Option<f32>,

    /// `dem` + --cohesion sjkr: cohesion energy density k, J/m³ (LIGGGHTS'
    /// `cohesionEnergyDensity`). Default 0.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cohesion_energy_density: Option<f32>,
}
is_empty!(MaterialSettings);

/// The ground, the walls and periodic axes.
#[derive(Args, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundarySettings {
    /// Height of the ground plane y = h, in metres. Default 0.
    #[arg(long = "ground", value_name = "H", allow_negative_numbers = true)]
    #[serde(rename = "ground", skip_serializing_if = "Option::is_none")]
    pub ground_height: Option<f32>,

    /// `dem`: box walls at |x| = |z| = L metres (0: open sides). Default 0.
    #[arg(long = "walls", value_name = "L", allow_negative_numbers = true)]
    #[serde(rename = "walls", skip_serializing_if = "Option::is_none")]
    pub wall_half_extent: Option<f32>,

    /// `dem`: what the ground and the walls are made of: `rigid`
    /// (infinitely stiff, every other coefficient the sphere's own),
    /// `particles` (each sphere meets a wall of its own material, as
    /// LAMMPS `fix wall/gran`: half the rigid E* under hertz) or the name
    /// of a case file's material. Default `rigid`.
    #[arg(long, value_name = "rigid|particles|NAME", value_parser = parse_wall_material)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_material: Option<WallMaterial>,

    /// `dem`: periodic horizontal axes, `x`, `z` or `x,z`: positions wrap
    /// into the --domain, contacts use the minimum image, walls along
    /// those axes are off.
    #[arg(long, value_enum, value_delimiter = ',', requires = "domain")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub periodic: Option<Vec<Axis>>,

    /// Lengths of the periodic domain, `L` (both axes) or `Lx,Lz`, metres,
    /// centred on the origin; each at least two diameters.
    #[arg(long, value_name = "LX,LZ", value_parser = parse_domain, requires = "periodic")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub domain: Option<[f32; 2]>,

    /// Restitution of the ground bounce under `--response none`, in
    /// [0, 1]. Default 0.8.
    #[arg(long, allow_negative_numbers = true)]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub restitution: Option<f32>,
}
is_empty!(BoundarySettings);

/// A horizontal axis that can be periodic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Z,
}

impl Axis {
    /// Its bit of [`SimParams::periodic`].
    pub fn bit(self) -> u32 {
        match self {
            Axis::X => PERIODIC_X,
            Axis::Z => PERIODIC_Z,
        }
    }
}

fn parse_numbers(s: &str) -> Result<Vec<f32>, String> {
    s.split(',')
        .map(|x| {
            x.trim()
                .parse::<f32>()
                .map_err(|_| format!("{x:?} is not a number"))
        })
        .collect()
}

/// Parses `X,Y,Z` (three numbers; non-finite ones are caught later by
/// `SimParams::validate`, which names the field).
pub fn parse_vec3(s: &str) -> Result<[f32; 3], String> {
    let v = parse_numbers(s)?;
    <[f32; 3]>::try_from(v.as_slice())
        .map_err(|_| format!("give three numbers X,Y,Z, not {}", v.len()))
}

/// Parses `L` or `LX,LZ`.
pub fn parse_domain(s: &str) -> Result<[f32; 2], String> {
    let v = parse_numbers(s)?;
    match v.as_slice() {
        [l] => Ok([*l, *l]),
        [lx, lz] => Ok([*lx, *lz]),
        _ => Err(format!("give L or LX,LZ, not {} numbers", v.len())),
    }
}

/// Parses `MIN,MAX`.
pub fn parse_range(s: &str) -> Result<(f32, f32), String> {
    match parse_vec3(&format!("{s},0"))? {
        [lo, hi, _] => Ok((lo, hi)),
    }
}

/// Parses `rigid`, `particles` or a material's name.
pub fn parse_wall_material(s: &str) -> Result<WallMaterial, String> {
    Ok(match s {
        "rigid" => WallMaterial::Rigid,
        "particles" => WallMaterial::Particles,
        "" => return Err("give rigid, particles or a material's name".into()),
        name => WallMaterial::Named(name.into()),
    })
}

impl Settings {
    /// `self` with every setting `over` gives replaced by `over`'s (the
    /// command line over a case file): section by section, key by key;
    /// `over`'s material list and overrides, when it has any, replace
    /// `self`'s.
    pub fn over(&self, over: &Settings) -> Result<Settings, Error> {
        let table = |s: &Settings| -> Result<toml::Table, Error> {
            toml::Table::try_from(s)
                .map_err(|e| Error::invalid(format!("settings as a table: {e}")))
        };
        let mut base = table(self)?;
        for (section, value) in table(over)? {
            match (base.get_mut(&section), value) {
                (Some(toml::Value::Table(b)), toml::Value::Table(o)) => b.extend(o),
                (_, v) => {
                    base.insert(section, v);
                }
            }
        }
        base.try_into()
            .map_err(|e| Error::invalid(format!("settings from a table: {e}")))
    }

    /// Sets the key `key` of whichever section has it (`"stiffness"`,
    /// `"box"`, `"normal"`: the case file's names) to `value`, checked as a
    /// case file's value is: what Python's keywords and the page's address
    /// go through. An unknown key is an error naming the nearest known one.
    pub fn set(&mut self, key: &str, value: toml::Value) -> Result<(), Error> {
        let section = section_of(key).ok_or_else(|| {
            let hint = nearest_key(key)
                .map(|k| format!(" (did you mean {k}?)"))
                .unwrap_or_default();
            Error::invalid(format!("unknown setting {key}{hint}"))
        })?;
        let mut one = toml::Table::new();
        one.insert(key.into(), value);
        let mut outer = toml::Table::new();
        outer.insert(section.into(), toml::Value::Table(one));
        let layer: Settings = outer.try_into().map_err(|e: toml::de::Error| {
            Error::invalid(format!("{key}: {}", e.message().trim()))
        })?;
        *self = self.over(&layer)?;
        Ok(())
    }

    /// The settings with every default filled in: what `--write-case`
    /// writes, so that a case file states the whole run.
    pub fn resolved(&self) -> Result<Settings, Error> {
        let p = self.params()?;
        let full = Settings::of_params(&p);
        let single = self.materials.is_empty();
        Ok(Settings {
            scene: SceneSettings {
                scene: Some(self.scene.scene.unwrap_or(SceneKind::Random)),
                ..SceneSettings {
                    radius: full.scene.radius,
                    seed: full.scene.seed,
                    ..self.scene.clone()
                }
            },
            model: ModelSettings {
                strict: self.model.strict,
                ..full.model
            },
            material: if single {
                full.material
            } else {
                MaterialSettings::default()
            },
            boundaries: BoundarySettings {
                wall_material: Some(self.boundaries.wall_material.clone().unwrap_or_default()),
                periodic: self.boundaries.periodic.clone(),
                domain: self.boundaries.domain,
                ..full.boundaries
            },
            materials: self.materials.clone(),
            pairs: self.pairs.clone(),
            walls: self.walls.clone(),
            outlets: self.outlets.clone(),
            run: self.run.clone(),
        })
    }

    /// The settings that give `p` back from [`Settings::params`]: every
    /// key of the model, the one material and the boundaries (periodic
    /// axes and domain from `p`'s mask and lengths), the scene's radius
    /// and seed.
    pub fn of_params(p: &SimParams) -> Settings {
        let axes: Vec<Axis> = [Axis::X, Axis::Z]
            .into_iter()
            .filter(|a| p.periodic & a.bit() != 0)
            .collect();
        Settings {
            scene: SceneSettings {
                radius: Some(p.radius),
                seed: Some(p.seed),
                ..SceneSettings::default()
            },
            model: ModelSettings {
                response: Some(p.response()),
                dt: Some(p.dt),
                normal_model: Some(p.normal_model()),
                tangential_model: Some(p.tangential_model()),
                damping_form: Some(p.damping_form()),
                damping_mode: Some(p.damping_mode()),
                cohesion_model: Some(p.cohesion_model()),
                gravity: Some(p.gravity),
                contact_slots: Some(p.contact_slots),
                strict: false,
                workgroup_size: Some(p.workgroup_size),
            },
            material: MaterialSettings {
                density: Some(p.density),
                stiffness: Some(p.stiffness),
                tangential_stiffness: Some(p.tangential_stiffness),
                youngs: Some(p.youngs),
                poisson: Some(p.poisson),
                damping: Some(p.damping),
                tangential_damping: Some(p.tangential_damping),
                restitution_coeff: None,
                friction: Some(p.friction),
                rolling_friction: Some(p.rolling_friction),
                rolling_stiffness: Some(p.rolling_stiffness),
                rolling_damping: Some(p.rolling_damping),
                twisting_friction: Some(p.twisting_friction),
                twisting_stiffness: Some(p.twisting_stiffness),
                twisting_damping: Some(p.twisting_damping),
                surface_energy: Some(p.surface_energy),
                cohesion_energy_density: Some(p.cohesion_energy_density),
            },
            boundaries: BoundarySettings {
                ground_height: Some(p.ground_height),
                wall_half_extent: Some(p.wall_half_extent),
                wall_material: None,
                periodic: (!axes.is_empty()).then_some(axes),
                domain: (p.periodic != 0).then_some(p.period),
                restitution: Some(p.restitution),
            },
            ..Settings::default()
        }
    }

    /// The periodic axes as [`SimParams::periodic`]'s mask.
    fn periodic_mask(&self) -> u32 {
        self.boundaries
            .periodic
            .iter()
            .flatten()
            .fold(0, |m, a| m | a.bit())
    }

    /// The parameters, defaults filled in and every value checked
    /// ([`SimParams::validate`]); the message names the option. With a
    /// material list its fields are the first material's.
    pub fn params(&self) -> Result<SimParams, Error> {
        let (m, b, s, mo) = (&self.material, &self.boundaries, &self.scene, &self.model);
        if m.restitution_coeff.is_some() && (m.damping.is_some() || m.tangential_damping.is_some())
        {
            return Err(Error::invalid(
                "--restitution-coeff sets the dampings from e: give it or --damping / \
                 --tangential-damping, not both",
            ));
        }
        let periodic = self.periodic_mask();
        if (periodic != 0) != b.domain.is_some() {
            return Err(Error::invalid(
                "periodic boundaries need both the axes and the domain lengths \
                 (--periodic x,z --domain Lx,Lz)",
            ));
        }
        if !self.materials.is_empty() && !m.is_empty() {
            return Err(Error::invalid(
                "the run has a material list ([[materials]]), so the one-material settings \
                 (--stiffness, --friction, [material], …) have no place: set them on the \
                 materials",
            ));
        }
        let d = SimParams::default();
        let response = mo.response.unwrap_or(Response::None);
        let stiffness = m.stiffness.unwrap_or(d.stiffness);
        let restitution = m.restitution_coeff.or_else(|| {
            // A list whose materials give restitutions: the ratio form.
            self.materials.first().and_then(|x| x.restitution)
        });
        let damping_form = match (mo.damping_form, restitution) {
            (Some(f), _) => f,
            (None, Some(_)) => DampingForm::Ratio,
            (None, None) => DampingForm::Absolute,
        };
        let mut params = SimParams {
            gravity: mo.gravity.unwrap_or(d.gravity),
            dt: mo.dt.unwrap_or(match response {
                Response::None => d.dt,
                Response::Dem => 1e-4,
            }),
            response: response.code(),
            stiffness,
            damping: m.damping.unwrap_or(d.damping),
            tangential_damping: m.tangential_damping.unwrap_or(d.tangential_damping),
            normal_model: mo.normal_model.unwrap_or(NormalModel::Hooke).code(),
            tangential_model: mo
                .tangential_model
                .unwrap_or(TangentialModel::Viscous)
                .code(),
            damping_mode: mo.damping_mode.unwrap_or(DampingMode::Closing).code(),
            damping_form: damping_form.code(),
            tangential_stiffness: m.tangential_stiffness.unwrap_or(stiffness * 2.0 / 7.0),
            youngs: m.youngs.unwrap_or(d.youngs),
            poisson: m.poisson.unwrap_or(d.poisson),
            rolling_friction: m.rolling_friction.unwrap_or(0.0),
            rolling_stiffness: m.rolling_stiffness.unwrap_or(0.0),
            rolling_damping: m.rolling_damping.unwrap_or(0.0),
            contact_slots: mo.contact_slots.unwrap_or(
                match self.mixture()?.map(|m| m.bounds()).or(s.radius_range) {
                    Some((lo, hi)) if lo > 0.0 && hi >= lo => SimParams::contact_slots_for(hi / lo),
                    _ => d.contact_slots,
                },
            ),
            periodic,
            period: b.domain.unwrap_or([0.0; 2]),
            twisting_friction: m.twisting_friction.unwrap_or(0.0),
            twisting_stiffness: m.twisting_stiffness.unwrap_or(0.0),
            twisting_damping: m.twisting_damping.unwrap_or(0.0),
            cohesion_model: mo.cohesion_model.unwrap_or(CohesionModel::None).code(),
            surface_energy: m.surface_energy.unwrap_or(0.0),
            cohesion_energy_density: m.cohesion_energy_density.unwrap_or(0.0),
            cohesion_reach: 0.0,
            _pad: [0; 3],
            friction: m.friction.unwrap_or(d.friction),
            density: m.density.unwrap_or(d.density),
            wall_half_extent: b.wall_half_extent.unwrap_or(d.wall_half_extent),
            ground_height: b.ground_height.unwrap_or(d.ground_height),
            restitution: b.restitution.unwrap_or(d.restitution),
            radius: s.radius.unwrap_or(d.radius),
            workgroup_size: mo.workgroup_size.unwrap_or(d.workgroup_size),
            seed: s.seed.unwrap_or(d.seed),
        };
        if let Some(e) = m.restitution_coeff {
            params.set_restitution_coeff(e)?;
            if let Some(f) = mo.damping_form
                && f != DampingForm::Ratio
            {
                return Err(Error::invalid(format!(
                    "--restitution-coeff sets a damping ratio: it needs --damping-form ratio, \
                     not {}",
                    f.name()
                )));
            }
        }
        if let Some(first) = self.materials.first() {
            // The uniform's material fields: the first material's (the
            // contacts read the pair table; these set the dt bound).
            let one = Materials {
                list: vec![first.clone()],
                ..Materials::default()
            };
            let k = one.table(&params)?.sphere(0, 0);
            params.density = first.density;
            params.youngs = first.youngs;
            params.poisson = first.poisson;
            params.stiffness = k.stiffness;
            params.tangential_stiffness = k.tangential_stiffness;
            params.damping = k.damping;
            params.tangential_damping = k.tangential_damping;
            params.friction = k.friction;
            params.rolling_friction = k.rolling_friction;
            params.rolling_stiffness = k.rolling_stiffness;
            params.rolling_damping = k.rolling_damping;
            params.twisting_friction = k.twisting_friction;
            params.twisting_stiffness = k.twisting_stiffness;
            params.twisting_damping = k.twisting_damping;
            params.surface_energy = k.surface_energy;
            params.cohesion_energy_density = k.cohesion_energy_density;
        }
        params.validate()?;
        Ok(params)
    }

    /// The run's materials: the list, or the one material of
    /// [`Settings::params`] (named `default`).
    pub fn materials(&self) -> Result<Materials, Error> {
        let p = self.params()?;
        Ok(Materials {
            list: if self.materials.is_empty() {
                vec![Material::of_params("default", &p)]
            } else {
                self.materials.clone()
            },
            wall: self.boundaries.wall_material.clone().unwrap_or_default(),
            pairs: self.pairs.clone(),
        })
    }

    /// The uniform and the pair table of [`Settings::materials`], checked.
    pub fn physics(&self) -> Result<Physics, Error> {
        let p = self.params()?;
        let materials = self.materials()?;
        if self.materials.is_empty() && !self.pairs.is_empty() {
            return Err(Error::invalid(
                "pair overrides ([[pairs]]) need a material list ([[materials]]) to name",
            ));
        }
        let list = self
            .walls
            .iter()
            .enumerate()
            .map(|(k, w)| w.wall(k))
            .collect::<Result<Vec<_>, String>>()
            .map_err(Error::invalid)?;
        let (walls, own) = Walls { list }.with_bodies(materials.list.len() as u32);
        Physics::new(p, materials.table_with_walls(&p, &own)?)?.with_walls(walls)
    }

    /// The outlets of `[[outlets]]`, checked.
    pub fn outlets(&self) -> Result<Vec<crate::sim::geometry::Outlet>, Error> {
        self.outlets
            .iter()
            .enumerate()
            .map(|(k, o)| o.outlet(k))
            .collect::<Result<Vec<_>, String>>()
            .map_err(Error::invalid)
    }

    /// The materials the built-in scenes and the pour draw from: `None`
    /// (every sphere of the first material, radii as `radius` or
    /// `radius_range` say) unless a material gives a `fraction` or the
    /// first a `radius`. The fractions must sum to 1.
    pub fn mixture(&self) -> Result<Option<Mixture>, Error> {
        let list = &self.materials;
        let fractions = list.iter().any(|m| m.fraction.is_some());
        if list.is_empty() || !(fractions || list[0].radius.is_some()) {
            return Ok(None);
        }
        for m in list {
            m.validate()?;
        }
        let r = self.scene.radius.unwrap_or(SimParams::default().radius);
        let plain = match self.scene.radius_range {
            Some((lo, hi)) => Radii::Uniform(lo, hi),
            None => Radii::Uniform(r, r),
        };
        let parts: Vec<(f32, Radii, f32)> = list
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let f = match (fractions, k) {
                    (true, _) => m.fraction.unwrap_or(0.0),
                    (false, 0) => 1.0,
                    (false, _) => 0.0,
                };
                (f, m.radius.as_ref().map_or(plain, |d| d.radii()), m.density)
            })
            .collect();
        Mixture::new(&parts, self.scene.fraction_by.unwrap_or_default())
            .map(Some)
            .map_err(|e| Error::invalid(format!("[[materials]]: {e}")))
    }

    /// The built-in scene of `count` spheres, checked.
    pub fn scene(&self, count: u32) -> Result<SceneSpec, Error> {
        let s = &self.scene;
        let spec = SceneSpec {
            box_size: s.box_size,
            radius_range: s.radius_range,
            pour_rate: s.pour_rate,
            pour_width: s.pour_width,
            mixture: self.mixture()?,
            ..SceneSpec::new(s.scene.unwrap_or(SceneKind::Random), count)
        };
        spec.validate()?;
        Ok(spec)
    }

    /// Under `dem`, compares dt with the stability bound for `state`'s
    /// lightest sphere: above it, a warning to show (`Ok(Some)`), or with
    /// `strict` an error.
    pub fn check_dt(
        &self,
        params: &SimParams,
        state: &ParticleState,
    ) -> Result<Option<String>, Error> {
        self.check_dt_for(params, state.min_mass(), state.min_radius())
    }

    /// [`Settings::check_dt`] for spheres whose smallest mass and radius
    /// are `min_mass` and `min_radius`.
    pub fn check_dt_for(
        &self,
        params: &SimParams,
        min_mass: f32,
        min_radius: f32,
    ) -> Result<Option<String>, Error> {
        if params.response() != Response::Dem {
            return Ok(None);
        }
        let bound = params.dem_dt_bound(min_mass, min_radius);
        if params.dt <= bound {
            return Ok(None);
        }
        let msg = format!(
            "dt = {} s is above the dem stability bound {bound:.3e} s for these spheres \
             (a tenth of the contact time π·√(m/2k), and under m/(24·γ) for the dashpots): \
             use --dt {bound:.1e} or less, a softer --stiffness or heavier spheres",
            params.dt
        );
        if self.model.strict {
            return Err(Error::invalid(msg));
        }
        Ok(Some(msg))
    }
}

/// Every key of every section, with its section, as the case file names
/// them: from the fully resolved defaults (a key unset by default, such as
/// `box`, from the list below).
pub fn keys() -> Vec<(&'static str, String)> {
    const SECTIONS: [&str; 4] = ["scene", "model", "material", "boundaries"];
    let mut out: Vec<(&'static str, String)> = Vec::new();
    let mut full = Settings::default();
    full.scene.box_size = Some(1.0);
    full.scene.radius_range = Some((0.01, 0.02));
    full.scene.pour_rate = Some(1.0);
    full.scene.pour_width = Some(1.0);
    full.scene.fraction_by = Some(FractionBy::Number);
    full.model.strict = true;
    full.boundaries.periodic = Some(vec![Axis::X]);
    full.boundaries.domain = Some([1.0, 1.0]);
    let mut table = toml::Table::try_from(full.resolved().expect("the defaults resolve"))
        .expect("settings serialize");
    // The restitution that replaces the dampings.
    if let Some(toml::Value::Table(m)) = table.get_mut("material") {
        m.insert("restitution_coeff".into(), toml::Value::Float(0.5));
    }
    for section in SECTIONS {
        if let Some(toml::Value::Table(t)) = table.get(section) {
            out.extend(t.keys().map(|k| (section, k.clone())));
        }
    }
    out
}

/// The section of key `key`, if it is one.
pub fn section_of(key: &str) -> Option<&'static str> {
    keys().into_iter().find(|(_, k)| k == key).map(|(s, _)| s)
}

/// The known key nearest `key`, for "did you mean".
pub fn nearest_key(key: &str) -> Option<String> {
    keys()
        .into_iter()
        .map(|(_, k)| (strsim::jaro_winkler(key, &k), k))
        .filter(|(score, _)| *score > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, k)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(f: impl FnOnce(&mut Settings)) -> Settings {
        let mut s = Settings::default();
        f(&mut s);
        s
    }

    #[test]
    fn defaults_are_simparams_defaults_with_the_response_dt() {
        let p = Settings::default().params().unwrap();
        assert_eq!(p, SimParams::default());
        let dem = with(|s| s.model.response = Some(Response::Dem));
        assert_eq!(dem.params().unwrap().dt, 1e-4);
        // One material, rigid walls: the single-material table.
        let physics = dem.physics().unwrap();
        assert_eq!(*physics.pairs, super::super::PairTable::of(&physics.params));
    }

    #[test]
    fn derived_defaults_follow_other_settings() {
        let s = with(|s| {
            s.material.stiffness = Some(7000.0);
            s.scene.radius_range = Some((0.01, 0.03));
        });
        let p = s.params().unwrap();
        assert_eq!(p.tangential_stiffness, 2000.0);
        assert_eq!(p.contact_slots, SimParams::contact_slots_for(3.0));
    }

    #[test]
    fn contradictions_are_refused() {
        let both = with(|s| {
            s.material.restitution_coeff = Some(0.5);
            s.material.damping = Some(1.0);
        });
        assert!(both.params().unwrap_err().to_string().contains("not both"));
        let half = with(|s| s.boundaries.periodic = Some(vec![Axis::X]));
        assert!(half.params().unwrap_err().to_string().contains("--domain"));
        let list_and_one = with(|s| {
            s.materials = vec![Material::of_params("a", &SimParams::default())];
            s.material.friction = Some(0.3);
        });
        let msg = list_and_one.params().unwrap_err().to_string();
        assert!(msg.contains("material list"), "{msg}");
    }

    #[test]
    fn layers_replace_only_what_they_give_and_keys_set_by_name() {
        let case = with(|s| {
            s.material.friction = Some(0.3);
            s.model.response = Some(Response::Dem);
        });
        let cli = with(|s| s.material.friction = Some(0.7));
        let merged = case.over(&cli).unwrap();
        assert_eq!(merged.material.friction, Some(0.7));
        assert_eq!(merged.model.response, Some(Response::Dem));
        let mut s = Settings::default();
        s.set("box", toml::Value::Float(2.0)).unwrap();
        s.set("normal", toml::Value::String("hertz".into()))
            .unwrap();
        assert_eq!(s.scene.box_size, Some(2.0));
        assert_eq!(s.model.normal_model, Some(NormalModel::Hertz));
        let err = s
            .set("stifness", toml::Value::Float(1.0))
            .unwrap_err()
            .to_string();
        assert!(err.contains("did you mean stiffness"), "{err}");
        let err = s
            .set("normal", toml::Value::String("hook".into()))
            .unwrap_err()
            .to_string();
        assert!(err.contains("normal") && err.contains("hooke"), "{err}");
    }

    fn two_sizes() -> Settings {
        use super::super::RadiusDistribution;
        with(|s| {
            s.model.response = Some(Response::Dem);
            s.materials = vec![
                Material {
                    fraction: Some(0.25),
                    density: 3000.0,
                    radius: Some(RadiusDistribution::Fixed { radius: 0.04 }),
                    ..Material::of_params("large", &SimParams::default())
                },
                Material {
                    fraction: Some(0.75),
                    density: 1000.0,
                    radius: Some(RadiusDistribution::Uniform {
                        min: 0.01,
                        max: 0.02,
                    }),
                    ..Material::of_params("small", &SimParams::default())
                },
            ];
        })
    }

    #[test]
    fn a_mixture_draws_types_radii_and_masses_by_material() {
        let s = two_sizes();
        let p = s.params().unwrap();
        // Contact slots for the size ratio of the mixture (4).
        assert_eq!(p.contact_slots, SimParams::contact_slots_for(4.0));
        for kind in [SceneKind::Lattice, SceneKind::Random] {
            let spec = SceneSpec {
                kind,
                ..s.scene(2000).unwrap()
            };
            let state = spec.build(&p).unwrap();
            assert_eq!(state, spec.build(&p).unwrap(), "seeded");
            let large = state.omegas.iter().filter(|w| w.w == 0.0).count();
            assert!(
                (400..600).contains(&large),
                "{kind:?}: {large} large of 2000"
            );
            for i in 0..state.len() {
                let (r, m, t) = (
                    state.positions[i].w,
                    state.velocities[i].w,
                    state.omegas[i].w,
                );
                let (rho, lo, hi) = if t == 0.0 {
                    (3000.0, 0.04, 0.04)
                } else {
                    (1000.0, 0.01, 0.02)
                };
                assert!(r >= lo && r <= hi, "{r}");
                assert!((m - rho * 4.0 / 3.0 * std::f32::consts::PI * r * r * r).abs() <= 1e-6 * m);
            }
            // The lattice spaces for the largest sphere: no overlaps.
            if kind == SceneKind::Lattice {
                let q = &state.positions;
                assert!(
                    q.windows(2)
                        .all(|w| (w[0] - w[1]).truncate().length() > w[0].w + w[1].w)
                );
            }
        }
        // By mass, a quarter of the mass is large: 0.65 % of the spheres,
        // so 40000 of them for about 260 large ones (the scene's seed is
        // fixed: the share is the same every run).
        let mut m = two_sizes();
        m.scene.fraction_by = Some(FractionBy::Mass);
        let state = m.scene(40000).unwrap().build(&m.params().unwrap()).unwrap();
        let (mut big, mut all) = (0.0f64, 0.0f64);
        for i in 0..state.len() {
            let w = f64::from(state.velocities[i].w);
            all += w;
            if state.omegas[i].w == 0.0 {
                big += w;
            }
        }
        assert!((big / all - 0.25).abs() < 0.03, "{}", big / all);
        // The pour draws the same mixture.
        let pour = SceneSpec {
            kind: SceneKind::Pour,
            ..s.scene(500).unwrap()
        };
        let spec = pour.pour(&p);
        assert_eq!(spec.radius_range, (0.01, 0.04));
        let (mut poured, mut rng) = spec.first_batch(&p).unwrap();
        super::super::pour::insert(&mut poured, &spec, &p, 200, &mut rng);
        let large = poured.omegas.iter().filter(|w| w.w == 0.0).count();
        assert!(
            large > 10 && large < poured.len() / 2,
            "{large} of {}",
            poured.len()
        );
        // Fractions that do not sum to 1 are refused.
        let mut bad = two_sizes();
        bad.materials[1].fraction = Some(0.5);
        let err = bad.scene(10).unwrap_err().to_string();
        assert!(err.contains("sum to 0.75"), "{err}");
    }

    #[test]
    fn resolved_settings_give_the_same_run() {
        let s = with(|s| {
            s.model.response = Some(Response::Dem);
            s.material.restitution_coeff = Some(0.7);
            s.scene.radius_range = Some((0.01, 0.02));
        });
        let r = s.resolved().unwrap();
        assert_eq!(r.params().unwrap(), s.params().unwrap());
        assert!(r.model.dt.is_some() && r.material.stiffness.is_some());
    }
}
