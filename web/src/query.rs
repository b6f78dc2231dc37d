//! The page's settings from its address: `?n=100000&scene=lattice&engine=gpu-grid&seed=3`.
//!
//! Keys are the `jostle view`/`jostle run` option names without the dashes,
//! values are spelled as on the command line (the same `clap::ValueEnum`
//! names), so a link and a command say the same thing. Every value goes
//! through [`Settings::params`]/[`Settings::scene`], the checks the CLI
//! and the Python package use, so a bad one gets the same message. An
//! unknown key is an error, not ignored: a typo should not silently run
//! something else.

use clap::ValueEnum;
use jostle::Error;
use jostle::engines::EngineKind;
use jostle::render::data::UpAxis;
use jostle::render::{ColorBy, MAX_STEPS_PER_FRAME, Pace, RenderMode};
use jostle::sim::{NormalModel, Response, SceneSpec, Settings, SimParams, TangentialModel};

/// Every key the address may hold, with what it sets (shown in the error
/// for an unknown key and in the page's help).
pub const KEYS: &[(&str, &str)] = &[
    ("n", "number of spheres (default 16384)"),
    (
        "scene",
        "start scene: random, lattice, … as `jostle run --scene` (default random)",
    ),
    (
        "engine",
        "gpu-grid (default: a hashed grid, as `jostle run` picks on a GPU) or gpu-brute (every pair)",
    ),
    ("response", "none (default) or dem"),
    ("seed", "scene seed (default 1)"),
    (
        "steps",
        "stop after this many steps (default: run until paused)",
    ),
    (
        "steps-per-frame",
        "simulation steps per drawn frame, 1 to 64 (default 1 under response=none)",
    ),
    (
        "speed",
        "simulated seconds per second the page aims at (default 0.25 under response=dem)",
    ),
    ("mode", "points, instanced or impostor (default impostor)"),
    (
        "color-by",
        "own, collided, speed, height or collisions (default own)",
    ),
    ("radius", "sphere radius, m (default 0.05)"),
    ("box", "random scene: side of the cube, m"),
    ("dt", "time step, s"),
    ("normal", "dem: hooke or hertz"),
    ("tangential", "dem: viscous or history"),
    ("friction", "dem: Coulomb friction μ"),
    ("rolling-friction", "dem: rolling friction μr"),
    ("restitution-coeff", "dem: coefficient of restitution e"),
    ("paused", "1 to start paused"),
    (
        "up",
        "files: the axis that points up, x, y (default) or z (most DEM codes)",
    ),
];

/// What the page runs and how it draws it.
#[derive(Clone, Debug)]
pub struct PageSettings {
    /// Number of spheres. Default 16384.
    pub n: u32,
    /// Default `gpu-grid`, what `jostle run` picks on a hardware GPU.
    pub engine: EngineKind,
    /// The run's settings, as the CLI holds them.
    pub settings: Settings,
    /// Stop (pause) once this many steps have run. Default none.
    pub steps: Option<u64>,
    /// How fast the page steps: `steps-per-frame` (1 to 64) or `speed`
    /// (simulated seconds per second). Default none: one step a frame
    /// under `none`, a quarter of real time under `dem`
    /// ([`PageSettings::pace`]).
    pub pace: Option<Pace>,
    /// Default `impostor`.
    pub mode: RenderMode,
    /// Default `own`.
    pub color_by: ColorBy,
    /// Start paused. Default false.
    pub paused: bool,
    /// Files: the axis drawn up. Default y (as `jostle view`).
    pub up: UpAxis,
}

impl Default for PageSettings {
    fn default() -> Self {
        PageSettings {
            n: 16384,
            engine: EngineKind::GpuGrid,
            settings: Settings::default(),
            steps: None,
            pace: None,
            mode: RenderMode::Impostor,
            color_by: ColorBy::Own,
            paused: false,
            up: UpAxis::Y,
        }
    }
}

