//! What a user sets for a run, as the CLI's scene and physics options and
//! the Python package's keywords give it, before the defaults that depend on
//! other settings are filled in. [`Settings::params`] makes the
//! [`SimParams`] and [`Settings::scene`] the [`SceneSpec`]: one place, so the
//! command line and Python give the same run and the same messages.

use super::{
    DampingForm, DampingMode, NormalModel, ParticleState, Physics, Response, SceneKind, SceneSpec,
    SimParams, TangentialModel,
};
use crate::Error;

/// A run's settings, one field per CLI option (`--tangential-stiffness` is
/// `tangential_stiffness`). `None` means "the default", which may depend on
/// other settings; every default is stated on its field.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Start scene. Default `random`.
    pub scene: SceneKind,
    /// `random`: side of the cube, m. Default: the spheres fill 5 % of it.
    pub box_size: Option<f32>,
    /// Time step, s. Default 0.005 with `none`, 1e-4 with `dem`.
    pub dt: Option<f32>,
    /// Sphere–sphere response. Default `none`.
    pub response: Response,
    /// `dem`: normal model. Default `hooke`.
    pub normal_model: NormalModel,
    /// `dem`: tangential model. Default `viscous`.
    pub tangential_model: TangentialModel,
    /// `dem`: normal stiffness k, N/m. Default 8000.
    pub stiffness: f32,
    /// `dem` + hooke + history: kt, N/m. Default 2/7 of `stiffness`.
    pub tangential_stiffness: Option<f32>,
    /// `dem` + hertz: Young's modulus, Pa. Default 1e7.
    pub youngs: f32,
    /// `dem` + hertz: Poisson's ratio. Default 0.3.
    pub poisson: f32,
    /// `dem`: normal damping γn. Default 2 (not with `restitution_coeff`).
    pub damping: Option<f32>,
    /// `dem`: tangential damping γt. Default 1 (not with
    /// `restitution_coeff`).
    pub tangential_damping: Option<f32>,
    /// `dem`: what the dampings hold. Default `absolute`.
    pub damping_form: DampingForm,
    /// `dem`: when the normal dashpot acts. Default `closing`.
    pub damping_mode: DampingMode,
    /// `dem`: coefficient of restitution instead of the dampings. Default
    /// none.
    pub restitution_coeff: Option<f32>,
    /// `dem`: rolling friction μr. Default 0.
    pub rolling_friction: f32,
    /// `dem`: rolling stiffness, N/m; 0 EPSD. Default 0.
    pub rolling_stiffness: f32,
    /// `dem`: rolling damping, N·s/m. Default 0.
    pub rolling_damping: f32,
    /// `dem`: twisting friction μtw. Default 0.
    pub twisting_friction: f32,
    /// `dem`: twisting stiffness, N·m/rad; 0 Marshall. Default 0.
    pub twisting_stiffness: f32,
    /// `dem`: twisting damping, N·m·s/rad; 0 Marshall. Default 0.
    pub twisting_damping: f32,
    /// Periodic axes, a mask of [`super::PERIODIC_X`] and
    /// [`super::PERIODIC_Z`]. Default none.
    pub periodic: u32,
    /// Periodic domain lengths (Lx, Lz), m; needed with `periodic`.
    pub domain: Option<[f32; 2]>,
    /// `dem` with history: slots per sphere. Default 16, or enough for the
    /// `radius_range` size ratio.
    pub contact_slots: Option<u32>,
    /// `pour`: spheres per second. Default N a second.
    pub pour_rate: Option<f32>,
    /// `pour`: width of the insertion region, m. Default 10 largest
    /// diameters.
    pub pour_width: Option<f32>,
    /// Polydisperse scenes: radii uniform in [min, max], m. Default none.
    pub radius_range: Option<(f32, f32)>,
    /// `dem`: Coulomb friction. Default 0.5.
    pub friction: f32,
    /// Density, kg/m³. Default 3.7302.
    pub density: f32,
    /// `dem`: walls at |x| = |z| = L, m; 0 none. Default 0.
    pub wall_half_extent: f32,
    /// A `dem` dt above the stability bound is an error, not a warning.
    /// Default false.
    pub strict: bool,
    /// Radius of the scenes' spheres, m. Default 0.05.
    pub radius: f32,
    /// Ground bounce restitution. Default 0.8.
    pub restitution: f32,
    /// Gravity, m/s². Default (0, −9.81, 0).
    pub gravity: [f32; 3],
    /// Ground plane height, m. Default 0.
    pub ground_height: f32,
    /// GPU workgroup size. Default 128.
    pub workgroup_size: u32,
    /// Scene seed. Default 1.
    pub seed: u32,
}

