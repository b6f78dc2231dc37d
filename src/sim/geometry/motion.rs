//! How a wall moves: a steady velocity, a rotation about an axis, a
//! wiggle, a table of displacements and angles (`table.rs`), in any
//! combination (one rotation: `rotate` or the table's angle), and when it
//! is there at all. The wall's
//! pose at time t maps its own frame (the case file's numbers) to the
//! world: x ↦ R(ωt)·(x − c) + c + d(t), the rotation about the line
//! through `c` and the displacement d(t) = v·t + A·sin(2πt/T). Evaluated
//! in f64 from the time, so a drum turned for a million steps is where
//! ω·t says, not where a million small f32 turns would have put it.

use std::sync::Arc;

use glam::{DQuat, DVec3, Quat, Vec3};

use super::table::MotionTable;

/// A rotation about the line through `point` along the unit `axis`, at
/// `omega` rad/s (right-handed about the axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotation {
    pub point: Vec3,
    pub axis: Vec3,
    pub omega: f32,
}

/// A sinusoidal displacement A·sin(2πt/T).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wiggle {
    pub amplitude: Vec3,
    pub period: f32,
}

/// A wall's motion and the time it is there. Default: still, always.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// Steady velocity, m/s. Default zero.
    pub velocity: Vec3,
    pub rotation: Option<Rotation>,
    pub wiggle: Option<Wiggle>,
    /// Displacements (added to the others) and angles (the rotation, when
    /// it has an `angle` column) at given times. Default none.
    pub table: Option<Arc<MotionTable>>,
    /// The wall is there from this time on (s). Default 0.
    pub from: f64,
    /// … and until this time (s), when it is removed (a lid, an outlet's
    /// gate). Default: never.
    pub until: f64,
}

impl Default for Motion {
    fn default() -> Self {
        Motion {
            velocity: Vec3::ZERO,
            rotation: None,
            wiggle: None,
            table: None,
            from: 0.0,
            until: f64::INFINITY,
        }
    }
}

/// A wall's pose at one time: its frame in the world, its velocity field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// The rotation R and its centre c, the displacement d.
    pub rotation: Quat,
    pub centre: Vec3,
    pub offset: Vec3,
    /// Velocity of the frame's origin point c + d, m/s.
    pub velocity: Vec3,
    /// Angular velocity, rad/s.
    pub spin: Vec3,
}

impl Pose {
    /// Where the wall's own point `x` is in the world.
    #[inline]
    pub fn to_world(&self, x: Vec3) -> Vec3 {
        self.rotation * (x - self.centre) + self.centre + self.offset
    }

    /// Where the world's point `x` is in the wall's own frame.
    #[inline]
    pub fn to_local(&self, x: Vec3) -> Vec3 {
        self.rotation.inverse() * (x - self.centre - self.offset) + self.centre
    }

    /// The velocity of the wall's surface at world point `x`.
    #[inline]
    pub fn velocity_at(&self, x: Vec3) -> Vec3 {
        self.velocity + self.spin.cross(x - self.centre - self.offset)
    }
}

impl Motion {
    /// Checks the numbers: finite, an axis of non-zero length, a positive
    /// period, `from` before `until`.
    pub fn validate(&self) -> Result<(), String> {
        if !self.velocity.is_finite() {
            return Err(format!("velocity must be finite, not {}", self.velocity));
        }
        if let Some(r) = self.rotation {
            if !(r.point.is_finite() && r.axis.is_finite() && r.omega.is_finite()) {
                return Err("rotate: point, axis and the speed must be finite".into());
            }
            if (r.axis.length() - 1.0).abs() > 1e-4 {
                return Err("rotate: the axis has zero length: give a direction".into());
            }
        }
        if let Some(w) = self.wiggle
            && !(w.amplitude.is_finite() && w.period > 0.0 && w.period.is_finite())
        {
            return Err(format!(
                "wiggle: the amplitude must be finite and the period > 0 (period {})",
                w.period
            ));
        }
        if self.rotation.is_some() && self.table_turns() {
            return Err(
                "rotate and a table with an angle column both turn the wall: give one".into(),
            );
        }
        if self.from.is_nan() || self.until.is_nan() || self.from >= self.until {
            return Err(format!(
                "from must be before until (from {}, until {})",
                self.from, self.until
            ));
        }
        Ok(())
    }

    /// Whether the wall moves at all.
    pub fn moves(&self) -> bool {
        self.velocity != Vec3::ZERO
            || self.rotation.is_some_and(|r| r.omega != 0.0)
            || self.wiggle.is_some_and(|w| w.amplitude != Vec3::ZERO)
            || self.table.as_ref().is_some_and(|t| t.moves())
    }

    /// Whether its table turns it (has an `angle` column).
    fn table_turns(&self) -> bool {
        self.table.as_ref().is_some_and(|t| t.angles.is_some())
    }

    /// The line it turns about, (point, unit axis): `rotate`'s or its
    /// table's; `None` when it does not turn.
    pub fn turning(&self) -> Option<(Vec3, Vec3)> {
        match (&self.rotation, &self.table) {
            (Some(r), _) => Some((r.point, r.axis)),
            (None, Some(t)) if t.angles.is_some() => Some((t.point, t.axis)),
            _ => None,
        }
    }