impl PageSettings {
    /// Reads the address's query (with or without its leading `?`).
    pub fn parse(query: &str) -> Result<Self, Error> {
        let query = query.strip_prefix('?').unwrap_or(query);
        let mut page = PageSettings::default();
        for (key, value) in form_urlencoded::parse(query.as_bytes()) {
            page.set(&key, value.trim())?;
        }
        // The same checks as `jostle run`, before any GPU work.
        page.params()?;
        page.scene()?;
        Ok(page)
    }

    fn set(&mut self, key: &str, value: &str) -> Result<(), Error> {
        let s = &mut self.settings;
        match key {
            "n" => self.n = number(key, value)?,
            "scene" => s.scene.scene = Some(choice(key, value)?),
            "engine" => {
                self.engine = choice(key, value)?;
                if !self.engine.needs_gpu() {
                    return Err(Error::invalid(format!(
                        "engine={value}: the page runs the GPU engines only (gpu-grid, \
                         gpu-brute); the CPU engines are in `jostle run` and `jostle view`"
                    )));
                }
            }
            "response" => s.model.response = Some(choice::<Response>(key, value)?),
            "seed" => s.scene.seed = Some(number(key, value)?),
            "steps" => self.steps = Some(number(key, value)?),
            "steps-per-frame" => {
                let n = number(key, value)?;
                if n == 0 || n > MAX_STEPS_PER_FRAME {
                    return Err(Error::invalid(format!(
                        "steps-per-frame={value} is out of range: 1 to {MAX_STEPS_PER_FRAME}"
                    )));
                }
                self.pace = Some(Pace::StepsPerFrame(n));
            }
            "speed" => {
                let s: f64 = number(key, value)?;
                self.pace = Some(
                    Pace::Speed(s)
                        .check()
                        .map_err(|e| Error::invalid(format!("speed={value}: {e}")))?,
                );
            }
            "mode" => self.mode = choice(key, value)?,
            "color-by" => self.color_by = choice(key, value)?,
            "radius" => s.scene.radius = Some(number(key, value)?),
            "box" => s.scene.box_size = Some(number(key, value)?),
            "dt" => s.model.dt = Some(number(key, value)?),
            "normal" => s.model.normal_model = Some(choice::<NormalModel>(key, value)?),
            "tangential" => s.model.tangential_model = Some(choice::<TangentialModel>(key, value)?),
            "friction" => s.material.friction = Some(number(key, value)?),
            "rolling-friction" => s.material.rolling_friction = Some(number(key, value)?),
            "restitution-coeff" => s.material.restitution_coeff = Some(number(key, value)?),
            "paused" => self.paused = matches!(value, "1" | "true" | "yes" | ""),
            "up" => self.up = choice(key, value)?,
            _ => {
                let known: Vec<&str> = KEYS.iter().map(|(k, _)| *k).collect();
                return Err(Error::invalid(format!(
                    "unknown setting `{key}` in the address; the page knows {}",
                    known.join(", ")
                )));
            }
        }
        Ok(())
    }

    /// The run's parameters, checked as `jostle run` checks them.
    pub fn params(&self) -> Result<SimParams, Error> {
        self.settings.params()
    }

    /// How fast the page steps: as the address says, else one step a
    /// frame under `none` and a quarter of real time under `dem` (as
    /// `jostle view`).
    pub fn pace(&self) -> Pace {
        self.pace.unwrap_or_else(|| {
            Pace::default_for(self.settings.model.response == Some(Response::Dem))
        })
    }

    /// The start scene for [`PageSettings::n`] spheres.
    pub fn scene(&self) -> Result<SceneSpec, Error> {
        if self.n == 0 {
            return Err(Error::invalid(
                "n=0: the page needs at least one sphere (n=4096, say)",
            ));
        }
        self.settings.scene(self.n)
    }
}

/// The command-line name of `value`.
pub fn name<T: ValueEnum>(value: T) -> String {
    value
        .to_possible_value()
        .map(|v| v.get_name().to_owned())
        .unwrap_or_default()
}

