//! How fast a live view (the window, the browser page) runs its
//! simulation: a fixed number of steps per drawn frame, or a target of
//! simulated seconds per second of wall time that the view meets as far
//! as the engine allows. At dt = 1e-4 s one step a frame shows a DEM pile
//! falling at about a thousandth of real time, which looks frozen; so a
//! `dem` view starts at a quarter of real time ([`Pace::default_for`]).

/// Most steps a frame on a GPU engine: one batch, so a frame never waits
/// for two; also the most a fixed pace may ask for.
pub const MAX_STEPS_PER_FRAME: u32 = 64;

/// Most steps a frame a speed target may take on a CPU engine, which has
/// no batches (the time budget is what holds it back).
pub const CPU_MAX_STEPS_PER_FRAME: u32 = 4096;

/// Wall time a frame may spend simulating when a speed target asks for
/// more steps than that allows (so the view stays responsive, about 25
/// frames a second at best, while the engine runs as fast as it can).
pub const STEP_BUDGET_SECONDS: f64 = 0.04;

/// A frame interval longer than this (a stall, a dragged window) counts as
/// this long, so the next frame does not try to catch up all at once.
const MAX_FRAME_SECONDS: f64 = 0.1;

/// What the view aims at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pace {
    /// This many steps every frame (1 to [`MAX_STEPS_PER_FRAME`]).
    StepsPerFrame(u32),
    /// This many simulated seconds per second of wall time (> 0).
    Speed(f64),
}

impl Pace {
    /// The start: one step a frame under `none` (the paper's animation,
    /// dt = 5 ms), a quarter of real time under `dem` (dt ~ 1e-4 s).
    pub fn default_for(dem: bool) -> Self {
        if dem {
            Pace::Speed(0.25)
        } else {
            Pace::StepsPerFrame(1)
        }
    }

    /// Checks the values a user gave.
    pub fn check(self) -> Result<Self, String> {
        match self {
            Pace::StepsPerFrame(n) if n == 0 || n > MAX_STEPS_PER_FRAME => Err(format!(
                "{n} steps per frame: give 1 to {MAX_STEPS_PER_FRAME}"
            )),
            Pace::Speed(s) if !(s.is_finite() && s > 0.0) => Err(format!(
                "speed {s}: give simulated seconds per second above 0"
            )),
            p => Ok(p),
        }
    }
}

/// The pace of one view and what it has measured: the cost of a step and
/// the simulated speed reached.
#[derive(Clone, Debug)]
pub struct Pacer {
    pub pace: Pace,
    /// The simulation's time step, s.
    dt: f64,
    /// Wall seconds a step took, smoothed (`None` before the first).
    step_seconds: Option<f64>,
    /// Simulated seconds per wall second, smoothed.
    achieved: Option<f64>,
    /// Most steps a speed target may take a frame.
    max_steps: u32,
    /// Whether a frame has stepped yet: until then a speed target takes
    /// one step, to learn what a step costs before it asks for many.
    probed: bool,
}

impl Pacer {
    pub fn new(pace: Pace, dt: f32) -> Self {
        Pacer {
            pace,
            dt: f64::from(dt),
            step_seconds: None,
            achieved: None,
            max_steps: MAX_STEPS_PER_FRAME,
            probed: false,
        }
    }

    /// Lets a speed target take up to `max` steps a frame (a CPU engine:
    /// [`CPU_MAX_STEPS_PER_FRAME`]; a GPU engine keeps one batch).
    pub fn with_max_steps(mut self, max: u32) -> Self {
        self.set_max_steps(max);
        self
    }

    /// As [`Pacer::with_max_steps`], in place (the engine may change).
    pub fn set_max_steps(&mut self, max: u32) {
        self.max_steps = max.max(1);
    }

    /// Steps for a frame that follows one `frame_seconds` long.
    pub fn steps(&self, frame_seconds: f64) -> u32 {
        match self.pace {
            Pace::StepsPerFrame(n) => n.clamp(1, MAX_STEPS_PER_FRAME),
            Pace::Speed(_) if !self.probed => 1,
            Pace::Speed(s) => {
                let frame = frame_seconds.clamp(0.0, MAX_FRAME_SECONDS);
                let mut want = (s * frame / self.dt).round();
                if let Some(c) = self.step_seconds.filter(|&c| c > 0.0) {
                    want = want.min((STEP_BUDGET_SECONDS / c).floor());
                }
                (want.max(1.0) as u32).min(self.max_steps)
            }
        }
    }

