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
        let n = (100..200)
            .find(|n| {
                !Path::new(&format!("/tmp/.X{n}-lock")).exists()
                    && !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists()
            })
            .expect("a free X display number");
        let display = format!(":{n}");
        let child = Command::new("Xvfb")
            .args([&display, "-screen", "0", "1024x768x24", "-nolisten", "tcp"])
            .stderr(Stdio::null())
            .spawn()
            .expect("start Xvfb");
        let t0 = Instant::now();
        while !Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() {
            assert!(t0.elapsed() < Duration::from_secs(20), "Xvfb did not start");
            std::thread::sleep(Duration::from_millis(100));
        }
        Xvfb { child, display }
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

#[test]
fn viewer_draws_into_its_window_and_closes_on_escape() {
    need("xdotool");
    need("import");
    let xvfb = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let mut viewer = Command::new(env!("CARGO_BIN_EXE_jostle"))
        .args([
            "view",
            "-n",
            "400",
            "--scene",
            "lattice",
            "--announce-frames",
            "--width",
            "640",
            "--height",
            "480",
        ])
        .env("DISPLAY", &xvfb.display)
        .env_remove("WAYLAND_DISPLAY")
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until it says 60 frames were drawn.
    let (tx, rx) = mpsc::channel();
    let stdout = viewer.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let t0 = Instant::now();
    loop {
        match rx.recv_timeout(Duration::from_secs(90).saturating_sub(t0.elapsed())) {
            Ok(line) if line.contains("frame 60 drawn") => break,
            Ok(_) => {}
            Err(_) => {
                let _ = viewer.kill();
                let out = viewer.wait_with_output().unwrap();
                panic!(
                    "the viewer drew no 60 frames in 90 s: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
        }
    }

    let shot = dir.path().join("screen.png");
    let out = x(
        &xvfb.display,
        "import",
        &["-window", "root", shot.to_str().unwrap()],
    );
    assert!(
        out.status.success(),
        "import: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgba8();
    // The window (640×480 at the top left) is drawn: many colours, and far
    // from the black of an empty X screen.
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

    // Scripted close: focus the window and press Esc.
    let ids = x(&xvfb.display, "xdotool", &["search", "--name", "^jostle$"]);
    let id = String::from_utf8_lossy(&ids.stdout)
        .lines()
        .next()
        .expect("a window named jostle")
        .to_string();
    x(&xvfb.display, "xdotool", &["windowfocus", "--sync", &id]);
    x(&xvfb.display, "xdotool", &["key", "Escape"]);
    let t0 = Instant::now();
    let status = loop {
        if let Some(status) = viewer.try_wait().unwrap() {
            break status;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "the viewer did not exit on Esc"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut viewer.stderr.take().unwrap(), &mut err).unwrap();
    assert!(status.success(), "viewer exited with {status}: {err}");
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
