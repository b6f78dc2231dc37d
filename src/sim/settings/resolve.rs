//! Settings resolved into a run: layered ([`Settings::over`]), set by
//! name ([`Settings::set`]), their defaults filled in and checked
//! ([`Settings::params`], [`Settings::physics`], [`Settings::scene`]), and
//! back from parameters ([`Settings::of_params`]).

use super::*;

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
        assert_eq!(*physics.pairs, crate::sim::PairTable::of(&physics.params));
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
        use crate::sim::RadiusDistribution;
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
        crate::sim::pour::insert(&mut poured, &spec, &p, 200, &mut rng);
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
