//! Outlets (a case file's `[[outlets]]`): regions whose spheres leave the
//! run, counted with their mass — a silo's discharge rate — and,
//! optionally, put back in at rest at a random clear place of an inlet
//! box (`reinsert`), so that a silo reaches a steady flow and keeps it
//! (the usual technique for discharge studies).
//!
//! ```toml
//! [[outlets]]
//! name = "below"
//! shape = "block"              # block | sphere | cylinder | plane
//! lo = [-1, -1, -1]
//! hi = [1, 0, 1]
//! reinsert = { lo = [-0.1, 0.5, -0.1], hi = [0.1, 0.6, 0.1] }   # default: removed for good
//! ```
//!
//! A sphere is in an outlet when its centre is: inside a block or a
//! ball, inside a cylinder's radius within its span, or on the side of a
//! plane its normal points to. The run looks every `outlet_every` steps
//! (`[run]`, `--outlet-every`, default 100), so a sphere is counted in
//! the look after it entered.

use glam::Vec3;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::sim::ParticleState;

/// One `[[outlets]]` entry as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutletSpec {
    /// Its name in the outlet log. Default `outlet K` (K from 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// `block`, `sphere`, `cylinder` or `plane`. Required.
    #[serde(default)]
    pub shape: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lo: Option<[f32; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hi: Option<[f32; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre: Option<[f32; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f32; 3]>,
    /// cylinder: from where to where along the axis from the centre.
    /// Default endless.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub span: Option<[f32; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<[f32; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<[f32; 3]>,
    /// Where what leaves comes back in. Default: nowhere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reinsert: Option<BoxSpec>,
}

/// `{ lo = [x, y, z], hi = [x, y, z] }`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    pub lo: [f32; 3],
    pub hi: [f32; 3],
}

/// The region of an outlet.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Region {
    Block {
        lo: Vec3,
        hi: Vec3,
    },
    Ball {
        centre: Vec3,
        radius: f32,
    },
    /// Unit axis; `lo..hi` along it from `centre`.
    Tube {
        centre: Vec3,
        axis: Vec3,
        radius: f32,
        lo: f32,
        hi: f32,
    },
    /// The side the unit normal points to.
    HalfSpace {
        point: Vec3,
        normal: Vec3,
    },
}

impl Region {
    /// Whether the point `x` is in it.
    pub fn contains(&self, x: Vec3) -> bool {
        match *self {
            Region::Block { lo, hi } => x.cmpge(lo).all() && x.cmplt(hi).all(),
            Region::Ball { centre, radius } => (x - centre).length_squared() < radius * radius,
            Region::Tube {
                centre,
                axis,
                radius,
                lo,
                hi,
            } => {
                let d = x - centre;
                let h = d.dot(axis);
                h >= lo && h < hi && (d - axis * h).length_squared() < radius * radius
            }
            Region::HalfSpace { point, normal } => (x - point).dot(normal) > 0.0,
        }
    }
}

/// An outlet, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Outlet {
    pub name: String,
    pub region: Region,
    /// The inlet box (lo, hi) where its spheres come back in.
    pub reinsert: Option<(Vec3, Vec3)>,
}

/// What one look at the outlets did, per outlet.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tally {
    /// Spheres that entered it.
    pub count: u32,
    /// Their mass, kg.
    pub mass: f64,
    /// How many of them were put back in (the rest found no room).
    pub reinserted: u32,
}

impl OutletSpec {
    /// The outlet this entry describes (`k`: its place, from 0), or a
    /// message naming it and the key.
    pub fn outlet(&self, k: usize) -> Result<Outlet, String> {
        let name = self
            .name
            .clone()
            .unwrap_or_else(|| format!("outlet {}", k + 1));
        self.build(name.clone())
            .map_err(|e| format!("[[outlets]] {} ({name}): {e}", k + 1))
    }

