//! Servo walls: a plane that moves along its normal to hold the force the
//! spheres put on it at a target (confined compression, shear cells). Its
//! speed towards the spheres is v = gain·(F_target − F), capped at
//! `max_speed` either way, from the force of the step before; by default
//! gain = max_speed / F_target, so it comes at full speed onto nothing and
//! stops where the force is the target. It moves on top of any motion the
//! wall has. Each engine keeps where its servo walls have got to
//! ([`Servos`]), since that depends on the run, not only on the time.

use glam::Vec3;

use super::{Placed, Shape, WallLoad, Walls};

/// What a servo wall holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Servo {
    /// The target force along the wall's normal, N (> 0: the spheres push
    /// on it).
    pub force: f64,
    /// The fastest it moves, m/s.
    pub max_speed: f32,
    /// Speed per newton of error, m/(s·N).
    pub gain: f64,
}

impl Servo {
    /// Checks the numbers, for a wall of shape `shape`.
    pub fn validate(&self, shape: &Shape) -> Result<(), String> {
        if !matches!(shape, Shape::Plane { .. }) {
            return Err(format!(
                "servo moves a plane along its normal: a {} cannot be one",
                shape.kind()
            ));
        }
        if !(self.force > 0.0 && self.force.is_finite()) {
            return Err(format!(
                "servo: the target force must be > 0 and finite, not {}",
                self.force
            ));
        }
        if !(self.max_speed > 0.0 && self.max_speed.is_finite()) {
            return Err(format!(
                "servo: max_speed must be > 0 and finite, not {}",
                self.max_speed
            ));
        }
        if !(self.gain > 0.0 && self.gain.is_finite()) {
            return Err(format!(
                "servo: gain must be > 0 and finite, not {}",
                self.gain
            ));
        }
        Ok(())
    }
}

/// How far each wall's servo has moved it along its normal (m) and how
/// fast it moves now (m/s); zero for walls without one.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Servos {
    pub shift: Vec<f64>,
    pub speed: Vec<f64>,
}

impl Servos {
    /// Every servo of `walls` where it starts.
    pub fn new(walls: &Walls) -> Self {
        Servos {
            shift: vec![0.0; walls.len()],
            speed: vec![0.0; walls.len()],
        }
    }

    /// `placed` (the walls at a time) moved by their servos.
    pub fn apply(&self, placed: &mut [Placed<'_>]) {
        for (w, p) in placed.iter_mut().enumerate() {
            if p.wall.servo.is_some() {
                let n = p.pose.rotation * normal_of(&p.wall.shape);
                p.pose.offset += n * self.shift[w] as f32;
                p.pose.velocity += n * self.speed[w] as f32;
            }
        }
    }

    /// After a step of `dt` whose loads were `loads`: each servo's speed
    /// from its wall's force, and its shift on by a step at it. `placed`:
    /// the walls as they were in that step (their normals).
    pub fn update(&mut self, placed: &[Placed<'_>], loads: &[WallLoad], dt: f64) {
        for ((w, p), load) in placed.iter().enumerate().zip(loads) {
            let Some(s) = p.wall.servo else { continue };
            let n = (p.pose.rotation * normal_of(&p.wall.shape)).as_dvec3();
            // The spheres push the wall against its normal.
            let pushed = -load.force.dot(n);
            let cap = f64::from(s.max_speed);
            let v = (s.gain * (s.force - pushed)).clamp(-cap, cap);
            self.speed[w] = v;
            self.shift[w] += v * dt;
        }
    }

    /// The most any servo moved its wall between `before` and now.
    pub fn moved_since(&self, before: &[f64]) -> f64 {
        self.shift
            .iter()
            .zip(before)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }
}

/// A plane's normal in its own frame.
fn normal_of(shape: &Shape) -> Vec3 {
    match *shape {
        Shape::Plane { normal, .. } => normal,
        _ => Vec3::ZERO,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::geometry::{Motion, Side, Wall};

    #[test]
    fn a_servo_closes_on_nothing_at_full_speed_and_stops_at_its_target() {
        let lid = Wall {
            name: "lid".into(),
            shape: Shape::Plane {
                point: Vec3::ZERO,
                normal: -Vec3::Y,
            },
            side: Side::In,
            motion: Motion::default(),
            material: None,
            torque_about: Vec3::ZERO,
            body: 1,
            servo: Some(Servo {
                force: 10.0,
                max_speed: 0.5,
                gain: 0.05,
            }),
        };
        let walls = Walls { list: vec![lid] };
        let mut s = Servos::new(&walls);
        let placed = walls.at(0.0);
        s.update(&placed, &[WallLoad::default()], 0.01);
        assert_eq!((s.speed[0], s.shift[0]), (0.5, 0.005));
        let mut moved = walls.at(0.0);
        s.apply(&mut moved);
        assert!((moved[0].pose.offset - Vec3::new(0.0, -0.005, 0.0)).length() < 1e-7);
        assert!((moved[0].pose.velocity - Vec3::new(0.0, -0.5, 0.0)).length() < 1e-7);
        // The spheres push up on it (force +y on the wall) with 12 N: it
        // backs off at 0.05 × 2 m/s.
        let load = WallLoad {
            force: glam::DVec3::new(0.0, 12.0, 0.0),
            ..WallLoad::default()
        };
        s.update(&placed, &[load], 0.01);
        assert!((s.speed[0] + 0.1).abs() < 1e-12);
        assert!((s.moved_since(&[0.0]) - 0.004).abs() < 1e-12);
        let plane_only = Servo {
            force: 1.0,
            max_speed: 1.0,
            gain: 1.0,
        };
        let ball = Shape::Sphere {
            centre: Vec3::ZERO,
            radius: 1.0,
        };
        assert!(
            plane_only
                .validate(&ball)
                .unwrap_err()
                .contains("a sphere cannot")
        );
    }
}
