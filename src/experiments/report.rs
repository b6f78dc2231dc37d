//! Turning `bench paper` rows into a CSV, a Markdown report shaped like the
//! paper's Table 1, and plots like its Figure 5 (PNG and SVG).

use std::fmt::Write as _;
use std::path::Path;

use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;
use serde::Serialize;

use super::paper::{Millis, PaperRow};
use super::reference::{PAPER, paper_at};
use crate::Error;

/// What every row is recorded with.
#[derive(Clone, Debug, Serialize)]
pub struct Meta {
    pub adapter: String,
    pub backend: String,
    pub device_type: String,
    /// True on a software adapter: the GPU figures are CPU figures.
    pub cpu_figures: bool,
    pub cpu: String,
    pub date: String,
    pub commit: String,
}

impl Meta {
    /// The machine, `gpu`'s adapter (or "no GPU used"), the date and the
    /// commit of a benchmark run.
    pub fn of(gpu: Option<&crate::gpu::GpuContext>) -> Self {
        use crate::gpu::GpuContext;
        Meta {
            adapter: gpu.map_or("no GPU used".into(), |g| g.info.name.clone()),
            backend: gpu.map_or("none".into(), |g| format!("{:?}", g.info.backend)),
            device_type: gpu.map_or("none".into(), |g| format!("{:?}", g.info.device_type)),
            cpu_figures: gpu.is_none_or(GpuContext::is_software),
            cpu: Meta::cpu_model(),
            date: jiff::Timestamp::now().to_string(),
            commit: super::current_commit(),
        }
    }

    /// The CPU model from /proc/cpuinfo, or "unknown".
    pub fn cpu_model() -> String {
        std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("model name"))
                    .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
            })
            .unwrap_or_else(|| "unknown".into())
    }
}

/// The CSV header line.
pub fn csv_header() -> String {
    [
        "experiment",
        "scene",
        "n",
        "engine",
        "workgroup_size",
        "groups",
        "integrate_median_ms",
        "integrate_min_ms",
        "integrate_max_ms",
        "detect_median_ms",
        "detect_min_ms",
        "detect_max_ms",
        "step_wall_median_ms",
        "step_wall_min_ms",
        "step_wall_max_ms",
        "colliding_min",
        "colliding_max",
        "frame_median_ms",
        "frame_min_ms",
        "frame_max_ms",
        "fps",
        "status",
        "adapter",
        "backend",
        "device_type",
        "cpu_figures",
        "cpu",
        "date",
        "commit",
    ]
    .join(",")
}

fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

/// One row as a CSV line (empty fields where a measure does not apply).
pub fn csv_line(r: &PaperRow, m: &Meta) -> String {
    let opt = |x: Option<u32>| x.map(|v| v.to_string()).unwrap_or_default();
    let ms = |x: Option<Millis>| match x {
        Some(m) => format!("{:.5},{:.5},{:.5}", m.median, m.min, m.max),
        None => ",,".into(),
    };
    [
        r.experiment.to_string(),
        r.scene.to_string(),
        r.n.to_string(),
        r.engine.to_string(),
        opt(r.workgroup_size),
        opt(r.groups),
        ms(r.integrate_ms),
        ms(r.detect_ms),
        ms(r.step_wall_ms),
        opt(r.colliding_min),
        opt(r.colliding_max),
        ms(r.frame_ms),
        r.fps.map(|f| format!("{f:.2}")).unwrap_or_default(),
        quote(&r.status),
        quote(&m.adapter),
        m.backend.clone(),
        m.device_type.clone(),
        m.cpu_figures.to_string(),
        quote(&m.cpu),
        m.date.clone(),
        m.commit.clone(),
    ]
    .join(",")
}

fn find<'a>(
    rows: &'a [PaperRow],
    experiment: &str,
    scene: &str,
    n: u32,
    engine: &str,
) -> Option<&'a PaperRow> {
    rows.iter().find(|r| {
        r.experiment == experiment
            && r.scene == scene
            && r.n == n
            && r.engine == engine
            && r.status == "ok"
    })
}

