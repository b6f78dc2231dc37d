//! The time series of a run (`run --thermo K`, Python's `Simulation.thermo`):
//! every K steps one [`ThermoRow`] — the energies (kinetic, rotational,
//! gravitational, elastic by spring), the energy books (dissipated by
//! mechanism, the walls' work, what spheres added or removed brought:
//! [`crate::sim::contact::Ledger`]), their balance, the contacts, the
//! momentum and the force on each wall — printed as LAMMPS prints its
//! `thermo` lines and written as CSV.
//!
//! The gravitational energy is −Σ m·g·x with x unwrapped along the periodic
//! axes: each sphere's move since the last row is taken as the shortest
//! across the period, so a sphere must move less than half a period
//! between rows (checked from the fastest sphere; a smaller K otherwise).

use std::io::Write;
use std::path::Path;

use glam::{DVec3, Vec4Swizzles};

use super::census::census;
use crate::Error;
use crate::sim::contact::Ledger;
use crate::sim::contact::energy::Stored;
use crate::sim::{Engine, ParticleState, Physics};

/// One row of the time series.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermoRow {
    /// The step of the whole run, and its time, s.
    pub step: u64,
    pub time: f64,
    /// Spheres.
    pub n: usize,
    /// Σ ½·m·|v|², J.
    pub kinetic: f64,
    /// Σ ½·I·|ω|², I = 2/5·m·r², J.
    pub rotational: f64,
    /// −Σ m·g·x, x unwrapped along the periodic axes, J.
    pub potential: f64,
    /// The elastic energy the contacts hold, by spring, J.
    pub elastic: Stored,
    /// The energy books since the run began; `None` where the engine keeps
    /// none.
    pub ledger: Option<Ledger>,
    /// Sphere–sphere contacts (each once) and contacts with the ground and
    /// the walls.
    pub contacts: u64,
    pub wall_contacts: u64,
    /// The largest overlap over the smaller radius.
    pub max_overlap: f32,
    /// Σ m·v, kg·m/s.
    pub momentum: DVec3,
    /// The force the spheres put on each wall of any shape in the last
    /// step, N.
    pub wall_forces: Vec<DVec3>,
}

impl ThermoRow {
    /// Mean coordination number: 2 × sphere–sphere contacts / N.
    pub fn coordination(&self) -> f64 {
        2.0 * self.contacts as f64 / (self.n.max(1) as f64)
    }

    /// The energy the spheres and their contacts hold, J: kinetic,
    /// rotational, potential, elastic.
    pub fn held(&self) -> f64 {
        self.kinetic + self.rotational + self.potential + self.elastic.total()
    }

    /// The balance: what is held, plus what was dissipated, less what the
    /// walls, the spheres added or removed and the Mindlin springs'
    /// stiffening brought in; constant up to the integrator's error where
    /// the books are kept.
    pub fn balance(&self) -> Option<f64> {
        self.ledger
            .map(|l| self.held() + l.dissipated() - l.walls - l.exchanged - l.stiffening)
    }
}

/// The rows of a run so far, and what unwraps the positions between rows.
#[derive(Clone, Debug, Default)]
pub struct Thermo {
    rows: Vec<ThermoRow>,
    /// Each sphere's position at the last row and what unwrapping adds to
    /// it along the periodic axes.
    last: Vec<DVec3>,
    offset: Vec<DVec3>,
    last_step: u64,
    /// The walls' names, for the CSV header.
    walls: Vec<String>,
}

impl Thermo {
    /// An empty series for a run with `physics`' walls.
    pub fn new(physics: &Physics) -> Self {
        Thermo {
            walls: physics.walls.list.iter().map(|w| w.name.clone()).collect(),
            ..Default::default()
        }
    }

    /// The rows so far.
    pub fn rows(&self) -> &[ThermoRow] {
        &self.rows
    }