    fn build(&self, name: String) -> Result<Outlet, String> {
        let v = |key: &str, a: Option<[f32; 3]>| -> Result<Vec3, String> {
            let v = Vec3::from(a.ok_or_else(|| format!("a {} needs {key}", self.shape))?);
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("{key} must be finite"))
            }
        };
        let unit = |key: &str, a: Option<[f32; 3]>| -> Result<Vec3, String> {
            let d = v(key, a)?;
            if d.length() > 1e-12 {
                Ok(d.normalize())
            } else {
                Err(format!("{key} has zero length: give a direction"))
            }
        };
        let uses: &[&str] = match self.shape.as_str() {
            "block" => &["lo", "hi"],
            "sphere" => &["centre", "radius"],
            "cylinder" => &["centre", "axis", "radius", "span"],
            "plane" => &["point", "normal"],
            "" => return Err("shape is missing: block, sphere, cylinder or plane".into()),
            other => {
                return Err(format!(
                    "unknown shape {other}: an outlet is a block, sphere, cylinder or plane"
                ));
            }
        };
        let given = [
            ("lo", self.lo.is_some()),
            ("hi", self.hi.is_some()),
            ("centre", self.centre.is_some()),
            ("radius", self.radius.is_some()),
            ("axis", self.axis.is_some()),
            ("span", self.span.is_some()),
            ("point", self.point.is_some()),
            ("normal", self.normal.is_some()),
        ];
        if let Some((key, _)) = given.iter().find(|(k, g)| *g && !uses.contains(k)) {
            return Err(format!(
                "a {} has no {key} (its keys: {})",
                self.shape,
                uses.join(", ")
            ));
        }
        let radius = || -> Result<f32, String> {
            match self.radius {
                Some(r) if r > 0.0 && r.is_finite() => Ok(r),
                Some(r) => Err(format!("radius must be > 0 and finite, not {r}")),
                None => Err(format!("a {} needs radius", self.shape)),
            }
        };
        let region = match self.shape.as_str() {
            "block" => {
                let (lo, hi) = (v("lo", self.lo)?, v("hi", self.hi)?);
                if !lo.cmplt(hi).all() {
                    return Err(format!(
                        "a block needs lo < hi on every axis (lo {lo}, hi {hi})"
                    ));
                }
                Region::Block { lo, hi }
            }
            "sphere" => Region::Ball {
                centre: v("centre", self.centre)?,
                radius: radius()?,
            },
            "cylinder" => {
                let [lo, hi] = self.span.unwrap_or([f32::NEG_INFINITY, f32::INFINITY]);
                if lo.is_nan() || hi.is_nan() || lo >= hi {
                    return Err(format!("span must go up (from {lo} to {hi})"));
                }
                Region::Tube {
                    centre: v("centre", self.centre)?,
                    axis: unit("axis", self.axis)?,
                    radius: radius()?,
                    lo,
                    hi,
                }
            }
            _ => Region::HalfSpace {
                point: v("point", self.point)?,
                normal: unit("normal", self.normal)?,
            },
        };
        let reinsert = match &self.reinsert {
            None => None,
            Some(b) => {
                let (lo, hi) = (Vec3::from(b.lo), Vec3::from(b.hi));
                if !(lo.is_finite() && hi.is_finite() && lo.cmplt(hi).all()) {
                    return Err(format!(
                        "reinsert needs finite lo < hi on every axis (lo {lo}, hi {hi})"
                    ));
                }
                Some((lo, hi))
            }
        };
        Ok(Outlet {
            name,
            region,
            reinsert,
        })
    }
}

/// Tries before a sphere to be put back in is given up (it leaves for
/// good, counted as not put back).
const PLACE_TRIES: u32 = 200;

