//! Resources checked before anything is allocated: the memory estimate
//! refuses what does not fit and is within 25 % of what a million spheres
//! really use; spheres piled on each other are refused with the figures,
//! never by the OOM killer; a trajectory larger than its disk is refused.

mod common;

use std::path::Path;

/// "369.2 MB" → bytes.
fn bytes(s: &str) -> f64 {
    let (v, unit) = s.trim().split_once(' ').expect("value unit");
    let v: f64 = v.parse().expect("number");
    v * match unit {
        "GB" => 1e9,
        "MB" => 1e6,
        "kB" => 1e3,
        _ => 1.0,
    }
}

/// (peak resident, estimate) from `run`'s summary.
fn memory_line(out: &str) -> (f64, f64) {
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with("memory"))
        .unwrap_or_else(|| panic!("no memory line: {out}"));
    let rest = line.trim_start().trim_start_matches("memory").trim();
    let (peak, rest) = rest.split_once(" peak resident (estimated ").expect(line);
    let estimate = rest.trim_end_matches(" before the run)");
    (bytes(peak), bytes(estimate))
}

#[test]
fn the_memory_estimate_is_within_a_quarter_of_what_a_million_spheres_use() {
    let dir = tempfile::tempdir().unwrap();
    for args in [
        &["-e", "cpu-grid", "-s", "10"][..],
        &[
            "-e",
            "cpu-grid",
            "-s",
            "10",
            "--response",
            "dem",
            "--normal",
            "hertz",
            "--tangential",
            "history",
            "--rolling-friction",
            "0.1",
        ][..],
        // Writing a checkpoint reads the state and the history back.
        &[
            "-e",
            "cpu-grid",
            "-s",
            "10",
            "--response",
            "dem",
            "--tangential",
            "history",
            "--checkpoint",
            "c.ckpt",
        ][..],
    ] {
        let o = common::jostle(
            dir.path(),
            &[&["run", "-n", "1048576", "-q", "--out", "o.csv"], args].concat(),
        );
        check(&o, args);
    }
    // A restart reads the checkpoint (a range at a time) beside the
    // engine it builds from it.
    let args = [
        "run",
        "--restart",
        "c.ckpt",
        "-s",
        "10",
        "-q",
        "--out",
        "r.csv",
    ];
    check(&common::jostle(dir.path(), &args), &args);
}

/// The run's peak resident memory within 25 % of its estimate.
fn check(o: &std::process::Output, args: &[&str]) {
    let (out, err) = common::text(o);
    assert!(o.status.success(), "{out}{err}");
    let (peak, estimate) = memory_line(&out);
    let off = (estimate - peak) / peak;
    assert!(
        off.abs() <= 0.25,
        "{args:?}: estimated {estimate:.3e} B, used {peak:.3e} B ({:+.0} %)",
        100.0 * off
    );
}

#[test]
fn sizes_that_do_not_fit_are_refused_up_front_with_the_figures() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = common::jostle(d, &["run", "-n", "4000000000", "-e", "cpu-grid", "-s", "1"]);
    common::assert_error(&o, 2, "is available here: use -n");
    let o = common::jostle(
        d,
        &[
            "run",
            "-n",
            "100000000",
            "-e",
            "cpu-grid",
            "-s",
            "1",
            "--response",
            "dem",
            "--tangential",
            "history",
            "--contact-slots",
            "64",
        ],
    );
    common::assert_error(&o, 2, "of it contact history (64 slots each");
    // An image sequence no disk holds is refused before a frame is drawn.
    let o = common::jostle(d, &["render", "--frames", "1000000000", "-o", "f.png"]);
    common::assert_error(
        &o,
        2,
        "1000000000 frames of 1280×720 would take at least 92.2 TB",
    );
    // A small tmpfs, where one can be mounted here (as root), is too small
    // for a --save-every 1 trajectory: refused before the run starts.
    if let Some(mnt) = common::Tmpfs::mount("1m") {
        let m = mnt.path();
        let o = common::jostle(
            m,
            &[
                "run",
                "-n",
                "10000",
                "-e",
                "cpu-grid",
                "-s",
                "1000",
                "--save-every",
                "1",
                "--out",
                "t.dump",
            ],
        );
        common::assert_error(&o, 2, "has 1.0 MB free: save less often");
    }
}

/// Runs `run ARGS` under a 4 GB address-space limit: an allocation the
/// size of the overlap would abort (exit 134), not return exit 2.
fn run_capped(dir: &Path, args: &[&str]) -> std::process::Output {
    common::jostle_limited(dir, "ulimit -v 4000000", &[&["run"], args].concat())
}

#[test]
fn spheres_piled_on_each_other_are_refused_not_allocated() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A box of 0.2 m where 2 m was meant: every sphere within reach of
    // tens of thousands of others.
    let o = run_capped(
        d,
        &["-n", "200000", "--box", "0.2", "-e", "cpu-grid", "-s", "5"],
    );
    common::assert_error(&o, 2, "are piled on each other");
    let (_, err) = common::text(&o);
    assert!(
        err.contains("neighbour lists would need about") && err.contains("GB"),
        "{err}"
    );
    // A file whose spheres all sit at one point.
    let mut csv = String::from("x,y,z\n");
    for _ in 0..100000 {
        csv.push_str("0,0.5,0\n");
    }
    std::fs::write(d.join("pile.csv"), csv).unwrap();
    let o = run_capped(d, &["--init", "pile.csv", "-e", "cpu-grid", "-s", "5"]);
    common::assert_error(&o, 2, "each has about 99999 others");
    // The same engine takes an ordinary dense scene.
    let o = run_capped(
        d,
        &[
            "-n", "20000", "-e", "cpu-grid", "-s", "5", "-q", "--out", "o.csv",
        ],
    );
    assert!(o.status.success(), "{:?}", common::text(&o));
}
