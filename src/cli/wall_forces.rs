//! `run --wall-forces FILE.csv`: the force and torque on each wall of the
//! case's `[[walls]]` every `--wall-forces-every` steps, as one CSV row per
//! wall and sample (written atomically at the end of the run, and when it
//! is interrupted), and the last step's in the run summary.

use std::io::Write;
use std::path::Path;

use jostle::Error;
use jostle::sim::geometry::{WallLoad, Walls};

/// The samples taken so far.
pub(super) struct WallForces {
    names: Vec<String>,
    about: Vec<[f32; 3]>,
    /// (step, time in s, one load per wall).
    rows: Vec<(u64, f64, Vec<WallLoad>)>,
}

impl WallForces {
    pub(super) fn new(walls: &Walls) -> Self {
        WallForces {
            names: walls.list.iter().map(|w| w.name.clone()).collect(),
            about: walls.list.iter().map(|w| w.torque_about.into()).collect(),
            rows: Vec::new(),
        }
    }

    /// Records the loads of the step numbered `step` (of the whole run),
    /// at time `time`.
    pub(super) fn sample(&mut self, step: u64, time: f64, loads: Vec<WallLoad>) {
        self.rows.push((step, time, loads));
    }

    /// Writes every sample to `path`, atomically: `step,time,wall,fx,fy,
    /// fz,tx,ty,tz,about_x,about_y,about_z,contacts` (N, N·m, m).
    pub(super) fn write(&self, path: &Path) -> Result<(), Error> {
        let temp = jostle::io::temp_beside(path)?;
        let mut w = std::io::BufWriter::new(temp.as_file());
        let io = |e| jostle::io::text::io_error(path, e);
        writeln!(
            w,
            "step,time,wall,fx,fy,fz,tx,ty,tz,about_x,about_y,about_z,contacts"
        )
        .map_err(io)?;
        for (step, time, loads) in &self.rows {
            for ((name, about), l) in self.names.iter().zip(&self.about).zip(loads) {
                let (f, t) = (l.force, l.torque);
                writeln!(
                    w,
                    "{step},{time:.6e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{},{},{},{}",
                    jostle::io::text::csv_field(name),
                    f.x,
                    f.y,
                    f.z,
                    t.x,
                    t.y,
                    t.z,
                    about[0],
                    about[1],
                    about[2],
                    l.contacts
                )
                .map_err(io)?;
            }
        }
        w.flush().map_err(io)?;
        drop(w);
        jostle::io::persist(temp, path)
    }

    /// The summary's lines: each wall's force and torque in the last step.
    pub(super) fn print_last(&self, loads: &[WallLoad]) {
        for ((name, about), l) in self.names.iter().zip(&self.about).zip(loads) {
            let (f, t) = (l.force, l.torque);
            println!(
                "  wall         {name}: force ({:.4e}, {:.4e}, {:.4e}) N, torque ({:.4e}, \
                 {:.4e}, {:.4e}) N·m about ({}, {}, {}), {} contacts (last step)",
                f.x, f.y, f.z, t.x, t.y, t.z, about[0], about[1], about[2], l.contacts
            );
        }
    }
}
