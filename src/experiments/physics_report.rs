//! The report of `jostle verify physics` (`super::physics`'s rows): the
//! CSV, the Markdown table, and the plots of the restitution sweep, the
//! oblique impacts and the slide to rolling (PNG and SVG).

use std::fmt::Write as _;

use glam::Vec3;

use super::physics::*;
use crate::Error;
use crate::sim::{Engine, SimParams, analytic};

/// The rows as CSV: test, quantity, analytic, then value and relative
/// error per engine, tolerance, pass.
pub fn physics_csv(rows: &[PhysicsRow], engines: &[String]) -> String {
    let mut s = String::from("test,quantity,analytic");
    for e in engines {
        let _ = write!(s, ",{e},{e} rel. error");
    }
    s.push_str(",tolerance,pass\n");
    for r in rows {
        let _ = write!(s, "\"{}\",\"{}\",{:.6e}", r.test, r.quantity, r.analytic);
        for e in engines {
            match r.values.iter().find(|(n, _)| n == e) {
                Some((_, v)) => {
                    let _ = write!(s, ",{v:.6e},{:.3e}", r.error(*v));
                }
                None => s.push_str(",,"),
            }
        }
        let _ = writeln!(
            s,
            ",{},{}",
            r.tolerance,
            if r.passes() { "pass" } else { "FAIL" }
        );
    }
    s
}

/// The rows as a Markdown table per test, then the heaps.
pub fn physics_markdown(
    rows: &[PhysicsRow],
    naive: &[PhysicsRow],
    heaps: &[super::heap::Heap],
    engines: &[String],
    meta: &str,
) -> String {
    let mut s = String::from("# jostle physics verification\n\n");
    let _ = writeln!(s, "{meta}\n");
    let table = |s: &mut String, rows: &[PhysicsRow], held: bool| {
        let mut last = "";
        for r in rows {
            if r.test != last {
                let _ = write!(s, "\n## {}\n\n| quantity | analytic |", r.test);
                for e in engines {
                    let _ = write!(s, " {e} | error |");
                }
                s.push_str(if held {
                    " tolerance | |\n|---|---|"
                } else {
                    "\n|---|---|"
                });
                for _ in engines {
                    s.push_str("---|---|");
                }
                s.push_str(if held { "---|---|\n" } else { "\n" });
                last = &r.test;
            }
            let _ = write!(s, "| {} | {:.4e} |", r.quantity, r.analytic);
            for e in engines {
                match r.values.iter().find(|(n, _)| n == e) {
                    Some((_, v)) => {
                        let _ = write!(s, " {v:.4e} | {:.2} % |", 100.0 * r.error(*v));
                    }
                    None => s.push_str(" – | – |"),
                }
            }
            if held {
                let _ = writeln!(
                    s,
                    " {} % | {} |",
                    100.0 * r.tolerance,
                    if r.passes() { "pass" } else { "**FAIL**" }
                );
            } else {
                s.push('\n');
            }
        }
    };
    table(&mut s, rows, true);
    s.push_str(
        "\n# For comparison (not held to a tolerance)\n\nThe linear-theory mapping, which \
         DEM-Engine and LAMMPS' `coeff_restitution` apply to Hertz contacts too, on the same \
         sweep:\n",
    );
    table(&mut s, naive, false);
    s.push_str(
        "\n![output against input restitution](restitution.png)\n\n\
         ![tangential restitution](oblique-tangential.png)\n![spin](oblique-spin.png)\n\
         ![rebound angle](oblique-rebound.png)\n\n![sliding to rolling](slide-to-roll.png)\n",
    );
    if !heaps.is_empty() {
        s.push_str(
            "\n# Bulk: a poured heap\n\nSpheres r = 5 cm poured onto the ground (see \
             `src/experiments/heap.rs`); angle of repose fitted on the flank. Reference range \
             for μ = 0.5 with rolling resistance: 20°–40° (Zhou et al., Phys. Rev. E 64, 021301, \
             2001).\n\n| model | engine | spheres | angle | angle later | height (m) | base \
             radius (m) |\n|---|---|---|---|---|---|---|\n",
        );
        for h in heaps {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.1}° | {:.1}° (+{} s) | {:.3} | {:.3} |",
                h.model, h.engine, h.spheres, h.angle, h.angle_later, h.extra_s, h.height, h.radius
            );
        }
    }
    s
}

