//! Every render mode: a golden image of a fixed small scene, and property
//! checks that hold whatever the rasterizer (every mode lights up every
//! sphere centre; impostors have the true depth where two spheres cut
//! through each other).

mod common;

use std::path::{Path, PathBuf};

use glam::{Vec3, Vec4};
use image::RgbaImage;
use jostle::gpu::GpuContext;
use jostle::render::{
    ColorBy, FrameUniform, OFFSCREEN_FORMAT, OVERLAY_FORMAT, OffscreenTarget, OrbitCamera, Overlay,
    RenderMode, Renderer, Style, UploadedSpheres, draw_to_image,
};
use jostle::sim::{ParticleState, SceneKind, SceneSpec, SimParams};

fn render(
    ctx: &GpuContext,
    state: &ParticleState,
    mode: RenderMode,
    style: &Style,
    camera: &OrbitCamera,
    size: (u32, u32),
    legend: bool,
) -> RgbaImage {
    let mut renderer = Renderer::new(ctx, OFFSCREEN_FORMAT, Default::default()).unwrap();
    let target = OffscreenTarget::new(ctx, size.0, size.1).unwrap();
    let mut overlay = legend.then(|| Overlay::new(ctx, OVERLAY_FORMAT));
    let uploaded = UploadedSpheres::new(ctx, state);
    draw_to_image(
        ctx,
        &mut renderer,
        overlay.as_mut(),
        &target,
        camera,
        style,
        mode,
        &uploaded.buffers(),
        Some(state),
        None,
    )
    .unwrap()
}

/// The golden scene: a small jittered lattice plus a few loose spheres,
/// fixed seed, seen from the default direction.
fn golden_scene() -> (ParticleState, OrbitCamera) {
    let params = SimParams {
        seed: 11,
        radius: 0.1,
        ..Default::default()
    };
    let state = SceneSpec::new(SceneKind::Lattice, 60)
        .build(&params)
        .unwrap();
    let camera = OrbitCamera::framing(Vec3::new(-0.4, 0.1, -0.4), Vec3::new(0.4, 0.9, 0.4));
    (state, camera)
}

/// Pixels may differ by up to this much per channel (of 255) without
/// counting as different: rounding in a driver update, not a change.
const CHANNEL_TOLERANCE: u8 = 12;
/// At most this fraction of pixels may differ beyond `CHANNEL_TOLERANCE`.
const PIXEL_FRACTION: f64 = 0.005;

fn failure_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("golden-failures")
}

/// Compares with `tests/golden/<name>.png`; `JOSTLE_UPDATE_GOLDEN=1`
/// rewrites it instead. On failure writes the actual image and a diff
/// (differing pixels in red) next to the test output and says where.
fn check_golden(name: &str, actual: &RgbaImage) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"));
    if std::env::var_os("JOSTLE_UPDATE_GOLDEN").is_some() {
        actual.save(&path).unwrap();
        return;
    }
    let expected = image::open(&path)
        .unwrap_or_else(|e| {
            panic!(
                "golden {} missing ({e}); run with JOSTLE_UPDATE_GOLDEN=1",
                path.display()
            )
        })
        .to_rgba8();
    assert_eq!(
        expected.dimensions(),
        actual.dimensions(),
        "{name}: size differs"
    );
    let mut diff = RgbaImage::new(actual.width(), actual.height());
    let mut differing = 0usize;
    for (x, y, a) in actual.enumerate_pixels() {
        let e = expected.get_pixel(x, y);
        let worst = (0..3).map(|c| a[c].abs_diff(e[c])).max().unwrap();
        if worst > CHANNEL_TOLERANCE {
            differing += 1;
            diff.put_pixel(x, y, image::Rgba([255, 0, 0, 255]));
        } else {
            let g = a[0] / 3;
            diff.put_pixel(x, y, image::Rgba([g, g, g, 255]));
        }
    }
    let fraction = differing as f64 / (actual.width() * actual.height()) as f64;
    if fraction > PIXEL_FRACTION {
        let dir = failure_dir();
        std::fs::create_dir_all(&dir).unwrap();
        actual.save(dir.join(format!("{name}-actual.png"))).unwrap();
        diff.save(dir.join(format!("{name}-diff.png"))).unwrap();
        panic!(
            "{name}: {:.2}% of pixels differ by more than {CHANNEL_TOLERANCE} (allowed {:.2}%); \
             actual and diff images are in {}",
            fraction * 100.0,
            PIXEL_FRACTION * 100.0,
            dir.display()
        );
    }
}

#[test]
fn golden_image_for_each_mode() {
    let ctx = common::gpu();
    let (state, camera) = golden_scene();
    for mode in RenderMode::ALL {
        let img = render(
            &ctx,
            &state,
            mode,
            &Style::default(),
            &camera,
            (200, 150),
            false,
        );
        check_golden(mode.name(), &img);
    }
    // A colormap with its legend, through the egui overlay.
    let style = Style {
        color_by: ColorBy::Height,
        range: ColorBy::Height.range_of(&state),
        ..Default::default()
    };
    let img = render(
        &ctx,
        &state,
        RenderMode::Impostor,
        &style,
        &camera,
        (200, 150),
        true,
    );
    check_golden("impostor-height-legend", &img);
}

