//! `jostle bench plot`: a benchmark CSV as a plot (`experiments::csv_plot`).

use std::path::PathBuf;

use clap::Args;
use jostle::Error;
use jostle::experiments::csv_plot::{CsvPlot, plot_csv};

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// The CSV: a header row, then one row per run (what `bench fall`,
    /// `bench chute`, `bench scale` and scripts/bench-lammps-chute.sh
    /// write).
    csv: PathBuf,

    /// The column on the x axis.
    #[arg(long, default_value = "n")]
    x: String,

    /// The column on the y axis.
    #[arg(long, default_value = "particle_steps_per_s")]
    y: String,

    /// Columns whose values name a line, comma-separated. Default: those
    /// of `code`, `engine`, `model`, `workers`, `threads` the CSV has.
    #[arg(long, value_delimiter = ',')]
    series: Option<Vec<String>>,

    /// Where to write: STEM.png and STEM.svg (atomically). Default: the
    /// CSV's path without its extension.
    #[arg(short, long)]
    out: Option<PathBuf>,

    /// The plot's title. Default: "Y against X — the CSV's name".
    #[arg(long)]
    title: Option<String>,

    /// Linear axes (default: log–log).
    #[arg(long)]
    linear: bool,
}

pub fn plot(a: &PlotArgs) -> Result<(), Error> {
    let series = match &a.series {
        Some(s) => s.clone(),
        None => {
            let text = std::fs::read_to_string(&a.csv).map_err(|source| Error::Io {
                path: a.csv.clone(),
                source,
            })?;
            let header = text.lines().next().unwrap_or("");
            let names: Vec<&str> = header.split(',').map(str::trim).collect();
            ["code", "engine", "model", "workers", "threads"]
                .into_iter()
                .filter(|c| names.contains(c))
                .map(String::from)
                .collect()
        }
    };
    let name = a
        .csv
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let what = CsvPlot {
        x: a.x.clone(),
        y: a.y.clone(),
        series,
        title: a
            .title
            .clone()
            .unwrap_or_else(|| format!("{} against {} — {name}", a.y, a.x)),
        log: !a.linear,
    };
    let stem = a.out.clone().unwrap_or_else(|| a.csv.with_extension(""));
    let lines = plot_csv(&a.csv, &what, &stem)?;
    for l in &lines {
        let points: Vec<String> = l
            .points
            .iter()
            .map(|(x, m)| format!("{x}: {:.4e} ({} runs)", m.median, m.runs))
            .collect();
        println!("{}: {}", l.name, points.join(", "));
    }
    println!(
        "wrote {} and {}",
        stem.with_extension("png").display(),
        stem.with_extension("svg").display()
    );
    Ok(())
}