    /// What a frame did: `steps` steps in `step_seconds` of simulation
    /// (`None` when unknown, e.g. GPU steps whose time comes back later),
    /// over a frame `frame_seconds` long.
    pub fn record(&mut self, steps: u32, step_seconds: Option<f64>, frame_seconds: f64) {
        let smooth = |old: Option<f64>, new: f64| Some(old.map_or(new, |o| 0.8 * o + 0.2 * new));
        self.probed |= steps > 0;
        if let Some(t) = step_seconds.filter(|&t| t > 0.0 && steps > 0) {
            self.step_seconds = smooth(self.step_seconds, t / f64::from(steps));
        }
        if frame_seconds > 0.0 {
            let speed = f64::from(steps) * self.dt / frame_seconds;
            self.achieved = smooth(self.achieved, speed);
        }
    }

    /// Simulated seconds per wall second reached lately (0 before a frame).
    pub fn achieved(&self) -> f64 {
        self.achieved.unwrap_or(0.0)
    }

    /// One line for a panel: the speed reached and the target.
    pub fn describe(&self) -> String {
        let target = match self.pace {
            Pace::StepsPerFrame(n) => format!("{n} step{} a frame", if n == 1 { "" } else { "s" }),
            Pace::Speed(s) => format!("target {s:.3}×"),
        };
        format!("sim {:.4}× real time ({target})", self.achieved())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_speed_target_is_met_while_steps_are_cheap() {
        // The first frame takes one step, whatever the target: a million
        // spheres on the CPU must not start with hundreds of them.
        let mut p = Pacer::new(Pace::Speed(0.25), 1e-4);
        assert_eq!(p.steps(1.0), 1);
        // Then (step cost unknown, as on a GPU without timestamps), dt =
        // 1e-4 s at 60 fps: a quarter of real time is 42 steps.
        p.record(1, None, 1.0 / 60.0);
        assert_eq!(p.steps(1.0 / 60.0), 42);
        // At 12 fps it would take 208: one batch is the most a frame runs
        // on a GPU engine; a CPU engine takes them all.
        assert_eq!(p.steps(1.0 / 12.0), MAX_STEPS_PER_FRAME);
        let cpu = p.clone().with_max_steps(CPU_MAX_STEPS_PER_FRAME);
        assert_eq!(cpu.steps(1.0 / 12.0), 208);
        // A tiny target still steps.
        let mut tiny = Pacer::new(Pace::Speed(1e-6), 1e-4);
        tiny.record(1, None, 0.016);
        assert_eq!(tiny.steps(0.016), 1);
    }

    #[test]
    fn expensive_steps_are_held_to_the_frame_budget() {
        let mut p = Pacer::new(Pace::Speed(1.0), 1e-4);
        // 10 ms a step: 4 steps fit the 40 ms budget.
        p.record(10, Some(0.1), 0.12);
        assert_eq!(p.steps(0.12), 4);
        // (dt is an f32: 1e-4 to about 5e-8 relative.)
        assert!((p.achieved() / (10.0 * 1e-4 / 0.12) - 1.0).abs() < 1e-6);
        // A stall does not make the next frame catch up.
        let mut cheap = Pacer::new(Pace::Speed(0.25), 1e-4);
        cheap.record(1, Some(1e-6), 0.01);
        assert_eq!(cheap.steps(5.0), cheap.steps(MAX_FRAME_SECONDS));
    }

    #[test]
    fn fixed_steps_per_frame_ignore_the_clock() {
        let mut p = Pacer::new(Pace::StepsPerFrame(3), 5e-3);
        p.record(3, Some(1.0), 1.0);
        assert_eq!(p.steps(0.001), 3);
        assert_eq!(p.steps(10.0), 3);
        assert!((p.achieved() / 0.015 - 1.0).abs() < 1e-6);
        assert!(p.describe().contains("3 steps a frame"), "{}", p.describe());
    }

    #[test]
    fn bad_paces_are_refused_and_defaults_follow_the_response() {
        assert!(Pace::StepsPerFrame(0).check().is_err());
        assert!(Pace::StepsPerFrame(65).check().is_err());
        assert!(Pace::Speed(0.0).check().is_err());
        assert!(Pace::Speed(f64::NAN).check().is_err());
        assert_eq!(Pace::Speed(0.5).check(), Ok(Pace::Speed(0.5)));
        assert_eq!(Pace::default_for(false), Pace::StepsPerFrame(1));
        assert_eq!(Pace::default_for(true), Pace::Speed(0.25));
    }
}