/// Applies `outlets` to `state`: which spheres leave the run (`gone`),
/// which are put back in elsewhere (`moved`: their position is now a clear
/// place in their outlet's inlet box, at rest and not spinning), and each
/// outlet's tally. A sphere in two outlets counts in the first.
pub fn apply(
    outlets: &[Outlet],
    state: &mut ParticleState,
    rng: &mut impl Rng,
) -> (Vec<bool>, Vec<bool>, Vec<Tally>) {
    let n = state.len();
    let mut gone = vec![false; n];
    let mut moved = vec![false; n];
    let mut tally = vec![Tally::default(); outlets.len()];
    let mut leaving: Vec<(usize, usize)> = Vec::new();
    for (i, p) in state.positions.iter().enumerate() {
        if let Some(k) = outlets.iter().position(|o| o.region.contains(p.truncate())) {
            leaving.push((i, k));
            tally[k].count += 1;
            tally[k].mass += f64::from(state.velocities[i].w);
        }
    }
    if leaving.is_empty() {
        return (gone, moved, tally);
    }
    for &(i, _) in &leaving {
        gone[i] = true;
    }
    let r_max = state.positions.iter().map(|p| p.w).fold(0.0, f32::max);
    for (k, o) in outlets.iter().enumerate() {
        let Some((lo, hi)) = o.reinsert else {
            continue;
        };
        // The spheres already near the inlet (not leaving), then each one
        // put back as it is placed.
        let reach = Vec3::splat(2.0 * r_max);
        let mut near: Vec<glam::Vec4> = state
            .positions
            .iter()
            .enumerate()
            .filter(|(j, p)| {
                !gone[*j]
                    && p.truncate().cmpge(lo - reach).all()
                    && p.truncate().cmple(hi + reach).all()
            })
            .map(|(_, p)| *p)
            .collect();
        for &(i, _) in leaving.iter().filter(|(_, m)| *m == k) {
            let r = state.positions[i].w;
            let (a, b) = (lo + r, hi - r);
            if !a.cmplt(b).all() {
                continue;
            }
            let place = (0..PLACE_TRIES).find_map(|_| {
                let x = Vec3::new(
                    rng.random_range(a.x..b.x),
                    rng.random_range(a.y..b.y),
                    rng.random_range(a.z..b.z),
                );
                let clear = near
                    .iter()
                    .all(|q| (q.truncate() - x).length_squared() >= (q.w + r) * (q.w + r));
                clear.then_some(x)
            });
            if let Some(x) = place {
                state.positions[i] = x.extend(r);
                state.velocities[i] = Vec3::ZERO.extend(state.velocities[i].w);
                state.omegas[i] = glam::Vec4::ZERO;
                near.push(state.positions[i]);
                gone[i] = false;
                moved[i] = true;
                tally[k].reinserted += 1;
            }
        }
    }
    (gone, moved, tally)
}

