//! The viewer under Xvfb: it opens a window, draws frames, a screenshot of
//! the screen shows them, and it exits on a scripted close (Esc, sent
//! through XTEST as a user's key press would be). Needs Xvfb, xdotool and
//! ImageMagick's `import` (scripts/setup.sh --test installs them); fails,
//! never skips, without them.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

fn need(tool: &str) {
    let found = Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .output()
        .is_ok_and(|o| o.status.success());
    assert!(
        found,
        "{tool} is not installed: run scripts/setup.sh --test (it installs xvfb, xdotool, imagemagick)"
    );
}

/// An Xvfb server on a free display, killed on drop.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    fn start() -> Self {
        need("Xvfb");
        // -displayfd: Xvfb picks a free display itself and prints its
        // number, so tests running side by side never share one.
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "1024x768x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start Xvfb");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .expect("Xvfb prints its display");
        let n: u32 = line.trim().parse().expect("a display number from Xvfb");
        let t0 = Instant::now();
        while !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() {
            assert!(t0.elapsed() < Duration::from_secs(20), "Xvfb did not start");
            std::thread::sleep(Duration::from_millis(100));
        }
        Xvfb {
            child,
            display: format!(":{n}"),
        }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn x(display: &str, tool: &str, args: &[&str]) -> std::process::Output {
    Command::new(tool)
        .args(args)
        .env("DISPLAY", display)
        .output()
        .unwrap_or_else(|e| panic!("{tool}: {e}"))
}

/// Focuses the first window named `title` (a regular expression).
fn focus(display: &str, title: &str) {
    let ids = x(display, "xdotool", &["search", "--name", title]);
    let id = String::from_utf8_lossy(&ids.stdout)
        .lines()
        .next()
        .unwrap_or_else(|| panic!("a window named {title}"))
        .to_string();
    x(display, "xdotool", &["windowfocus", "--sync", &id]);
}

/// A viewer process whose stdout lines arrive on a channel.
struct Viewer {
    child: Child,
    lines: mpsc::Receiver<String>,
}

impl Viewer {
    fn spawn(display: &str, dir: &Path, args: &[&str]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_jostle"))
            .arg("view")
            .args(args)
            .args(["--announce-frames", "--width", "640", "--height", "480"])
            .env("DISPLAY", display)
            .env_remove("WAYLAND_DISPLAY")
            .current_dir(dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let (tx, rx) = mpsc::channel();
        let stdout = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        Viewer { child, lines: rx }
    }

    /// Whether a stdout line containing `needle` comes within `limit`.
    fn saw(&mut self, needle: &str, limit: Duration) -> bool {
        let t0 = Instant::now();
        loop {
            match self.lines.recv_timeout(limit.saturating_sub(t0.elapsed())) {
                Ok(line) if line.contains(needle) => return true,
                Ok(_) => {}
                Err(_) => return false,
            }
        }
    }

    /// Waits for a stdout line containing `needle`.
    fn wait_for(&mut self, needle: &str, limit: Duration) {
        let t0 = Instant::now();
        loop {
            match self.lines.recv_timeout(limit.saturating_sub(t0.elapsed())) {
                Ok(line) if line.contains(needle) => return,
                Ok(_) => {}
                Err(_) => {
                    let _ = self.child.kill();
                    let mut err = String::new();
                    let _ = std::io::Read::read_to_string(
                        &mut self.child.stderr.take().unwrap(),
                        &mut err,
                    );
                    panic!("the viewer never said {needle:?} in {limit:?}: {err}");
                }
            }
        }
    }

    /// Presses `key` in the window whose title matches `title`.
    fn key(&self, display: &str, title: &str, key: &str) {
        focus(display, title);
        x(display, "xdotool", &["key", key]);
    }

    /// Holds `key` down for `held` in the window named `title`: past X's
    /// auto-repeat delay (660 ms on Xvfb), so the window sees repeats, as
    /// it does when a loaded machine delays a scripted key's release.
    fn hold(&self, display: &str, title: &str, key: &str, held: Duration) {
        focus(display, title);
        x(display, "xdotool", &["keydown", key]);
        std::thread::sleep(held);
        x(display, "xdotool", &["keyup", key]);
    }

    /// Waits for a clean exit.
    fn exits(mut self) {
        let t0 = Instant::now();
        let status = loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                break status;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(30),
                "the viewer did not exit on Esc"
            );
            std::thread::sleep(Duration::from_millis(100));
        };
        let mut err = String::new();
        std::io::Read::read_to_string(&mut self.child.stderr.take().unwrap(), &mut err).unwrap();
        assert!(status.success(), "viewer exited with {status}: {err}");
    }
}