    /// Takes the row of step `step` of the whole run from `engine` (its
    /// state and history read back, its books and wall loads).
    pub fn sample(
        &mut self,
        engine: &mut dyn Engine,
        physics: &Physics,
        step: u64,
    ) -> Result<&ThermoRow, Error> {
        let (state, history, walls) = super::read_back(engine, physics, step)?;
        let time = physics.time_of_run_step(step);
        let count = census(&state, &history, physics, &walls);
        let potential = self.potential(&state, physics, step)?;
        let (mut kinetic, mut rotational, mut momentum) = (0.0, 0.0, DVec3::ZERO);
        for ((x, v), w) in state
            .positions
            .iter()
            .zip(&state.velocities)
            .zip(&state.omegas)
        {
            let (m, r) = (f64::from(v.w), f64::from(x.w));
            let vel = v.xyz().as_dvec3();
            kinetic += 0.5 * m * vel.length_squared();
            rotational += 0.2 * m * r * r * w.xyz().as_dvec3().length_squared();
            momentum += m * vel;
        }
        self.rows.push(ThermoRow {
            step,
            time,
            n: state.len(),
            kinetic,
            rotational,
            potential,
            elastic: count.stored,
            ledger: engine.ledger(),
            contacts: count.pairs,
            wall_contacts: count.walls,
            max_overlap: count.max_overlap,
            momentum,
            wall_forces: engine.wall_loads().iter().map(|l| l.force).collect(),
        });
        Ok(self.rows.last().expect("a row was just pushed"))
    }

    /// −Σ m·g·x with x unwrapped along the periodic axes that gravity has
    /// a component along.
    fn potential(
        &mut self,
        state: &ParticleState,
        physics: &Physics,
        step: u64,
    ) -> Result<f64, Error> {
        let p = &physics.params;
        let g = p.gravity().as_dvec3();
        let periods: Vec<(usize, f64)> = [0, 2]
            .into_iter()
            .filter_map(|a| p.period_of(a).map(|l| (a, f64::from(l))))
            .filter(|&(a, _)| g[a] != 0.0)
            .collect();
        let n = state.len();
        if !periods.is_empty() {
            if n < self.last.len() {
                return Err(Error::invalid(
                    "--thermo: spheres left the run (an outlet) while gravity has a part along a \
                     periodic axis: their potential energy cannot be followed across the period yet",
                ));
            }
            let since = (step - self.last_step) as f64 * f64::from(p.dt);
            let fastest = state
                .velocities
                .iter()
                .map(|v| v.xyz().length())
                .fold(0.0f32, f32::max);
            for &(axis, l) in &periods {
                let reach = f64::from(fastest) * since;
                if !self.last.is_empty() && reach >= 0.5 * l {
                    return Err(Error::invalid(format!(
                        "--thermo: the fastest sphere ({fastest:.3e} m/s) can cross half the \
                         period along {} ({:.3e} m) between two rows, so its potential energy \
                         cannot be followed: take a smaller --thermo",
                        ["x", "y", "z"][axis],
                        0.5 * l
                    )));
                }
            }
        }
        let mut potential = 0.0;
        for (i, (x, v)) in state.positions.iter().zip(&state.velocities).enumerate() {
            let x = x.xyz().as_dvec3();
            if i < self.last.len() {
                for &(axis, l) in &periods {
                    let d = x[axis] - self.last[i][axis];
                    self.offset[i][axis] -= l * (d / l).round();
                }
                self.last[i] = x;
            } else {
                self.last.push(x);
                self.offset.push(DVec3::ZERO);
            }
            potential -= f64::from(v.w) * g.dot(x + self.offset[i]);
        }
        self.last.truncate(n);
        self.offset.truncate(n);
        self.last_step = step;
        Ok(potential)
    }

    /// The terminal's header line, LAMMPS-like.
    pub fn header(&self) -> String {
        format!(
            "{:>10} {:>12} {:>9} {:>12} {:>12} {:>12} {:>12} {:>12} {:>12} {:>9} {:>6} {:>10}",
            "Step",
            "Time",
            "N",
            "KinEng",
            "RotEng",
            "PotEng",
            "Elastic",
            "Dissip",
            "Balance",
            "Contacts",
            "Z",
            "MaxOvlp"
        )
    }

