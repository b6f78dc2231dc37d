//! Case files: a whole run in one declarative TOML file — `jostle run
//! case.toml`, Python's `Simulation.from_case(path)`.
//!
//! ```toml
//! [run]                  # what to do: engine, spheres, steps, init, out, save_every
//! [scene]                # kind, box, radius, radius_range, seed, pour_rate, pour_width
//! [model]                # response, dt, normal, tangential, damping_form, damping_mode, …
//! [material]             # the one material of a run without [[materials]]
//! [boundaries]           # ground, walls, wall_material, periodic, domain, restitution
//! [[materials]]          # one per sphere type: name, density, youngs, …
//! [[pairs]]              # overrides: materials = ["glass", "steel"], friction = …
//! ```
//!
//! Every key is the command-line option of the same name (`box` is
//! `--box`, `normal` is `--normal`, `kind` is `--scene`); an option given
//! on the command line replaces the file's key ([`Settings::over`]).
//! Paths in `[run]` are relative to the case file. [`Case::to_toml`]
//! writes the full case, every default spelled out (`--write-case`), which
//! reproduces the run exactly; outputs record it.
//!
//! Errors name the file, the line and the key: an unknown key (with the
//! nearest known one), a value of the wrong type, a value out of range (a
//! material with E ≤ 0, ν outside (−1, 0.5), e outside [0, 1]), a pair
//! override for an unknown material.

use std::path::{Path, PathBuf};

use super::Settings;
use super::settings::nearest_key;
use crate::Error;

/// A case file, read: the settings and where the file is.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    pub settings: Settings,
    /// The file it was read from (paths in `[run]` are relative to it).
    pub path: PathBuf,
}

impl Case {
    /// Reads and checks `path`.
    pub fn read(path: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::invalid(format!("cannot read the case file {}: {e}", path.display()))
        })?;
        Self::parse(&text, path)
    }

    /// Parses and checks `text`, read from `path` (for messages and
    /// relative paths).
    pub fn parse(text: &str, path: &Path) -> Result<Self, Error> {
        let mut settings: Settings = toml::from_str(text).map_err(|e| syntax(path, text, &e))?;
        let dir = path.parent().unwrap_or(Path::new(""));
        let meshes = settings.walls.iter_mut().map(|w| &mut w.file);
        for p in [
            &mut settings.run.init,
            &mut settings.run.out,
            &mut settings.run.wall_forces,
            &mut settings.run.walls_out,
            &mut settings.run.outlet_log,
            &mut settings.run.thermo_out,
            &mut settings.run.contacts_out,
        ]
        .into_iter()
        .chain(meshes)
        .flatten()
        {
            if p.is_relative() && p != Path::new("none") {
                *p = dir.join(&*p);
            }
        }
        for t in settings.walls.iter_mut().filter_map(|w| w.table.as_mut()) {
            if t.file.is_relative() {
                t.file = dir.join(&t.file);
            }
        }
        let case = Case {
            settings,
            path: path.to_path_buf(),
        };
        case.check(text)?;
        Ok(case)
    }

    /// The settings' own checks (ranges, materials, overrides), each
    /// message given the file and, where it can be found, the line.
    fn check(&self, text: &str) -> Result<(), Error> {
        self.settings
            .physics()
            .and_then(|_| self.settings.outlets())
            .and_then(|_| {
                self.settings
                    .scene(self.settings.run.spheres.unwrap_or(1).max(1))
            })
            .map(|_| ())
            .map_err(|e| {
                let msg = e.to_string();
                let line = locate(text, &msg)
                    .map(|l| format!(", line {l}"))
                    .unwrap_or_default();
                Error::invalid(format!("{}{line}: {msg}", self.path.display()))
            })
    }

    /// The full case, every default spelled out: settings that give
    /// exactly the run `self` gives.
    pub fn to_toml(settings: &Settings) -> Result<String, Error> {
        let full = settings.resolved()?;
        let body = toml::to_string_pretty(&full)
            .map_err(|e| Error::invalid(format!("writing the case: {e}")))?;
        Ok(format!(
            "# jostle case file (jostle {}): every setting of the run, defaults included.\n\
             # `jostle run FILE` runs it; an option on the command line replaces its key.\n\n{body}",
            env!("CARGO_PKG_VERSION")
        ))
    }
}

/// A TOML or type error of `text`, with the file and, for an unknown key,
/// the nearest known one. The `toml` crate's message carries the line,
/// the column and the line itself.
fn syntax(path: &Path, text: &str, e: &toml::de::Error) -> Error {
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
    let message = e.message().trim().to_string();
    let hint = message
        .strip_prefix("unknown field `")
        .and_then(|rest| rest.split('`').next())
        .and_then(|key| {
            let near = nearest_key(key).or_else(|| nearest_section(key))?;
            (near != key).then(|| format!(" (did you mean {near}?)"))
        })
        .unwrap_or_default();
    let at = line.map(|l| format!(", line {l}")).unwrap_or_default();
    let shown = e
        .span()
        .and_then(|s| text.get(s.clone()))
        .map(|t| format!(" [{}]", t.trim()))
        .unwrap_or_default();
    Error::invalid(format!("{}{at}: {message}{hint}{shown}", path.display()))
}