fn number<T: std::str::FromStr>(key: &str, value: &str) -> Result<T, Error> {
    value
        .parse()
        .map_err(|_| Error::invalid(format!("{key}={value:?} is not a number")))
}

fn choice<T: ValueEnum>(key: &str, value: &str) -> Result<T, Error> {
    T::from_str(value, true).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value())
            .filter(|v| !v.is_hide_set())
            .map(|v| v.get_name().to_owned())
            .collect();
        Error::invalid(format!(
            "{key}={value:?} is not one of {}",
            names.join(", ")
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use jostle::sim::SceneKind;

    #[test]
    fn the_issue_s_example_address_is_read() {
        let p = PageSettings::parse("?n=100000&scene=lattice&response=dem&engine=gpu-grid&seed=3")
            .unwrap();
        assert_eq!(p.n, 100_000);
        assert_eq!(p.settings.scene.scene, Some(SceneKind::Lattice));
        assert_eq!(p.settings.model.response, Some(Response::Dem));
        assert_eq!(p.engine, EngineKind::GpuGrid);
        assert_eq!(p.settings.scene.seed, Some(3));
        assert_eq!(p.params().unwrap().seed, 3);
    }

    #[test]
    fn an_empty_address_gives_the_defaults() {
        let p = PageSettings::parse("").unwrap();
        assert_eq!(p.n, 16384);
        assert_eq!(p.engine, EngineKind::GpuGrid);
        assert_eq!(p.mode, RenderMode::Impostor);
        assert_eq!(p.steps, None);
        assert!(!p.paused);
    }

    #[test]
    fn values_are_decoded_and_spelled_as_on_the_command_line() {
        let p = PageSettings::parse("engine=GPU-GRID&steps=20&color-by=speed&radius=0.02&dt=1e-3")
            .unwrap();
        assert_eq!(p.engine, EngineKind::GpuGrid);
        assert_eq!(p.steps, Some(20));
        assert_eq!(p.color_by, ColorBy::Speed);
        assert_eq!(p.settings.scene.radius, Some(0.02));
        assert_eq!(p.settings.model.dt, Some(1e-3));
        let p = PageSettings::parse("mode=points&paused=1&box=%32&up=z").unwrap();
        assert_eq!(p.up, UpAxis::Z);
        assert_eq!(p.mode, RenderMode::Points);
        assert!(p.paused);
        assert_eq!(p.settings.scene.box_size, Some(2.0));
        // The pace: as given, else by the response, as `jostle view`.
        assert_eq!(
            PageSettings::parse("").unwrap().pace(),
            Pace::StepsPerFrame(1)
        );
        assert_eq!(
            PageSettings::parse("response=dem").unwrap().pace(),
            Pace::Speed(0.25)
        );
        assert_eq!(
            PageSettings::parse("response=dem&steps-per-frame=8")
                .unwrap()
                .pace(),
            Pace::StepsPerFrame(8)
        );
        assert_eq!(
            PageSettings::parse("speed=0.5").unwrap().pace(),
            Pace::Speed(0.5)
        );
    }

    #[test]
    fn bad_addresses_are_refused_with_what_to_do() {
        for (query, says) in [
            ("nn=5", "unknown setting `nn`"),
            ("n=many", "n=\"many\" is not a number"),
            ("n=0", "at least one sphere"),
            ("engine=cpu-seq", "GPU engines only"),
            ("engine=gpu", "is not one of"),
            ("radius=-1", "radius"),
            ("mode=sideways", "is not one of"),
            ("steps-per-frame=0", "1 to 64"),
            ("speed=0", "above 0"),
            ("speed=fast", "is not a number"),
            ("response=dem&restitution-coeff=2", "restitution"),
        ] {
            let e = PageSettings::parse(query).expect_err(query).to_string();
            assert!(e.contains(says), "{query}: {e}");
        }
    }
}
