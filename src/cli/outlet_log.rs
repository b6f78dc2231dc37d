//! `run --outlet-log`: what left through each outlet at each look, as a
//! CSV (written atomically), and the summary's lines.

use std::path::Path;

use jostle::Error;
use jostle::engines::Look;
use jostle::sim::Physics;
use jostle::sim::geometry::Outlet;

/// The CSV: `step,time,outlet,removed,mass,reinserted`, a row per outlet
/// and look.
pub(super) fn write(
    path: &Path,
    looks: &[Look],
    outlets: &[Outlet],
    params: &Physics,
) -> Result<(), Error> {
    let mut text = String::from("step,time,outlet,removed,mass,reinserted\n");
    for l in looks {
        for (o, t) in outlets.iter().zip(&l.tallies) {
            text += &format!(
                "{},{},{},{},{},{}\n",
                l.step,
                params.time_of_run_step(l.step),
                o.name,
                t.count,
                t.mass,
                t.reinserted
            );
        }
    }
    jostle::io::write_atomic(path, text.as_bytes())
}

/// The summary's lines: each outlet's totals, and its discharge rate over
/// the second half of the looks (kg/s), where a flow has had time to set
/// in.
pub(super) fn print(looks: &[Look], outlets: &[Outlet], params: &Physics) {
    for (k, o) in outlets.iter().enumerate() {
        let (count, mass, back) = looks.iter().fold((0u64, 0.0, 0u64), |(c, m, b), l| {
            let t = &l.tallies[k];
            (
                c + u64::from(t.count),
                m + t.mass,
                b + u64::from(t.reinserted),
            )
        });
        let half = &looks[looks.len() / 2..];
        let rate = match (half.first(), half.last()) {
            (Some(a), Some(b)) if b.step > a.step => {
                let m: f64 = half[1..].iter().map(|l| l.tallies[k].mass).sum();
                format!(
                    ", {:.4e} kg/s over the second half",
                    m / (params.time_of_run_step(b.step) - params.time_of_run_step(a.step))
                )
            }
            _ => String::new(),
        };
        println!(
            "  outlet {:>12}: {count} spheres left ({mass:.4e} kg), {back} put back in{rate}",
            o.name
        );
    }
}