/// Pixel coordinates of world point `p` under `camera`, or `None` off
/// screen.
fn project(camera: &OrbitCamera, size: (u32, u32), p: Vec3) -> Option<(u32, u32)> {
    let f = FrameUniform::new(camera, size, &Style::default());
    let clip = f.view_proj * p.extend(1.0);
    let ndc = clip.truncate() / clip.w;
    let x = (ndc.x * 0.5 + 0.5) * size.0 as f32;
    let y = (0.5 - ndc.y * 0.5) * size.1 as f32;
    (x >= 0.0 && y >= 0.0 && x < size.0 as f32 && y < size.1 as f32).then_some((x as u32, y as u32))
}

fn differs(a: &image::Rgba<u8>, b: &image::Rgba<u8>) -> bool {
    (0..3).any(|c| a[c].abs_diff(b[c]) > 20)
}

#[test]
fn every_mode_lights_up_every_sphere_centre() {
    let ctx = common::gpu();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(
        common::fresh_seed("centres"),
    );
    // Well separated spheres (a coarse jittered grid), random colours.
    let mut state = ParticleState::default();
    for i in 0..48 {
        let c = Vec3::new((i % 4) as f32, (i / 16) as f32 + 0.5, ((i / 4) % 4) as f32) * 0.8
            + Vec3::new(
                rand::Rng::random_range(&mut rng, -0.1..0.1),
                0.0,
                rand::Rng::random_range(&mut rng, -0.1..0.1),
            );
        state.positions.push(c.extend(0.12));
        state.velocities.push(Vec4::ZERO);
        state.omegas.push(Vec4::ZERO);
        state.colours.push(Vec4::new(
            rand::Rng::random_range(&mut rng, 0.5..1.0),
            rand::Rng::random_range(&mut rng, 0.5..1.0),
            rand::Rng::random_range(&mut rng, 0.0..0.3),
            0.0,
        ));
    }
    let camera = OrbitCamera::framing(Vec3::new(-0.3, 0.0, -0.3), Vec3::new(2.7, 2.4, 2.7));
    let size = (320, 240);
    let empty = ParticleState::default();
    let background = render(
        &ctx,
        &empty,
        RenderMode::Instanced,
        &Style::default(),
        &camera,
        size,
        false,
    );
    for mode in RenderMode::ALL {
        let img = render(&ctx, &state, mode, &Style::default(), &camera, size, false);
        let mut seen = 0;
        for p in &state.positions {
            let (x, y) = project(&camera, size, p.truncate()).expect("framed on screen");
            seen += 1;
            assert!(
                differs(img.get_pixel(x, y), background.get_pixel(x, y)),
                "{}: centre {p} at pixel ({x}, {y}) shows background",
                mode.name()
            );
        }
        assert_eq!(seen, state.len());
    }
}

/// Which of two spheres a ray meets first, by the CPU: `Some(0)`, `Some(1)`,
/// or `None` for a miss or a near-tie (depths within 1%, or a grazing hit).
fn first_hit(origin: Vec3, dir: Vec3, spheres: &[(Vec3, f32)]) -> Option<usize> {
    let mut hits: Vec<(f32, usize)> = Vec::new();
    for (k, &(c, r)) in spheres.iter().enumerate() {
        let oc = c - origin;
        let b = oc.dot(dir);
        let disc = b * b - (oc.dot(oc) - r * r);
        if disc > 0.02 * r * r {
            hits.push((b - disc.sqrt(), k));
        } else if disc > -0.02 * r * r {
            return None; // grazing: the silhouette's pixels are ambiguous
        }
    }
    hits.sort_by(|a, b| a.0.total_cmp(&b.0));
    match hits.as_slice() {
        [] => None,
        [(_, k)] => Some(*k),
        [(t0, k), (t1, _), ..] => ((t1 - t0) > 0.01 * t0).then_some(*k),
    }
}