/// `state` without the spheres `gone` marks, in order.
pub fn remove(state: &ParticleState, gone: &[bool]) -> ParticleState {
    let keep = |v: &Vec<glam::Vec4>| -> Vec<glam::Vec4> {
        v.iter()
            .zip(gone)
            .filter(|(_, g)| !**g)
            .map(|(x, _)| *x)
            .collect()
    };
    ParticleState {
        positions: keep(&state.positions),
        velocities: keep(&state.velocities),
        colours: keep(&state.colours),
        omegas: keep(&state.omegas),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4;
    use rand::SeedableRng;

    fn parse(s: &str) -> Result<Outlet, String> {
        toml::from_str::<OutletSpec>(s).unwrap().outlet(0)
    }

    #[test]
    fn regions_hold_what_they_should() {
        let block = parse("shape = 'block'\nlo = [0, 0, 0]\nhi = [1, 1, 1]").unwrap();
        assert!(block.region.contains(Vec3::splat(0.5)));
        assert!(!block.region.contains(Vec3::new(0.5, 1.0, 0.5)));
        let tube = parse("shape = 'cylinder'\ncentre = [0, 0, 0]\naxis = [0, 2, 0]\nradius = 0.1\nspan = [-1, 0]").unwrap();
        assert!(tube.region.contains(Vec3::new(0.05, -0.5, 0.05)));
        assert!(!tube.region.contains(Vec3::new(0.05, 0.5, 0.05)));
        assert!(!tube.region.contains(Vec3::new(0.2, -0.5, 0.0)));
        let below = parse("shape = 'plane'\npoint = [0, -1, 0]\nnormal = [0, -1, 0]").unwrap();
        assert!(below.region.contains(Vec3::new(9.0, -1.5, 9.0)));
        assert!(!below.region.contains(Vec3::new(9.0, -0.5, 9.0)));
        let ball = parse("shape = 'sphere'\ncentre = [1, 1, 1]\nradius = 0.5").unwrap();
        assert!(ball.region.contains(Vec3::new(1.2, 1.2, 1.2)));
        for (text, want) in [
            ("shape = 'cone'", "an outlet is a block"),
            ("shape = 'block'\nlo = [0, 0, 0]\nhi = [1, 0, 1]", "lo < hi"),
            ("shape = 'sphere'\ncentre = [0, 0, 0]", "needs radius"),
            (
                "shape = 'plane'\npoint = [0, 0, 0]\nnormal = [0, 0, 0]",
                "zero length",
            ),
            (
                "shape = 'block'\nlo = [0, 0, 0]\nhi = [1, 1, 1]\nradius = 2",
                "a block has no radius",
            ),
            (
                "shape = 'block'\nlo = [0, 0, 0]\nhi = [1, 1, 1]\nreinsert = { lo = [0, 0, 0], hi = [0, 1, 1] }",
                "reinsert needs",
            ),
        ] {
            let e = parse(text).unwrap_err();
            assert!(
                e.starts_with("[[outlets]] 1 (outlet 1): ") && e.contains(want),
                "{e}"
            );
        }
    }

    #[test]
    fn what_enters_is_counted_and_put_back_clear_of_the_rest() {
        let outlet = parse(
            "shape = 'block'\nlo = [-10, -10, -10]\nhi = [10, 0, 10]\n\
             reinsert = { lo = [0, 5, 0], hi = [0.5, 5.5, 0.5] }",
        )
        .unwrap();
        let mut state = ParticleState::default();
        for k in 0..40 {
            let y = if k % 2 == 0 { -1.0 } else { 1.0 + k as f32 };
            state
                .positions
                .push(Vec4::new(0.2 * k as f32, y, 0.0, 0.05));
            state.velocities.push(Vec4::new(0.0, -3.0, 0.0, 2.0));
            state.omegas.push(Vec4::ONE);
            state.colours.push(Vec4::ONE);
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let (gone, moved, tally) = apply(std::slice::from_ref(&outlet), &mut state, &mut rng);
        assert_eq!(tally[0].count, 20);
        assert_eq!(tally[0].mass, 40.0);
        // The 0.5 m box takes them all, clear of one another.
        assert_eq!(tally[0].reinserted, 20);
        assert!(gone.iter().all(|g| !g));
        assert_eq!(moved.iter().filter(|m| **m).count(), 20);
        for (i, p) in state.positions.iter().enumerate() {
            if moved[i] {
                assert!(p.y >= 5.05 && p.y <= 5.45 && state.velocities[i].y == 0.0);
                for (j, q) in state.positions.iter().enumerate() {
                    if j != i {
                        assert!((p.truncate() - q.truncate()).length() >= 0.1);
                    }
                }
            }
        }
        // Without an inlet they go.
        let plain = Outlet {
            reinsert: None,
            ..outlet
        };
        let mut s2 = state.clone();
        s2.positions[3].y = -2.0;
        let (gone, _, tally) = apply(&[plain], &mut s2, &mut rng);
        assert_eq!(tally[0].count, 1);
        assert_eq!(remove(&s2, &gone).len(), 39);
    }
}