/// A screenshot of the window (640×480 at the top left): it must be drawn,
/// with many colours, far from the black of an empty X screen.
fn assert_window_drawn(display: &str, dir: &Path) {
    let shot = dir.join("screen.png");
    let out = x(
        display,
        "import",
        &["-window", "root", shot.to_str().unwrap()],
    );
    assert!(
        out.status.success(),
        "import: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgba8();
    let mut colours = std::collections::HashSet::new();
    let mut lit = 0;
    for y in 0..480 {
        for x in 0..640 {
            let p = img.get_pixel(x, y);
            colours.insert([p[0] / 8, p[1] / 8, p[2] / 8]);
            if p[0] as u32 + p[1] as u32 + p[2] as u32 > 60 {
                lit += 1;
            }
        }
    }
    assert!(
        colours.len() > 100,
        "only {} colours: a blank window?",
        colours.len()
    );
    assert!(lit > 640 * 480 / 2, "only {lit} lit pixels in the window");
}

#[test]
fn viewer_draws_into_its_window_and_closes_on_escape() {
    need("xdotool");
    need("import");
    let xvfb = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let mut viewer = Viewer::spawn(
        &xvfb.display,
        dir.path(),
        &["-n", "400", "--scene", "lattice", "--stats", "stats.csv"],
    );
    viewer.wait_for("frame 60 drawn", Duration::from_secs(90));
    assert_window_drawn(&xvfb.display, dir.path());
    // ] doubles N (the simulation resets with 800 spheres): wait until the
    // stats say so.
    // A press X loses (seen once: the stats, written by the same event loop,
    // said 400 for a whole minute) is sent again, but only while N is still
    // 400 long after the viewer answers (within 4 s here), so N never
    // doubles twice.
    // On a loaded machine the first press can also arrive late, after the
    // second was sent: then N doubles twice, which is as right.
    // Each press is held for 1.5 s, so X repeats it: a repeat must not
    // double N again (CI once saw one scripted press take N from 400 to
    // 1600, its release late on a loaded machine).
    let hold = Duration::from_millis(1500);
    viewer.hold(&xvfb.display, "^jostle$", "bracketright", hold);
    let mut presses = 1u32;
    let t0 = Instant::now();
    let mut sent = Instant::now();
    loop {
        let stats = std::fs::read_to_string(dir.path().join("stats.csv")).unwrap_or_default();
        let n = stats
            .lines()
            .last()
            .and_then(|l| l.split(',').nth(4).and_then(|v| v.parse::<u32>().ok()));
        if n.is_some_and(|n| n > 400) {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "N never became 800 (N = {n:?})"
        );
        if n == Some(400) && sent.elapsed() > Duration::from_secs(15) {
            viewer.hold(&xvfb.display, "^jostle$", "bracketright", hold);
            presses += 1;
            sent = Instant::now();
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    if presses > 1 {
        // A press still on its way: let it land before closing.
        std::thread::sleep(Duration::from_secs(5));
    }
    // Scripted close: focus the window and press Esc.
    viewer.key(&xvfb.display, "^jostle$", "Escape");
    viewer.exits();
    // --stats: a header, then lines with the window, N and the GPU memory
    // wgpu holds (buffers and textures, never zero while drawing).
    let stats = std::fs::read_to_string(dir.path().join("stats.csv")).unwrap();
    let mut lines = stats.lines();
    assert_eq!(
        lines.next(),
        Some(
            "seconds,frame,width,height,n,mode,gpu_buffer_bytes,gpu_texture_bytes,rss_bytes,\
             sim_seconds"
        )
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.len() >= 2, "{stats}");
    for r in &rows {
        assert_eq!(r.len(), 10, "{stats}");
        let gpu: u64 = r[6].parse::<u64>().unwrap() + r[7].parse::<u64>().unwrap();
        assert!(gpu > 100_000, "GPU memory {gpu} in {stats}");
    }
    assert_eq!(rows[0][4], "400", "{stats}");
    // Under `none` the window runs one step a frame by default (dt 5 ms):
    // before the first reset, the simulated time is the frames drawn × dt.
    let (frames, simulated): (f64, f64) =
        (rows[0][1].parse().unwrap(), rows[0][9].parse().unwrap());
    assert!(
        (simulated - frames * 0.005).abs() < 1e-4,
        "{simulated} s simulated in {frames} frames: {stats}"
    );
    // Each press doubles N: every change between samples is a doubling, and
    // the last N is 400 doubled once per press that landed (one at least).
    let ns: Vec<u32> = rows.iter().map(|r| r[4].parse().unwrap()).collect();
    for w in ns.windows(2) {
        assert!(w[1] == w[0] || w[1] == 2 * w[0], "] doubles N: {stats}");
    }
    let last = *ns.last().unwrap();
    assert!(
        (1..=presses).any(|k| last == 400 << k),
        "] doubles N: {presses} presses, N ended at {last}: {stats}"
    );
}

#[test]
fn viewer_plays_a_trajectory_file_on_space() {
    need("xdotool");
    need("import");
    let xvfb = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    // A trajectory to view: a short run saved every 5 steps.
    let run = Command::new(env!("CARGO_BIN_EXE_jostle"))
        .args(["run", "-n", "300", "-s", "20", "--save-every", "5", "-q"])
        .args(["--out", "t.dump"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let mut viewer = Viewer::spawn(
        &xvfb.display,
        dir.path(),
        &["t.dump", "--color-by", "vy", "--fps", "30"],
    );
    viewer.wait_for("file frame 0 shown", Duration::from_secs(90));
    viewer.wait_for("frame 60 drawn", Duration::from_secs(90));
    assert_window_drawn(&xvfb.display, dir.path());
    // Space plays: later frames are shown. (A key press can be lost while
    // a loaded machine focuses the window: press again if nothing moved.)
    let mut played = false;
    for _ in 0..3 {
        viewer.key(&xvfb.display, "^jostle", "space");
        if viewer.saw("file frame 2 shown", Duration::from_secs(8)) {
            played = true;
            break;
        }
    }
    assert!(played, "Space did not start playback");
    viewer.key(&xvfb.display, "^jostle", "Escape");
    viewer.exits();
}

#[test]
fn without_a_display_view_points_to_render() {
    let out = Command::new(env!("CARGO_BIN_EXE_jostle"))
        .args(["view"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(
        err.contains("no display") && err.contains("jostle render"),
        "{err}"
    );
}