    /// Whether the wall is there at time `t`.
    #[inline]
    pub fn present(&self, t: f64) -> bool {
        t >= self.from && t < self.until
    }

    /// The rotation angle at time `t` (rad) and its rate (rad/s).
    fn angle(&self, t: f64) -> (f64, f64) {
        match (&self.rotation, &self.table) {
            (Some(r), _) => (r.omega as f64 * t, r.omega as f64),
            (None, Some(table)) if table.angles.is_some() => {
                let at = table.at(t);
                (at.angle, at.rate)
            }
            _ => (0.0, 0.0),
        }
    }

    /// The displacement d(t) and its rate.
    fn displacement(&self, t: f64) -> (DVec3, DVec3) {
        let mut d = self.velocity.as_dvec3() * t;
        let mut v = self.velocity.as_dvec3();
        if let Some(w) = self.wiggle {
            let k = std::f64::consts::TAU / w.period as f64;
            d += w.amplitude.as_dvec3() * (k * t).sin();
            v += w.amplitude.as_dvec3() * (k * (k * t).cos());
        }
        if let Some(table) = &self.table {
            let at = table.at(t);
            d += at.offset;
            v += at.velocity;
        }
        (d, v)
    }

    /// The pose at time `t`.
    pub fn pose(&self, t: f64) -> Pose {
        let (d, v) = self.displacement(t);
        let (rotation, centre, spin) = match self.turning() {
            Some((point, axis)) => {
                let (angle, rate) = self.angle(t);
                (
                    DQuat::from_axis_angle(axis.as_dvec3(), angle).as_quat(),
                    point,
                    (axis.as_dvec3() * rate).as_vec3(),
                )
            }
            None => (Quat::IDENTITY, Vec3::ZERO, Vec3::ZERO),
        };
        Pose {
            rotation,
            centre,
            offset: d.as_vec3(),
            velocity: v.as_vec3(),
            spin,
        }
    }

    /// A bound on how far any point of the surface moved between times
    /// `t0` and `t1`, for a surface within `extent` of the rotation's
    /// centre (`turns_in_place`: the rotation leaves the shape where it
    /// is). Infinite when an unbounded surface turns.
    pub fn travel(&self, t0: f64, t1: f64, extent: f32, turns_in_place: bool) -> f64 {
        let (d0, _) = self.displacement(t0);
        let (d1, _) = self.displacement(t1);
        let mut far = (d1 - d0).length();
        let mut angle = (self.angle(t1).0 - self.angle(t0).0).abs();
        if let Some(table) = &self.table {
            // A table may turn back within the span: the farthest of its
            // rows, on top of the rest of the displacement.
            let (moved, turned) = table.travel(t0, t1);
            let rest = (d1 - d0) - (table.at(t1).offset - table.at(t0).offset);
            far = rest.length() + moved;
            if table.angles.is_some() {
                angle = angle.max(turned);
            }
        }
        if !turns_in_place && angle > 0.0 {
            // An arc of the circle of radius `extent`, at most.
            far += angle.min(std::f64::consts::PI) * extent as f64;
        }
        far
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_turning_frame_is_where_its_angle_says_and_moves_as_its_velocity_field() {
        let m = Motion {
            velocity: Vec3::new(0.1, 0.0, 0.0),
            rotation: Some(Rotation {
                point: Vec3::new(1.0, 2.0, 0.0),
                axis: Vec3::Z,
                omega: 0.5,
            }),
            wiggle: Some(Wiggle {
                amplitude: Vec3::new(0.0, 0.2, 0.0),
                period: 3.0,
            }),
            ..Motion::default()
        };
        m.validate().unwrap();
        let x = Vec3::new(2.0, 2.0, 0.5);
        let (t, dt) = (7.3, 1e-3);
        let p = m.pose(t);
        // Back and forth.
        assert!((p.to_local(p.to_world(x)) - x).length() < 1e-5);
        // The world point of x moves at the velocity field's value there
        // (central difference).
        let dx = (m.pose(t + dt).to_world(x) - m.pose(t - dt).to_world(x)) / (2.0 * dt as f32);
        let v = p.velocity_at(p.to_world(x));
        assert!((dx - v).length() < 2e-3, "{dx} vs {v}");
        // The travel bound holds over the step and is not wildly loose.
        let moved = (m.pose(t + dt).to_world(x) - p.to_world(x)).length() as f64;
        let bound = m.travel(t, t + dt, (x - Vec3::new(1.0, 2.0, 0.0)).length(), false);
        assert!(
            moved <= bound * (1.0 + 1e-3) && bound < 3.0 * moved,
            "{moved} vs {bound}"
        );
    }

    #[test]
    fn bad_motion_is_named() {
        let m = Motion {
            from: 2.0,
            until: 1.0,
            ..Motion::default()
        };
        assert!(
            m.validate()
                .unwrap_err()
                .contains("from must be before until")
        );
        let m = Motion {
            wiggle: Some(Wiggle {
                amplitude: Vec3::X,
                period: 0.0,
            }),
            ..Motion::default()
        };
        assert!(m.validate().unwrap_err().contains("period"));
    }
}