impl Default for Settings {
    fn default() -> Self {
        let p = SimParams::default();
        Settings {
            scene: SceneKind::Random,
            box_size: None,
            dt: None,
            response: Response::None,
            normal_model: NormalModel::Hooke,
            tangential_model: TangentialModel::Viscous,
            stiffness: p.stiffness,
            tangential_stiffness: None,
            youngs: p.youngs,
            poisson: p.poisson,
            damping: None,
            tangential_damping: None,
            damping_form: DampingForm::Absolute,
            damping_mode: DampingMode::Closing,
            restitution_coeff: None,
            rolling_friction: 0.0,
            rolling_stiffness: 0.0,
            rolling_damping: 0.0,
            twisting_friction: 0.0,
            twisting_stiffness: 0.0,
            twisting_damping: 0.0,
            periodic: 0,
            domain: None,
            contact_slots: None,
            pour_rate: None,
            pour_width: None,
            radius_range: None,
            friction: p.friction,
            density: p.density,
            wall_half_extent: p.wall_half_extent,
            strict: false,
            radius: p.radius,
            restitution: p.restitution,
            gravity: p.gravity,
            ground_height: p.ground_height,
            workgroup_size: p.workgroup_size,
            seed: p.seed,
        }
    }
}

impl Settings {
    /// The parameters, defaults filled in and every value checked
    /// ([`SimParams::validate`]); the message names the option.
    pub fn params(&self) -> Result<SimParams, Error> {
        if self.restitution_coeff.is_some()
            && (self.damping.is_some() || self.tangential_damping.is_some())
        {
            return Err(Error::invalid(
                "--restitution-coeff sets the dampings from e: give it or --damping / \
                 --tangential-damping, not both",
            ));
        }
        if (self.periodic != 0) != self.domain.is_some() {
            return Err(Error::invalid(
                "periodic boundaries need both the axes and the domain lengths \
                 (--periodic x,z --domain Lx,Lz)",
            ));
        }
        let defaults = SimParams::default();
        let mut params = SimParams {
            gravity: self.gravity,
            dt: self.dt.unwrap_or(match self.response {
                Response::None => defaults.dt,
                Response::Dem => 1e-4,
            }),
            response: self.response.code(),
            stiffness: self.stiffness,
            damping: self.damping.unwrap_or(defaults.damping),
            tangential_damping: self
                .tangential_damping
                .unwrap_or(defaults.tangential_damping),
            normal_model: self.normal_model.code(),
            tangential_model: self.tangential_model.code(),
            damping_mode: self.damping_mode.code(),
            damping_form: self.damping_form.code(),
            tangential_stiffness: self
                .tangential_stiffness
                .unwrap_or(self.stiffness * 2.0 / 7.0),
            youngs: self.youngs,
            poisson: self.poisson,
            rolling_friction: self.rolling_friction,
            rolling_stiffness: self.rolling_stiffness,
            rolling_damping: self.rolling_damping,
            contact_slots: self.contact_slots.unwrap_or(match self.radius_range {
                Some((lo, hi)) if lo > 0.0 && hi >= lo => SimParams::contact_slots_for(hi / lo),
                _ => defaults.contact_slots,
            }),
            periodic: self.periodic,
            period: self.domain.unwrap_or([0.0; 2]),
            twisting_friction: self.twisting_friction,
            twisting_stiffness: self.twisting_stiffness,
            twisting_damping: self.twisting_damping,
            _pad: [0; 3],
            friction: self.friction,
            density: self.density,
            wall_half_extent: self.wall_half_extent,
            ground_height: self.ground_height,
            restitution: self.restitution,
            radius: self.radius,
            workgroup_size: self.workgroup_size,
            seed: self.seed,
        };
        if let Some(e) = self.restitution_coeff {
            params.set_restitution_coeff(e)?;
        }
        params.validate()?;
        Ok(params)
    }

    /// The uniform and the pair table: [`Settings::params`]' one material.
    pub fn physics(&self) -> Result<Physics, Error> {
        Ok(Physics::single(self.params()?))
    }

    /// The built-in scene of `count` spheres, checked.
    pub fn scene(&self, count: u32) -> Result<SceneSpec, Error> {
        let spec = SceneSpec {
            box_size: self.box_size,
            radius_range: self.radius_range,
            pour_rate: self.pour_rate,
            pour_width: self.pour_width,
            ..SceneSpec::new(self.scene, count)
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
        if self.strict {
            return Err(Error::invalid(msg));
        }
        Ok(Some(msg))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_simparams_defaults_with_the_response_dt() {
        let p = Settings::default().params().unwrap();
        assert_eq!(p, SimParams::default());
        let dem = Settings {
            response: Response::Dem,
            ..Settings::default()
        };
        assert_eq!(dem.params().unwrap().dt, 1e-4);
    }

    #[test]
    fn derived_defaults_follow_other_settings() {
        let s = Settings {
            stiffness: 7000.0,
            radius_range: Some((0.01, 0.03)),
            ..Settings::default()
        };
        let p = s.params().unwrap();
        assert_eq!(p.tangential_stiffness, 2000.0);
        assert_eq!(p.contact_slots, SimParams::contact_slots_for(3.0));
    }

    #[test]
    fn contradictions_are_refused() {
        let both = Settings {
            restitution_coeff: Some(0.5),
            damping: Some(1.0),
            ..Settings::default()
        };
        assert!(both.params().unwrap_err().to_string().contains("not both"));
        let half = Settings {
            periodic: super::super::PERIODIC_X,
            ..Settings::default()
        };
        assert!(half.params().unwrap_err().to_string().contains("--domain"));
    }
}