fn cell(x: Option<f64>) -> String {
    match x {
        Some(v) if v == v.round() && v.abs() < 1e6 && v != 0.0 && v >= 1.0 => format!("{v:.0}"),
        Some(0.0) => "0".into(),
        Some(v) if v >= 100.0 => format!("{v:.0}"),
        Some(v) if v >= 1.0 => format!("{v:.1}"),
        Some(v) => format!("{v:.3}"),
        None => "—".into(),
    }
}

fn range(r: Option<&PaperRow>) -> String {
    match r.and_then(|r| r.colliding_min.zip(r.colliding_max)) {
        Some((a, b)) if a == b => a.to_string(),
        Some((a, b)) => format!("{a}–{b}"),
        None => "—".into(),
    }
}

/// The Markdown report.
pub fn markdown_report(rows: &[PaperRow], m: &Meta, scenes: &[&str]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# jostle bench paper\n");
    let _ = writeln!(
        s,
        "- adapter: {} ({}, {})",
        m.adapter, m.backend, m.device_type
    );
    let _ = writeln!(s, "- CPU: {}", m.cpu);
    let _ = writeln!(s, "- date: {}, commit {}", m.date, m.commit);
    if m.cpu_figures {
        let _ = writeln!(
            s,
            "\n**These are CPU figures.** The adapter is a software rasterizer: `gpu-brute` ran on the CPU, so \
             its times say nothing about a GPU."
        );
    }
    let _ = writeln!(
        s,
        "\nTimes are per step: median (min–max over the timed steps). `gpu-brute` stage times are GPU \
         timestamps where the adapter has them; *wall* is a whole step by wall clock, submission and wait \
         included. The paper's figures (GTX 590) stand beside ours; its parallel times are bounded by the \
         60 Hz frame (16 ms), not kernel times."
    );
    for scene in scenes {
        let _ = writeln!(
            s,
            "\n## Sphere–sphere detection, `{scene}` scene (Table 1)\n"
        );
        let _ = writeln!(
            s,
            "| N | paper seq ms | cpu-seq ms | paper par ms | gpu-brute ms | gpu-brute wall ms | speed-up cpu-seq / gpu-brute | colliding paper seq / par | colliding cpu-seq | colliding gpu-brute |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
        let mut ns: Vec<u32> = rows
            .iter()
            .filter(|r| r.experiment == "simulate" && r.scene == *scene)
            .map(|r| r.n)
            .collect();
        ns.dedup();
        for &n in &ns {
            let cpu = find(rows, "simulate", scene, n, "cpu-seq");
            let gpu = find(rows, "simulate", scene, n, "gpu-brute");
            let p = paper_at(n);
            let speedup = cpu
                .zip(gpu)
                .and_then(|(c, g)| Some(c.detect_ms?.median / g.detect_ms?.median));
            let _ = writeln!(
                s,
                "| {n} | {} | {} | {} | {} | {} | {} | {} / {} | {} | {} |",
                cell(p.and_then(|p| p.detect_seq_ms)),
                cell(cpu.and_then(|r| r.detect_ms).map(|m| m.median)),
                cell(p.and_then(|p| p.detect_par_ms)),
                cell(gpu.and_then(|r| r.detect_ms).map(|m| m.median)),
                cell(gpu.and_then(|r| r.step_wall_ms).map(|m| m.median)),
                speedup.map(|x| format!("{x:.2}×")).unwrap_or("—".into()),
                p.and_then(|p| p.colliding_seq).unwrap_or("—"),
                p.and_then(|p| p.colliding_par).unwrap_or("—"),
                range(cpu),
                range(gpu),
            );
        }
        let _ = writeln!(s, "\n### Sphere–plane (integration + ground), `{scene}`\n");
        let _ = writeln!(
            s,
            "| N | paper seq ms | cpu-seq ms | paper par ms | gpu-brute ms |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|");
        for &n in &ns {
            let p = paper_at(n);
            let _ = writeln!(
                s,
                "| {n} | {} | {} | {} | {} |",
                cell(p.and_then(|p| p.plane_seq_ms)),
                cell(
                    find(rows, "simulate", scene, n, "cpu-seq")
                        .and_then(|r| r.integrate_ms)
                        .map(|m| m.median)
                ),
                cell(p.and_then(|p| p.plane_par_ms)),
                cell(
                    find(rows, "simulate", scene, n, "gpu-brute")
                        .and_then(|r| r.integrate_ms)
                        .map(|m| m.median)
                ),
            );
        }
    }

    let _ = writeln!(s, "\n## Workgroup shapes m×n (`random`, gpu-brute)\n");
    let _ = writeln!(s, "| N | m × n | detection ms | colliding |");
    let _ = writeln!(s, "|---|---|---|---|");
    for r in rows.iter().filter(|r| r.experiment == "paper-shape") {
        let _ = writeln!(
            s,
            "| {} | {} × {} | {} | {} |",
            r.n,
            r.groups.unwrap_or(0),
            r.workgroup_size.unwrap_or(0),
            if r.status == "ok" {
                cell(r.detect_ms.map(|m| m.median))
            } else {
                r.status.clone()
            },
            range(Some(r))
        );
    }
    let mut sizes: Vec<u32> = rows
        .iter()
        .filter(|r| r.experiment == "shape")
        .filter_map(|r| r.workgroup_size)
        .collect();
    sizes.sort_unstable();
    sizes.dedup();
    if !sizes.is_empty() {
        let _ = writeln!(s, "\nDetection ms (colliding) by workgroup size n:\n");
        let _ = writeln!(
            s,
            "| N | {} |",
            sizes
                .iter()
                .map(|w| format!("n = {w}"))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(s, "|---|{}", "---|".repeat(sizes.len()));
        let mut ns: Vec<u32> = rows
            .iter()
            .filter(|r| r.experiment == "shape")
            .map(|r| r.n)
            .collect();
        ns.sort_unstable();
        ns.dedup();
        for n in ns {
            let cells: Vec<String> = sizes
                .iter()
                .map(|&w| {
                    match rows.iter().find(|r| {
                        r.experiment == "shape" && r.n == n && r.workgroup_size == Some(w)
                    }) {
                        Some(r) if r.status == "ok" => format!(
                            "{} ({})",
                            cell(r.detect_ms.map(|m| m.median)),
                            range(Some(r))
                        ),
                        Some(r) => r.status.clone(),
                        None => "—".into(),
                    }
                })
                .collect();
            let _ = writeln!(s, "| {n} | {} |", cells.join(" | "));
        }
    }

    if rows.iter().any(|r| r.experiment == "draw") {
        let _ = writeln!(s, "\n## Drawing (`random`), ms per frame (fps)\n");
        let _ = writeln!(
            s,
            "| N | paper per-draw ms | per-draw | paper instanced fps | instanced | points | impostor |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        let mut ns: Vec<u32> = rows
            .iter()
            .filter(|r| r.experiment == "draw")
            .map(|r| r.n)
            .collect();
        ns.dedup();
        for n in ns {
            let d = |mode: &str| match find(rows, "draw", "random", n, mode) {
                Some(r) => format!(
                    "{} ({:.1})",
                    cell(r.frame_ms.map(|m| m.median)),
                    r.fps.unwrap_or(0.0)
                ),
                None => "—".into(),
            };
            let p = paper_at(n);
            let _ = writeln!(
                s,
                "| {n} | {} | {} | {} | {} | {} | {} |",
                cell(p.and_then(|p| p.draw_seq_ms)),
                d("per-draw"),
                cell(p.and_then(|p| p.fps_instanced)),
                d("instanced"),
                d("points"),
                d("impostor"),
            );
        }
    }
    let failed: Vec<&PaperRow> = rows.iter().filter(|r| r.status != "ok").collect();
    if !failed.is_empty() {
        let _ = writeln!(s, "\n## Configurations that could not be measured\n");
        for r in failed {
            let _ = writeln!(
                s,
                "- {} {} N = {} {}: {}",
                r.experiment, r.scene, r.n, r.engine, r.status
            );
        }
    }
    s
}

/// The colours series are drawn in, in order.
pub(crate) const PALETTE: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// A series of (N, ms) points.
pub(crate) type Series = (String, Vec<(f64, f64)>, RGBColor, bool);

fn register_font() {
    // The bitmap backend needs a font; egui's bundled one saves depending
    // on the machine's fonts.
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

/// Axes of a [`plot`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Axes<'a> {
    pub x_label: &'a str,
    pub y_label: &'a str,
    /// Log–log (benchmarks against N) or linear (physics against time).
    pub log: bool,
}

/// A log–log plot of `series` against N, as PNG and SVG.
pub(crate) fn log_plot(
    path_stem: &Path,
    title: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), Error> {
    let axes = Axes {
        x_label: "N (spheres)",
        y_label,
        log: true,
    };
    plot(path_stem, title, axes, series)
}

/// Writes `path_stem.png` and `.svg` (atomically): one line per series
/// (points only where the series' flag is set; points without a name are
/// left out of the legend).
pub(crate) fn plot(
    path_stem: &Path,
    title: &str,
    axes: Axes<'_>,
    series: &[Series],
) -> Result<(), Error> {
    register_font();
    let pts = || series.iter().flat_map(|s| s.1.iter().copied());
    let keep = |p: &(f64, f64)| !axes.log || (p.0 > 0.0 && p.1 > 0.0);
    let (xmin, xmax) = pts()
        .filter(keep)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (x, _)| {
            (a.min(x), b.max(x))
        });
    let (ymin, ymax) = pts()
        .filter(keep)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, y)| {
            (a.min(y), b.max(y))
        });
    if !xmin.is_finite() || !ymin.is_finite() {
        return Err(Error::invalid(format!("nothing to plot for {title}")));
    }
    let (w, h) = (900u32, 600u32);
    let svg = path_stem.with_extension("svg");
    let png = path_stem.with_extension("png");
    let fail = |p: &Path, e: Box<dyn std::error::Error>| Error::Io {
        path: p.to_path_buf(),
        source: std::io::Error::other(e.to_string()),
    };
    let mut svg_text = String::new();
    let ranges = ((xmin, xmax), (ymin, ymax));
    draw_chart(
        SVGBackend::with_string(&mut svg_text, (w, h)).into_drawing_area(),
        title,
        axes,
        series,
        ranges,
    )
    .map_err(|e| fail(&svg, e))?;
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    draw_chart(
        BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area(),
        title,
        axes,
        series,
        ranges,
    )
    .map_err(|e| fail(&png, e))?;
    let mut temp = crate::io::temp_beside(&svg)?;
    std::io::Write::write_all(temp.as_file_mut(), svg_text.as_bytes()).map_err(|source| {
        Error::Io {
            path: svg.clone(),
            source,
        }
    })?;
    crate::io::persist(temp, &svg)?;
    let img = image::RgbImage::from_raw(w, h, rgb).expect("buffer size");
    let mut temp = crate::io::temp_beside(&png)?;
    img.write_to(
        &mut std::io::BufWriter::new(temp.as_file_mut()),
        image::ImageFormat::Png,
    )
    .map_err(|e| Error::Io {
        path: png.clone(),
        source: std::io::Error::other(e),
    })?;
    crate::io::persist(temp, &png)
}

