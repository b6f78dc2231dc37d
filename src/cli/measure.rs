//! `run`'s measurements beside its frames: the options of `--thermo`,
//! `--contacts-out` and `--columns` checked before the run, the time
//! series' start (its energy books turned on), and the per-sphere columns
//! of a frame (`jostle::measure`).

use jostle::Error;
use jostle::measure::Thermo;
use jostle::sim::{ParticleState, Physics};

use super::RunArgs;
use super::output::Output;

/// The steps between samples of `--contacts-out`, if it is given.
pub(super) fn check_contacts(a: &RunArgs) -> Result<Option<u32>, Error> {
    match &a.contacts_out {
        Some(_) if a.contacts_every == 0 => Err(Error::invalid(
            "--contacts-every 0: give the steps between samples of --contacts-out, at least 1",
        )),
        Some(_) => Ok(Some(a.contacts_every)),
        None => Ok(None),
    }
}

/// The column groups `--columns` asks for (`all`: every one), checked:
/// known names, dem, and an output that holds columns.
pub(super) fn check_columns(a: &RunArgs, params: &Physics) -> Result<Vec<String>, Error> {
    use jostle::measure::spheres::COLUMN_GROUPS;
    let known: Vec<&str> = COLUMN_GROUPS.iter().map(|g| g.0).collect();
    let mut groups = Vec::new();
    for c in &a.columns {
        match c.as_str() {
            "all" => groups.extend(known.iter().map(|s| s.to_string())),
            g if known.contains(&g) => groups.push(g.to_string()),
            other => {
                return Err(Error::invalid(format!(
                    "--columns {other}: the columns are {}, or all",
                    known.join(", ")
                )));
            }
        }
    }
    groups.dedup();
    if groups.is_empty() {
        return Ok(groups);
    }
    if params.response() != jostle::sim::Response::Dem {
        return Err(Error::invalid(
            "--columns sums each sphere's contact forces: run with --response dem",
        ));
    }
    let format = jostle::io::Format::for_output(&a.out.out, a.out.format)?;
    if Output::is_state_csv(&a.out, format) {
        return Err(Error::invalid(format!(
            "--columns adds columns to the frames, but {} is the state CSV, whose columns are \
             fixed: name --out .dump, .xyz, .vtp or .pvd (or give --out-format csv)",
            a.out.out.display()
        )));
    }
    Ok(groups)
}

/// The `--columns` of the frame of `state` after `step` steps (none when
/// none are asked for): each sphere's sums over its contacts, from the
/// engine's history.
pub(super) fn sphere_columns(
    engine: &mut dyn jostle::engines::AnyEngine,
    state: &ParticleState,
    (step, params): (u64, &Physics),
    groups: &[String],
) -> Result<Vec<jostle::io::Attribute>, Error> {
    if groups.is_empty() {
        return Ok(Vec::new());
    }
    let history = engine.read_history()?;
    let walls = jostle::measure::walls_at(engine, params, step);
    let records = jostle::measure::contact_list(state, &history, params, &walls);
    let sums = jostle::measure::spheres::SphereSums::of(state, &records);
    Ok(jostle::measure::spheres::columns(state, &sums, groups))
}

/// The steps between rows of the time series: `--thermo`, or 100 when only
/// `--thermo-out` is given; `None` for none.
pub(super) fn check_thermo(a: &RunArgs) -> Result<Option<u32>, Error> {
    match (a.thermo, &a.thermo_out) {
        (Some(0), _) => Err(Error::invalid(
            "--thermo 0: give the steps between rows of the time series, at least 1",
        )),
        (Some(k), _) => Ok(Some(k)),
        (None, Some(p)) => {
            drop(jostle::io::temp_beside(p)?);
            Ok(Some(100))
        }
        (None, None) => Ok(None),
    }
}

/// The time series' first row (the start, step `base`), its header
/// printed, the energy books kept where the engine can (from `books`, a
/// restart's, else from zero; the others' rows leave them empty).
pub(super) fn start_thermo(
    engine: &mut dyn jostle::engines::AnyEngine,
    params: &Physics,
    (base, books): (u64, Option<jostle::sim::contact::Ledger>),
    quiet: bool,
) -> Result<Thermo, Error> {
    if params.response() == jostle::sim::Response::Dem
        && let Err(e) = engine.meter_energy(Some(books.unwrap_or_default()))
    {
        eprintln!("jostle: note: {e}");
    }
    let mut t = Thermo::new(params);
    t.sample(engine, params, base)?;
    if !quiet {
        println!("{}", t.header());
        println!("{}", Thermo::line(&t.rows()[0]));
    }
    Ok(t)
}