    /// A row as a terminal line under [`Thermo::header`].
    pub fn line(row: &ThermoRow) -> String {
        // Six significant digits; an exact zero as LAMMPS prints it, `0`.
        let num = |v: f64| {
            if v == 0.0 {
                format!("{:>12}", 0)
            } else {
                format!("{v:>12.5e}")
            }
        };
        let opt = |v: Option<f64>| v.map_or_else(|| format!("{:>12}", "-"), num);
        let overlap = match row.max_overlap {
            0.0 => format!("{:>10}", 0),
            v => format!("{v:>10.3e}"),
        };
        format!(
            "{:>10} {} {:>9} {} {} {} {} {} {} {:>9} {:>6.3} {overlap}",
            row.step,
            num(row.time),
            row.n,
            num(row.kinetic),
            num(row.rotational),
            num(row.potential),
            num(row.elastic.total()),
            opt(row.ledger.map(|l| l.dissipated())),
            opt(row.balance()),
            row.contacts,
            row.coordination(),
        )
    }

    /// The CSV's column names (one force per wall, named after it).
    pub fn columns(&self) -> Vec<String> {
        let mut c: Vec<String> = [
            "step",
            "time",
            "n",
            "kinetic",
            "rotational",
            "potential",
            "elastic_normal",
            "elastic_tangential",
            "elastic_rolling",
            "elastic_twisting",
            "dissipated_normal",
            "dissipated_tangential",
            "dissipated_friction",
            "dissipated_rolling",
            "dissipated_twisting",
            "wall_work",
            "stiffening",
            "exchanged",
            "balance",
            "contacts",
            "wall_contacts",
            "coordination",
            "max_overlap",
            "px",
            "py",
            "pz",
        ]
        .map(String::from)
        .to_vec();
        for w in &self.walls {
            for axis in ["fx", "fy", "fz"] {
                c.push(format!("{w}_{axis}"));
            }
        }
        c
    }

    /// Every row as numbers in [`Thermo::columns`]' order (NaN where the
    /// engine keeps no books).
    pub fn values(row: &ThermoRow) -> Vec<f64> {
        let l = row.ledger;
        let books = |f: fn(&Ledger) -> f64| l.as_ref().map_or(f64::NAN, f);
        let mut v = vec![
            row.step as f64,
            row.time,
            row.n as f64,
            row.kinetic,
            row.rotational,
            row.potential,
            row.elastic.normal,
            row.elastic.tangential,
            row.elastic.rolling,
            row.elastic.twisting,
            books(|l| l.normal),
            books(|l| l.tangential),
            books(|l| l.friction),
            books(|l| l.rolling),
            books(|l| l.twisting),
            books(|l| l.walls),
            books(|l| l.stiffening),
            books(|l| l.exchanged),
            row.balance().unwrap_or(f64::NAN),
            row.contacts as f64,
            row.wall_contacts as f64,
            row.coordination(),
            f64::from(row.max_overlap),
            row.momentum.x,
            row.momentum.y,
            row.momentum.z,
        ];
        for f in &row.wall_forces {
            v.extend([f.x, f.y, f.z]);
        }
        v
    }

    /// Writes every row to `path` as CSV, atomically (empty fields where
    /// the engine keeps no books).
    pub fn write_csv(&self, path: &Path) -> Result<(), Error> {
        let temp = crate::io::temp_beside(path)?;
        let mut w = std::io::BufWriter::new(temp.as_file());
        let io = |e| crate::io::text::io_error(path, e);
        let names: Vec<String> = self
            .columns()
            .iter()
            .map(|c| crate::io::text::csv_field(c))
            .collect();
        writeln!(w, "{}", names.join(",")).map_err(io)?;
        for row in &self.rows {
            let fields: Vec<String> = Self::values(row)
                .iter()
                .enumerate()
                .map(|(k, v)| match k {
                    _ if v.is_nan() => String::new(),
                    0 | 2 | 19 | 20 => format!("{v}"),
                    _ => format!("{v:.9e}"),
                })
                .collect();
            writeln!(w, "{}", fields.join(",")).map_err(io)?;
        }
        w.flush().map_err(io)?;
        drop(w);
        crate::io::persist(temp, path)
    }
}