/// The report's plots, PNG and SVG in `dir`: output against input
/// restitution (both mappings, every engine), and the oblique impacts'
/// three quantities against the incidence angle beside their closed forms.
pub fn plot_report(
    rows: &[PhysicsRow],
    naive: &[PhysicsRow],
    engines: &[String],
    dir: &std::path::Path,
) -> Result<(), Error> {
    use super::report::{Axes, Series, plot};
    use plotters::style::RGBColor;
    let palette = super::report::PALETTE;
    let per_engine = |rows: &[&PhysicsRow], x: &dyn Fn(&PhysicsRow) -> f64, label: &str| {
        engines
            .iter()
            .enumerate()
            .map(|(k, e)| -> Series {
                let pts = rows
                    .iter()
                    .filter_map(|r| Some((x(r), r.values.iter().find(|(n, _)| n == e)?.1)))
                    .collect();
                (
                    format!("{e}, {label}"),
                    pts,
                    palette[k % palette.len()],
                    true,
                )
            })
            .collect::<Vec<_>>()
    };
    let sweep: Vec<&PhysicsRow> = rows
        .iter()
        .filter(|r| r.test.starts_with("restitution sweep"))
        .collect();
    let naive: Vec<&PhysicsRow> = naive.iter().collect();
    let mut series = vec![(
        "output = input".to_string(),
        vec![(0.0, 0.0), (1.0, 1.0)],
        RGBColor(0, 0, 0),
        false,
    )];
    series.extend(per_engine(&sweep, &|r| r.analytic, "jostle's mapping"));
    let mut linear = per_engine(&naive, &|r| r.analytic, "linear-theory mapping");
    for s in &mut linear {
        s.2 = RGBColor(s.2.0 / 2 + 100, s.2.1 / 2 + 100, s.2.2 / 2 + 100);
    }
    series.extend(linear);
    plot(
        &dir.join("restitution"),
        "Restitution, Hertz (Chung & Ooi test 3): output against input",
        Axes {
            x_label: "input e",
            y_label: "output e",
            log: false,
        },
        &series,
    )?;
    let angle = |r: &PhysicsRow| -> f64 {
        r.test
            .split("θ = ")
            .nth(1)
            .and_then(|t| t.trim_end_matches('°').parse().ok())
            .unwrap_or(f64::NAN)
    };
    for (stem, quantity, title) in [
        (
            "oblique-tangential",
            "tangential restitution",
            "Tangential restitution vt'/vt",
        ),
        ("oblique-spin", "spin", "Spin after impact ω·R/vn"),
        (
            "oblique-rebound",
            "rebound",
            "Rebound tan θ' (contact point)",
        ),
    ] {
        let pick: Vec<&PhysicsRow> = rows
            .iter()
            .filter(|r| r.test.starts_with("oblique") && r.quantity.starts_with(quantity))
            .collect();
        let mut series: Vec<Series> = vec![(
            "gross sliding, closed form".into(),
            pick.iter().map(|r| (angle(r), r.analytic)).collect(),
            RGBColor(0, 0, 0),
            false,
        )];
        series.extend(per_engine(&pick, &angle, "measured"));
        plot(
            &dir.join(stem),
            &format!("Oblique impact (Chung & Ooi test 4, Al2O3): {title}"),
            Axes {
                x_label: "incidence angle from the normal (°)",
                y_label: title,
                log: false,
            },
            &series,
        )?;
    }
    Ok(())
}

/// A ball launched along the ground at 1 m/s without spin (the
/// sliding → rolling case, on cpu-seq): its speed and the speed of its
/// surface, ω·R, against time beside the closed forms, written to
/// `dir/slide-to-roll.png` and `.svg`.
pub fn plot_slide_to_roll(dir: &std::path::Path) -> Result<(), Error> {
    use super::report::{Axes, Series, plot};
    use plotters::style::RGBColor;
    let (r, v0, mu, g) = (0.1f32, 1.0f32, 0.5f32, 9.81f32);
    let p = SimParams {
        response: 1,
        tangential_model: crate::sim::TangentialModel::History.code(),
        friction: mu,
        dt: 1e-4,
        ..Default::default()
    };
    let rest = p.mass_of(r) * g / p.stiffness;
    let start = spheres(
        &p,
        &[(Vec3::new(0.0, r - rest, 0.0), r, Vec3::X * v0, Vec3::ZERO)],
    );
    let mut e = crate::cpu::CpuSeqEngine::new(p, start)?;
    let (mut v, mut w) = (vec![], vec![]);
    for k in 0..=100 {
        let s = e.state();
        let t = f64::from(k) * 10.0 * f64::from(p.dt);
        v.push((t, f64::from(s.velocities[0].x)));
        w.push((t, f64::from(-s.omegas[0].z * r)));
        e.run(10)?;
    }
    let (v_end, t_end) = analytic::slide_to_roll(f64::from(v0), 0.0, f64::from(mu), f64::from(g));
    let mg = f64::from(mu * g);
    let closed = |f: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
        (0..=100)
            .map(|k| f64::from(k) * 1e-3)
            .map(|t| (t, f(t)))
            .collect()
    };
    let series: Vec<Series> = vec![
        ("speed v (cpu-seq)".into(), v, RGBColor(31, 119, 180), true),
        (
            "surface speed ω·R (cpu-seq)".into(),
            w,
            RGBColor(214, 39, 40),
            true,
        ),
        (
            "v = v0 − μgt, then 5/7·v0".into(),
            closed(&|t| {
                if t < t_end {
                    f64::from(v0) - mg * t
                } else {
                    v_end
                }
            }),
            RGBColor(31, 119, 180),
            false,
        ),
        (
            "ω·R = 5/2·μgt, then 5/7·v0".into(),
            closed(&|t| if t < t_end { 2.5 * mg * t } else { v_end }),
            RGBColor(214, 39, 40),
            false,
        ),
    ];
    plot(
        &dir.join("slide-to-roll"),
        "A ball launched sliding along the ground rolls on at 5/7 of its speed",
        Axes {
            x_label: "time (s)",
            y_label: "m/s",
            log: false,
        },
        &series,
    )
}
