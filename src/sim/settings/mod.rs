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
//!
//! Here the sections and their keys; `resolve.rs` turns them into a run
//! (`Settings::over`, `set`, `params`, `physics`, `scene`, …).

mod resolve;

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
    /// `--walls-out` (relative to the case file; `none` for none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub walls_out: Option<std::path::PathBuf>,
    /// `--outlet-log` (relative to the case file).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outlet_log: Option<std::path::PathBuf>,
    /// `--outlet-every`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outlet_every: Option<u32>,
    /// `--thermo`, steps between rows of the time series.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thermo: Option<u32>,
    /// `--thermo-out` (relative to the case file).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thermo_out: Option<std::path::PathBuf>,
    /// `--contacts-out` (relative to the case file).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contacts_out: Option<std::path::PathBuf>,
    /// `--contacts-every`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contacts_every: Option<u32>,
    /// `--columns`, the per-sphere columns added to the frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub columns: Option<Vec<String>>,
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