#[test]
fn impostor_depth_is_exact_where_two_spheres_intersect() {
    let ctx = common::gpu();
    // A red and a green sphere cutting deep into each other.
    let spheres = [
        (Vec3::new(0.0, 1.0, 0.0), 0.5),
        (Vec3::new(0.45, 1.1, 0.3), 0.45),
    ];
    let state = ParticleState {
        positions: spheres.iter().map(|(c, r)| c.extend(*r)).collect(),
        velocities: vec![Vec4::ZERO; 2],
        colours: vec![Vec4::new(1.0, 0.0, 0.0, 0.0), Vec4::new(0.0, 1.0, 0.0, 0.0)],
        omegas: vec![Vec4::ZERO; 2],
    };
    let camera = OrbitCamera::framing(Vec3::new(-0.5, 0.5, -0.5), Vec3::new(0.9, 1.55, 0.75));
    let size = (256, 192);
    let img = render(
        &ctx,
        &state,
        RenderMode::Impostor,
        &Style::default(),
        &camera,
        size,
        false,
    );
    let f = FrameUniform::new(&camera, size, &Style::default());
    let inv = f.view_proj.inverse();
    let eye = camera.eye();
    let (mut checked, mut wrong, mut both_visible) = (0, 0, [0, 0]);
    for (x, y, px) in img.enumerate_pixels() {
        let ndc = glam::Vec2::new(
            (x as f32 + 0.5) / size.0 as f32 * 2.0 - 1.0,
            1.0 - (y as f32 + 0.5) / size.1 as f32 * 2.0,
        );
        let far = inv * ndc.extend(1.0).extend(1.0);
        let dir = (far.truncate() / far.w - eye).normalize();
        if let Some(k) = first_hit(eye, dir, &spheres) {
            checked += 1;
            both_visible[k] += 1;
            let shown = if px[0] > px[1] { 0 } else { 1 };
            if shown != k {
                wrong += 1;
            }
        }
    }
    assert!(
        both_visible[0] > 500 && both_visible[1] > 500,
        "{both_visible:?}"
    );
    assert!(
        wrong * 100 <= checked,
        "{wrong} of {checked} pixels show the farther sphere"
    );
}

/// Draws `state` (instanced) with `walls` over it, from `camera`.
fn render_with_walls(
    ctx: &GpuContext,
    state: &ParticleState,
    walls: Option<&jostle::sim::geometry::Surface>,
    camera: &OrbitCamera,
    size: (u32, u32),
) -> RgbaImage {
    let mut renderer = Renderer::new(ctx, OFFSCREEN_FORMAT, Default::default()).unwrap();
    renderer.set_walls(ctx, walls);
    let target = OffscreenTarget::new(ctx, size.0, size.1).unwrap();
    let uploaded = UploadedSpheres::new(ctx, state);
    let style = Style {
        ground: false,
        ..Style::default()
    };
    draw_to_image(
        ctx,
        &mut renderer,
        None,
        &target,
        camera,
        &style,
        RenderMode::Instanced,
        &uploaded.buffers(),
        Some(state),
        None,
    )
    .unwrap()
}

#[test]
fn walls_are_drawn_half_transparent_over_what_is_behind_them_and_hidden_by_what_is_in_front() {
    let ctx = common::gpu();
    let camera = OrbitCamera::framing(Vec3::splat(-1.0), Vec3::splat(1.0));
    let size = (320, 240);
    // The view's axes: d into the screen, u to the right, v up.
    let d = (camera.target - camera.eye()).normalize();
    let u = d.cross(Vec3::Y).normalize();
    let v = u.cross(d);
    // A square wall facing the camera a little in front of the target,
    // one sphere behind it and one in front of it, both within it.
    let m = camera.target - d * 0.3;
    let h = 0.6;
    let corners = [
        m - u * h - v * h,
        m + u * h - v * h,
        m + u * h + v * h,
        m - u * h + v * h,
    ];
    let wall = jostle::sim::geometry::Surface {
        points: corners.to_vec(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        wall: vec![0, 0],
    };
    let behind = camera.target + d * 0.3;
    let front = m - d * 0.3 + u * 0.3;
    let mut state = ParticleState::default();
    for (c, r) in [(behind, 0.15), (front, 0.08)] {
        state.positions.push(c.extend(r));
        state.velocities.push(Vec4::ZERO);
        state.omegas.push(Vec4::ZERO);
        state.colours.push(Vec4::new(0.95, 0.75, 0.1, 0.0));
    }
    let without = render_with_walls(&ctx, &state, None, &camera, size);
    let with = render_with_walls(&ctx, &state, Some(&wall), &camera, size);
    let empty = render_with_walls(&ctx, &ParticleState::default(), None, &camera, size);
    let at = |p: Vec3| project(&camera, size, p).expect("on screen");
    let px = |img: &RgbaImage, p: Vec3| {
        let (x, y) = at(p);
        *img.get_pixel(x, y)
    };
    // Outside the wall: nothing changes.
    let outside = m + u * 1.2;
    assert_eq!(
        px(&with, outside),
        px(&without, outside),
        "outside the wall"
    );
    // On the wall, clear of the spheres: the wall, not the background.
    let bare = m - u * 0.4 + v * 0.45;
    assert!(
        differs(&px(&with, bare), &px(&empty, bare)),
        "the wall is drawn"
    );
    assert_eq!(
        px(&without, bare),
        px(&empty, bare),
        "nothing there without it"
    );
    // Behind the wall: the sphere shows through it, tinted.
    let (a, b, c) = (px(&with, behind), px(&without, behind), px(&with, bare));
    assert!(
        differs(&a, &b),
        "the wall covers the sphere behind it: {a:?} vs {b:?}"
    );
    assert!(
        differs(&a, &c),
        "the sphere shows through the wall: {a:?} vs bare wall {c:?}"
    );
    // In front of the wall: the sphere hides it, to the bit.
    assert_eq!(
        px(&with, front),
        px(&without, front),
        "the nearer sphere hides the wall"
    );
}
