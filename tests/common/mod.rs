//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};
use std::sync::{Arc, OnceLock};

use jostle::gpu::GpuContext;

/// The one GPU context of this test process. GPU tests never skip: with no
/// adapter they fail, saying how to install one (CI installs lavapipe).
pub fn gpu() -> Arc<GpuContext> {
    static CTX: OnceLock<Arc<GpuContext>> = OnceLock::new();
    CTX.get_or_init(|| match GpuContext::new() {
        Ok(ctx) => Arc::new(ctx),
        Err(e) => panic!(
            "GPU tests need a wgpu adapter and found none ({e}). \
             Run scripts/setup.sh, which installs Mesa's lavapipe Vulkan driver."
        ),
    })
    .clone()
}

/// A seed for "fresh random input": new on every run (printed, so a
/// failure can be replayed), or `JOSTLE_TEST_SEED` when that is set.
pub fn fresh_seed(test: &str) -> u64 {
    let seed = match std::env::var("JOSTLE_TEST_SEED") {
        Ok(s) => s.parse().expect("JOSTLE_TEST_SEED must be an integer"),
        Err(_) => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos() as u64,
    };
    eprintln!("{test}: seed {seed} (replay with JOSTLE_TEST_SEED={seed})");
    seed
}

/// N spheres with random centres in a cube of side `side`, radii uniform in
/// `radii`, random 3D velocities: polydisperse, some overlapping, some
/// resting near the ground.
pub fn random_state(
    rng: &mut impl rand::Rng,
    n: usize,
    side: f32,
    radii: std::ops::Range<f32>,
) -> jostle::sim::ParticleState {
    use glam::Vec4;
    let mut s = jostle::sim::ParticleState::default();
    for _ in 0..n {
        let r = rng.random_range(radii.clone());
        s.positions.push(Vec4::new(
            rng.random_range(-0.5..0.5) * side,
            r + rng.random::<f32>() * side,
            rng.random_range(-0.5..0.5) * side,
            r,
        ));
        s.velocities.push(Vec4::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-1.0..1.0),
            0.0,
        ));
        s.colours.push(Vec4::new(0.5, 0.5, 0.5, 0.0));
        s.omegas.push(Vec4::ZERO);
    }
    s
}

/// Runs the `jostle` binary in `dir`.
pub fn jostle(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_jostle"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run jostle")
}

/// Runs the `jostle` binary in `dir` under bash after `limit` (a `ulimit`
/// command: bash counts `-f` and `-v` in KiB, where sh may count 512-byte
/// blocks).
pub fn jostle_limited(dir: &Path, limit: &str, args: &[&str]) -> Output {
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    let cmd = format!("{limit}; exec \"$0\" {}", quoted.join(" "));
    Command::new("bash")
        .args(["-c", &cmd, env!("CARGO_BIN_EXE_jostle")])
        .current_dir(dir)
        .output()
        .expect("run jostle under bash")
}

/// A small tmpfs on a fresh folder, for the tests of a full disk; only
/// where this process may mount one (as root, as CI runs). Unmounted when
/// dropped, a failing test included.
pub struct Tmpfs {
    dir: tempfile::TempDir,
}

impl Tmpfs {
    /// Mounts one of `size` (e.g. "1m"), or says why not and gives `None`.
    pub fn mount(size: &str) -> Option<Self> {
        let dir = tempfile::tempdir().expect("a temporary folder");
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(dir.path())
            .output()
            .is_ok_and(|o| o.status.success());
        if !ok {
            eprintln!("cannot mount a tmpfs here (needs root): the full-disk case is skipped");
        }
        ok.then_some(Tmpfs { dir })
    }

    pub fn path(&self) -> &Path {
        self.dir.path()
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.dir.path()).status();
    }
}