/// The nearest section or material key, for keys outside the settings'
/// sections.
fn nearest_section(key: &str) -> Option<String> {
    const NAMES: [&str; 19] = [
        "run",
        "scene",
        "model",
        "material",
        "boundaries",
        "materials",
        "pairs",
        "engine",
        "spheres",
        "steps",
        "init",
        "init_frame",
        "out",
        "save_every",
        "name",
        "restitution",
        "cohesion",
        "density",
        "youngs",
    ];
    NAMES
        .iter()
        .map(|n| (strsim::jaro_winkler(key, n), *n))
        .filter(|(s, _)| *s > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, n)| n.to_string())
}

/// The line of `text` an error message points at: the first line that
/// sets the key the message names (`material "glass": youngs = 0 …` looks
/// for `youngs` after `name = "glass"`).
fn locate(text: &str, message: &str) -> Option<usize> {
    let after = message
        .split('"')
        .nth(1)
        .filter(|_| message.contains("material"))
        .and_then(|name| {
            text.lines().position(|l| {
                let l = l.trim();
                l.starts_with("name") && l.contains(&format!("\"{name}\""))
            })
        })
        .unwrap_or(0);
    let key = message
        .split_whitespace()
        .zip(message.split_whitespace().skip(1))
        .find(|(_, eq)| *eq == "=")
        .map(|(k, _)| k.trim_start_matches("--").replace('-', "_"))?;
    text.lines()
        .enumerate()
        .skip(after)
        .find(|(_, l)| {
            let l = l.trim_start();
            l.strip_prefix(key.as_str())
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map(|(i, _)| i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{NormalModel, Response};

    const CASE: &str = r#"
[run]
spheres = 500
steps = 20
out = "out.dump"

[model]
response = "dem"
normal = "hertz"
damping_form = "ratio"

[boundaries]
ground = 0.0
wall_material = "particles"

[[materials]]
name = "glass"
density = 2500.0
youngs = 6.3e7
poisson = 0.24
restitution = 0.9

[[materials]]
name = "steel"
density = 7800.0
youngs = 2.0e8
restitution = 0.6
friction = 0.3

[[pairs]]
materials = ["glass", "steel"]
friction = 0.2
"#;

    fn parse(text: &str) -> Result<Case, Error> {
        Case::parse(text, Path::new("cases/mix.toml"))
    }

    #[test]
    fn a_case_reads_into_settings_and_relative_paths_follow_the_file() {
        let c = parse(CASE).unwrap();
        let s = &c.settings;
        assert_eq!(s.model.response, Some(Response::Dem));
        assert_eq!(s.model.normal_model, Some(NormalModel::Hertz));
        assert_eq!(s.materials.len(), 2);
        assert_eq!(s.run.out.as_deref(), Some(Path::new("cases/out.dump")));
        let physics = s.physics().unwrap();
        assert_eq!((physics.pairs.types, physics.pairs.bodies), (2, 3));
        assert_eq!(physics.pairs.get(0, 1).friction, 0.2);
    }

    #[test]
    fn the_written_case_reads_back_to_the_same_run() {
        let c = parse(CASE).unwrap();
        let text = Case::to_toml(&c.settings).unwrap();
        let back = Case::parse(&text, Path::new("cases/full.toml")).unwrap();
        assert_eq!(
            back.settings.physics().unwrap(),
            c.settings.physics().unwrap()
        );
        assert!(text.contains("dt = "), "{text}");
        // One material, every default spelled out.
        let one = Case::to_toml(&Settings::default()).unwrap();
        let back = Case::parse(&one, Path::new("one.toml")).unwrap();
        assert_eq!(
            back.settings.params().unwrap(),
            Settings::default().params().unwrap()
        );
        assert!(one.contains("stiffness = 8000"), "{one}");
    }

    #[test]
    fn bad_cases_name_the_file_line_key_value_and_limit() {
        // (the edit, the text on the line the message must name, what it
        // must say)
        let cases = [
            (
                ("friction = 0.3", "frction = 0.3"),
                "frction",
                "did you mean friction",
            ),
            (
                ("steps = 20", "steps = \"twenty\""),
                "twenty",
                "invalid type",
            ),
            (
                ("youngs = 6.3e7", "youngs = 0.0"),
                "youngs = 0.0",
                "youngs = 0",
            ),
            (
                ("poisson = 0.24", "poisson = 0.7"),
                "poisson = 0.7",
                "(−1, 0.5)",
            ),
            (
                ("restitution = 0.6", "restitution = 1.2"),
                "restitution = 1.2",
                "[0, 1]",
            ),
            (
                ("[\"glass\", \"steel\"]", "[\"glass\", \"brass\"]"),
                "",
                "\"brass\"",
            ),
            (("[model]", "[modle]"), "", "did you mean model"),
        ];
        for ((from, to), on_line, needle) in cases {
            let text = CASE.replace(from, to);
            let at = if on_line.is_empty() {
                "mix.toml".to_string()
            } else {
                let line = text.lines().position(|l| l.contains(on_line)).unwrap() + 1;
                format!("line {line}:")
            };
            let at = at.as_str();
            let msg = parse(&text).unwrap_err().to_string();
            assert!(msg.starts_with("cases/mix.toml"), "{msg}");
            assert!(
                msg.contains(at) && msg.contains(needle),
                "{msg:?}: {at}, {needle}"
            );
            assert!(!msg.trim().contains('\n'), "one line: {msg:?}");
        }
    }
}
