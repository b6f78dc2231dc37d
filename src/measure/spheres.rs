//! Each sphere's sums over its contacts (`run --columns`): the contact
//! force and torque on it, its contact count, and its particle stress
//! (Love–Weber) σᵢ = (1/Vᵢ) Σ_c f_c ⊗ l_c, f_c the force contact c puts on
//! sphere i and l_c the branch vector from its centre to the contact point
//! (tension positive; its symmetric part is written). Summed over a
//! volume's spheres, Vᵢσᵢ is that volume's contact stress times its volume
//! (Σ f ⊗ l over the contacts inside, plus the boundary terms), the sum the
//! coarse-graining's contact stress is held to.

use glam::{DMat3, DVec3, Vec4Swizzles};

use super::contacts::ContactRecord;
use crate::sim::ParticleState;

/// Per-sphere sums of a state's contacts, in the state's order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SphereSums {
    pub force: Vec<DVec3>,
    pub torque: Vec<DVec3>,
    pub contacts: Vec<u32>,
    /// Σ_c f_c ⊗ l_c (N·m; over the sphere's volume: its stress): column
    /// β row α holds f_α·l_β.
    pub moment: Vec<DMat3>,
}

impl SphereSums {
    /// The sums of `records` (each contact once, `measure::contact_list`)
    /// over the spheres of `state`.
    pub fn of(state: &ParticleState, records: &[ContactRecord]) -> Self {
        let n = state.len();
        let mut s = SphereSums {
            force: vec![DVec3::ZERO; n],
            torque: vec![DVec3::ZERO; n],
            contacts: vec![0; n],
            moment: vec![DMat3::ZERO; n],
        };
        let mut add = |i: usize, f: DVec3, t: DVec3, point: DVec3| {
            let l = point - state.positions[i].xyz().as_dvec3();
            s.force[i] += f;
            s.torque[i] += t;
            s.contacts[i] += 1;
            // f ⊗ l: column β is f·l_β.
            s.moment[i] += DMat3::from_cols(f * l.x, f * l.y, f * l.z);
        };
        for r in records {
            let f = (r.normal_force + r.tangential_force).as_dvec3();
            let point = r.point.as_dvec3();
            add(r.a as usize, f, r.torque_a.as_dvec3(), point);
            if let Some(b) = r.b() {
                add(b as usize, -f, r.torque_b.as_dvec3(), point);
            }
        }
        s
    }

    /// Sphere i's stress, Pa: its moment over its volume 4/3·π·r³,
    /// symmetrised, as (xx, yy, zz, xy, xz, yz).
    pub fn stress(&self, i: usize, radius: f32) -> [f64; 6] {
        let v = 4.0 / 3.0 * std::f64::consts::PI * f64::from(radius).powi(3);
        let m = self.moment[i];
        let at = |a: usize, b: usize| 0.5 * (m.col(b)[a] + m.col(a)[b]) / v;
        [at(0, 0), at(1, 1), at(2, 2), at(0, 1), at(0, 2), at(1, 2)]
    }
}

/// The columns `run --columns` can add to a trajectory, by group.
pub const COLUMN_GROUPS: [(&str, &[&str]); 4] = [
    ("force", &["fx", "fy", "fz"]),
    ("torque", &["tqx", "tqy", "tqz"]),
    ("contacts", &["contacts"]),
    ("stress", &["sxx", "syy", "szz", "sxy", "sxz", "syz"]),
];

/// The named columns of `groups` (names of [`COLUMN_GROUPS`]) for the
/// spheres of `state`, as frame attributes.
pub fn columns(
    state: &ParticleState,
    sums: &SphereSums,
    groups: &[String],
) -> Vec<crate::io::Attribute> {
    use crate::io::{Attribute, Values};
    let vec3 = |v: &[DVec3], names: &[&str]| -> Vec<Attribute> {
        (0..3)
            .map(|d| Attribute {
                name: names[d].into(),
                values: Values::Float(v.iter().map(|x| x[d]).collect()),
            })
            .collect()
    };
    let mut out = Vec::new();
    for g in groups {
        match g.as_str() {
            "force" => out.extend(vec3(&sums.force, COLUMN_GROUPS[0].1)),
            "torque" => out.extend(vec3(&sums.torque, COLUMN_GROUPS[1].1)),
            "contacts" => out.push(Attribute {
                name: "contacts".into(),
                values: Values::Int(sums.contacts.iter().map(|&c| i64::from(c)).collect()),
            }),
            "stress" => {
                let all: Vec<[f64; 6]> = (0..state.len())
                    .map(|i| sums.stress(i, state.positions[i].w))
                    .collect();
                for (k, name) in COLUMN_GROUPS[3].1.iter().enumerate() {
                    out.push(Attribute {
                        name: (*name).into(),
                        values: Values::Float(all.iter().map(|s| s[k]).collect()),
                    });
                }
            }
            _ => {}
        }
    }
    out
}