type Ranges = ((f64, f64), (f64, f64));

fn draw_chart<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    axes: Axes<'_>,
    series: &[Series],
    ((xmin, xmax), (ymin, ymax)): Ranges,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60);
    if axes.log {
        let chart = builder.build_cartesian_2d(
            (xmin / 1.3..xmax * 1.3).log_scale(),
            (ymin / 2.0..ymax * 2.0).log_scale(),
        )?;
        fill_chart(chart, axes, series, true)?;
    } else {
        let pad = |a: f64, b: f64| 0.05 * (b - a).abs().max(1e-12);
        let chart = builder.build_cartesian_2d(
            xmin - pad(xmin, xmax)..xmax + pad(xmin, xmax),
            ymin - pad(ymin, ymax)..ymax + pad(ymin, ymax),
        )?;
        fill_chart(chart, axes, series, false)?;
    }
    root.present()?;
    Ok(())
}

/// Mesh, series and legend of a chart, whatever its coordinates.
fn fill_chart<'a, DB, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    axes: Axes<'_>,
    series: &[Series],
    log: bool,
) -> Result<(), Box<dyn std::error::Error>>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(axes.x_label)
        .y_desc(axes.y_label)
        .label_style(("sans-serif", 14));
    if log {
        mesh.x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| match *y {
                y if y >= 1e5 => format!("{y:.0e}"),
                y if y >= 1.0 => format!("{y:.0}"),
                y => format!("{y}"),
            });
    }
    mesh.draw()?;
    for (name, data, colour, is_points) in series {
        let data: Vec<(f64, f64)> = data.iter().copied().filter(|p| !log || p.1 > 0.0).collect();
        let style = ShapeStyle::from(colour).stroke_width(2);
        if *is_points && name.is_empty() {
            // Points without a name: not in the legend.
            chart.draw_series(data.iter().map(|&p| Circle::new(p, 4, style)))?;
        } else if *is_points {
            chart
                .draw_series(data.iter().map(|&p| Circle::new(p, 5, style)))?
                .label(name.clone())
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, style));
        } else {
            chart
                .draw_series(LineSeries::new(data.clone(), style))?
                .label(name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            if log {
                chart.draw_series(data.iter().map(|&p| Circle::new(p, 3, style.filled())))?;
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

/// Figure 5: sphere–sphere detection time against N, log–log, one line per
/// engine and scene, the paper's points beside ours. Writes `stem.png` and
/// `stem.svg`.
pub fn plot_detection(rows: &[PaperRow], m: &Meta, stem: &Path) -> Result<(), Error> {
    let mut series: Vec<Series> = Vec::new();
    let palette = PALETTE;
    let mut k = 0;
    for scene in ["random", "aligned"] {
        for engine in ["cpu-seq", "gpu-brute"] {
            let data: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| {
                    r.experiment == "simulate"
                        && r.scene == scene
                        && r.engine == engine
                        && r.status == "ok"
                })
                .filter_map(|r| Some((f64::from(r.n), r.detect_ms?.median)))
                .collect();
            if !data.is_empty() {
                series.push((
                    format!("jostle {engine}, {scene}"),
                    data,
                    palette[k % palette.len()],
                    false,
                ));
                k += 1;
            }
        }
    }
    let paper = |f: fn(&super::reference::PaperFigure) -> Option<f64>| -> Vec<(f64, f64)> {
        PAPER
            .iter()
            .filter_map(|p| Some((f64::from(p.n), f(p)?)))
            .collect()
    };
    series.push((
        "paper sequential (GTX 590 host)".into(),
        paper(|p| p.detect_seq_ms),
        RGBColor(0, 0, 0),
        true,
    ));
    series.push((
        "paper parallel (GTX 590, frame-bound)".into(),
        paper(|p| p.detect_par_ms),
        RGBColor(255, 127, 14),
        true,
    ));
    let title = if m.cpu_figures {
        format!(
            "Sphere–sphere detection per step — {} (CPU figures)",
            m.adapter
        )
    } else {
        format!("Sphere–sphere detection per step — {}", m.adapter)
    };
    log_plot(stem, &title, "time per step (ms)", &series)
}

/// Drawing time per frame against N for every mode, the paper's CPU
/// rendering pass beside it.
pub fn plot_drawing(rows: &[PaperRow], m: &Meta, stem: &Path) -> Result<(), Error> {
    let palette = PALETTE;
    let mut series: Vec<Series> = Vec::new();
    for (k, mode) in ["points", "per-draw", "instanced", "impostor"]
        .iter()
        .enumerate()
    {
        let data: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.experiment == "draw" && r.engine == *mode && r.status == "ok")
            .filter_map(|r| Some((f64::from(r.n), r.frame_ms?.median)))
            .collect();
        if !data.is_empty() {
            series.push((format!("jostle {mode}"), data, palette[k], false));
        }
    }
    let paper: Vec<(f64, f64)> = PAPER
        .iter()
        .filter_map(|p| Some((f64::from(p.n), p.draw_seq_ms?)))
        .collect();
    series.push((
        "paper CPU rendering pass".into(),
        paper,
        RGBColor(0, 0, 0),
        true,
    ));
    let suffix = if m.cpu_figures { " (CPU figures)" } else { "" };
    log_plot(
        stem,
        &format!("Frame time — {}{suffix}", m.adapter),
        "time per frame (ms)",
        &series,
    )
}