pub fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Checks the run failed with `code`, one `jostle: error:` line naming
/// `needle`, no panic and no wgpu dump.
pub fn assert_error(o: &Output, code: i32, needle: &str) {
    let (out, err) = text(o);
    assert_eq!(o.status.code(), Some(code), "stdout: {out}\nstderr: {err}");
    // Our errors say `jostle: error:`, clap's `error:`. (Mesa may add an
    // unrelated `error: XDG_RUNTIME_DIR …` line on machines with no session.)
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| {
            l.starts_with("jostle: error:")
                || (l.starts_with("error:") && !l.contains("XDG_RUNTIME_DIR"))
        })
        .collect();
    assert_eq!(lines.len(), 1, "want one error line: {err}");
    assert!(
        lines[0].contains(needle),
        "{:?} should mention {needle:?}",
        lines[0]
    );
    assert!(
        !err.contains("panicked") && !err.contains("Validation Error"),
        "{err}"
    );
}

/// The full DEM model: Hertz, Mindlin history, rolling resistance.
pub fn full_model(seed: u32) -> jostle::sim::SimParams {
    use jostle::sim::SimParams;
    SimParams {
        response: 1,
        normal_model: 1,
        youngs: 2e5,
        poisson: 0.3,
        tangential_model: 1,
        rolling_friction: 0.1,
        friction: 0.5,
        dt: 1e-4,
        density: 1000.0,
        seed,
        ..Default::default()
    }
}

/// A dense polydisperse block: a cubic lattice of `spacing` radii (under
/// 2: every sphere pressed into its neighbours; over 2.1: none touching),
/// random radii within ±5 %, velocities and spins.
pub fn dense_heap(
    rng: &mut rand_chacha::ChaCha8Rng,
    n: usize,
    p: &jostle::sim::SimParams,
    spacing: f32,
) -> jostle::sim::ParticleState {
    use glam::{Vec3, Vec4};
    use jostle::sim::ParticleState;
    use rand::Rng;
    use rand_chacha::ChaCha8Rng;
    let side = (n as f64).cbrt().ceil() as usize;
    let r0 = 0.04f32;
    let mut s = ParticleState::default();
    for i in 0..n {
        let (x, y, z) = (i % side, i / (side * side), (i / side) % side);
        let c = Vec3::new(x as f32, y as f32 + 1.2, z as f32) * (spacing * r0);
        let r = r0 * rng.random_range(0.95..1.05);
        let rand3 = |rng: &mut ChaCha8Rng, a: f32| {
            Vec3::new(
                rng.random_range(-a..a),
                rng.random_range(-a..a),
                rng.random_range(-a..a),
            )
        };
        s.positions.push(c.extend(r));
        s.velocities.push(rand3(rng, 0.1).extend(p.mass_of(r)));
        s.omegas.push(rand3(rng, 2.0).extend(0.0));
        s.colours.push(Vec4::ZERO);
    }
    s
}

/// A small pour under the full model: 240 soft Hertz spheres (radius
/// 5 cm) at 300 a second into a region 1 m wide; the long step they allow
/// (a fifth of the Rayleigh time is 3.9 ms) puts insertions 640 steps
/// apart.
pub fn small_pour() -> (jostle::sim::SimParams, jostle::sim::SceneSpec) {
    let params = jostle::sim::SimParams {
        radius: 0.05,
        dt: 5e-4,
        ..full_model(3)
    };
    let spec = jostle::sim::SceneSpec {
        pour_rate: Some(300.0),
        pour_width: Some(1.0),
        ..jostle::sim::SceneSpec::new(jostle::sim::SceneKind::Pour, 240)
    };
    (params, spec)
}

/// The bits of every occupied slot's history (partners as given), for
/// comparing tables bit for bit: empty slots hold NaN, which `==` refuses.
pub fn history_bits(h: &jostle::sim::history::ContactHistory) -> Vec<u32> {
    h.ids
        .iter()
        .enumerate()
        .filter(|(_, id)| **id != u32::MAX)
        .flat_map(|(k, _)| [h.hist[2 * k], h.hist[2 * k + 1]])
        .flat_map(|v| v.to_array().map(f32::to_bits))
        .collect()
}
