//! Walls of any shape (`[[walls]]`, `sim::geometry`): a plane wall is the
//! ground, a tilted one the ground under tilted gravity, a turning drum
//! spins what it holds as rolling says, the forces on a wall are the
//! weight it carries, `cpu-seq`, `cpu-grid` and `gpu-grid` agree on every
//! analytic shape and on meshes, a lid pressing into a box and a servo
//! lid; `gpu-brute` refuses walls (tested here too).

mod common;

use glam::{Quat, Vec3, Vec4};
use jostle::engines::EngineKind;
use jostle::sim::geometry::{WallSpec, Walls};
use jostle::sim::{Engine, ParticleState, Physics, Response, SimParams, Tolerance, compare_states};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const CPU: [EngineKind; 2] = [EngineKind::CpuSeq, EngineKind::CpuGrid];
/// The engines that take walls of any analytic shape.
const WALLED: [EngineKind; 3] = [EngineKind::CpuSeq, EngineKind::CpuGrid, EngineKind::GpuGrid];

/// `params` with the walls the TOML `entries` (one `[[walls]]` table
/// each) describe, every sphere of its one material.
fn with_walls(params: SimParams, entries: &[&str]) -> Physics {
    let list = entries
        .iter()
        .enumerate()
        .map(|(k, e)| toml::from_str::<WallSpec>(e).unwrap().wall(k).unwrap())
        .collect();
    let (walls, own) = Walls { list }.with_bodies(1);
    assert!(own.is_empty());
    Physics::single(params).with_walls(walls).unwrap()
}

fn one(p: &SimParams, c: Vec3, r: f32, v: Vec3, w: Vec3) -> ParticleState {
    ParticleState {
        positions: vec![c.extend(r)],
        velocities: vec![v.extend(p.mass_of(r))],
        colours: vec![Vec4::ONE],
        omegas: vec![w.extend(0.0)],
    }
}

/// Moves the spheres so that their mean centre is the origin.
fn centre_on_origin(s: &mut ParticleState) {
    let mid = s.positions.iter().fold(Vec3::ZERO, |m, q| m + q.truncate()) / s.len() as f32;
    for q in &mut s.positions {
        *q -= mid.extend(0.0);
    }
}

fn bits(s: &ParticleState) -> Vec<u32> {
    [&s.positions, &s.velocities, &s.omegas]
        .iter()
        .flat_map(|a| a.iter().flat_map(|v| v.to_array().map(f32::to_bits)))
        .collect()
}

/// Every analytic shape from both sides, moving every way a wall moves,
/// in one run: a tilted plane turning and sliding, a box from inside
/// (wiggling) and a block from outside, balls from inside and outside, a
/// capped drum turning about its axis, an open tube and an endless rod
/// turning about another line, a hopper cone and a cone from outside.
const EVERY_SHAPE: [&str; 11] = [
    "shape = 'plane'\npoint = [0, -0.7, 0]\nnormal = [0.3, 1, 0.2]\nvelocity = [0.1, 0, 0]\n\
     rotate = { axis = [0, 1, 0], point = [0.2, 0, 0], omega = 2.0 }",
    "shape = 'block'\nlo = [-0.92, -0.95, -0.9]\nhi = [0.9, 0.93, 0.91]\n\
     wiggle = { amplitude = [0.01, 0, 0.02], period = 0.01 }",
    "shape = 'block'\nside = 'out'\nlo = [-0.3, -0.2, -0.3]\nhi = [0.2, 0.3, 0.25]\nvelocity = [0, 0, 0.3]",
    "shape = 'sphere'\ncentre = [0.05, 0, 0]\nradius = 1.3",
    "shape = 'sphere'\nside = 'out'\ncentre = [0.4, 0.4, 0.4]\nradius = 0.4\n\
     rotate = { axis = [1, 0, 0], point = [0.4, 0.4, 0.4], omega = 5.0 }",
    "shape = 'cylinder'\ncentre = [0, 0, 0]\naxis = [0, 0, 1]\nradius = 0.85\nspan = [-0.7, 0.7]\n\
     rotate = { axis = [0, 0, 1], omega = 3.0 }",
    "shape = 'cylinder'\ncentre = [0.2, -0.3, 0]\naxis = [1, 0, 0]\nradius = 0.45\nspan = [-0.4, 0.4]\n\
     caps = false",
    "shape = 'cylinder'\nside = 'out'\ncentre = [0, 0.55, -0.5]\naxis = [1, 0, 1]\nradius = 0.12\n\
     rotate = { axis = [0, 1, 0], point = [0, 0, 0], omega = 1.5 }",
    "shape = 'cone'\ncentre = [0, -0.5, 0]\naxis = [0, 1, 0]\nradii = [0.15, 0.6]\nspan = [0, 0.7]\n\
     caps = false",
    "shape = 'cone'\nside = 'out'\ncentre = [0.5, -0.3, -0.5]\naxis = [0, -1, 0.3]\n\
     radii = [0.25, 0.05]\nspan = [-0.2, 0.2]",
    "shape = 'cone'\ncentre = [0, 0, 0]\naxis = [1, 1, 0]\nradii = [0.6, 0.35]\nspan = [-0.5, 0.4]",
];

#[test]
fn gpu_grid_places_and_pushes_every_wall_shape_as_cpu_seq_does() {
    // Each shape alone, with spheres at random spots near its surface
    // (overlapping it by up to 0.3 r, or just clear of it) and a few
    // elsewhere, none touching another: what gpu-grid's wall kernel does
    // against its CPU twin (cpu-seq) on fresh random input.
    let p = SimParams {
        ground_height: -1e3,
        ..common::full_model(17)
    };
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("geometry-gpu-twins"));
    let ctx = common::gpu();
    for (k, entry) in EVERY_SHAPE.iter().enumerate() {
        let physics = with_walls(p, &[entry]);
        gpu_twin(&format!("wall {k}"), &physics, &mut rng, &ctx);
    }
}

#[test]
fn gpu_grid_meets_triangle_meshes_as_cpu_seq_does() {
    // Meshes whose features a sphere meets every way: a cone of 10 facets
    // (each its own patch: creases between them, edges and corners
    // between patches), one of 40 (one smooth patch), a floor of
    // triangles smaller than the spheres (dozens within reach, the four
    // deepest kept) and a jagged heightfield (creases at random), turning,
    // sliding and wiggling: gpu-grid's mesh query against cpu-seq's.
    let p = SimParams {
        ground_height: -1e3,
        ..common::full_model(19)
    };
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("geometry-gpu-mesh-twins"));
    let ctx = common::gpu();
    let dir = tempfile::tempdir().unwrap();
    let shapes = jostle::sim::geometry::mesh_shapes::frustum;
    let mut jagged = Vec::new();
    let h: Vec<Vec<f32>> = (0..9)
        .map(|_| (0..9).map(|_| rng.random_range(-0.15..0.15)).collect())
        .collect();
    let at = |i: usize, j: usize| Vec3::new(-0.8 + 0.2 * i as f32, h[i][j], -0.8 + 0.2 * j as f32);
    for i in 0..8 {
        for j in 0..8 {
            jagged.push([at(i, j), at(i, j + 1), at(i + 1, j)]);
            jagged.push([at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)]);
        }
    }
    let meshes: [(&str, Vec<[Vec3; 3]>, &str); 4] = [
        (
            "cone10",
            shapes(-0.5, 0.5, 0.8, 0.3, 10, 2, true),
            "rotate = { axis = [0, 1, 0], omega = 2.0 }",
        ),
        (
            "cone40",
            shapes(-0.5, 0.5, 0.7, 0.4, 40, 4, false),
            "velocity = [0.05, 0, 0]\nwiggle = { amplitude = [0, 0.01, 0], period = 0.02 }",
        ),
        (
            "fine",
            jostle::sim::geometry::mesh_shapes::grid_square([-0.9, -0.9], [0.9, 0.9], 0.0, 60),
            "rotate = { axis = [1, 0, 0], point = [0, -0.5, 0], omega = 1.0 }",
        ),
        ("jagged", jagged, "velocity = [0, 0, 0.2]"),
    ];
    for (name, tris, motion) in &meshes {
        let physics = with_walls(p, &[&mesh_entry(dir.path(), name, tris, motion)]);
        gpu_twin(name, &physics, &mut rng, &ctx);
    }
}

/// Spheres at random spots near the one wall of `physics` (overlapping it
/// by up to 0.3 r, or just clear of it) and a few elsewhere, none touching
/// another: one step on cpu-seq and gpu-grid gives each sphere the same
/// push (2·10⁻⁴) and the wall the same load (10⁻⁴), and 300 steps the same
/// state (the cross-engine tolerance) and load (10⁻³).
fn gpu_twin(
    what: &str,
    physics: &Physics,
    rng: &mut ChaCha8Rng,
    ctx: &std::sync::Arc<jostle::gpu::GpuContext>,
) {
    let p = physics.params;
    let placed = physics.walls.at(0.0);
    let mut start = ParticleState::default();
    let (mut touching, mut free) = (0, 0);
    for _ in 0..200_000 {
        if touching >= 50 && free >= 10 {
            break;
        }
        let r = rng.random_range(0.04..0.06);
        let c = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let mut most = f32::NEG_INFINITY;
        placed[0].touches(c.extend(r), -r, |_, t| most = most.max(t.overlap));
        let near = most > 0.0 && most < 0.3 * r;
        let clear = most == f32::NEG_INFINITY || most < -0.1 * r;
        let apart = start
            .positions
            .iter()
            .all(|q| (q.truncate() - c).length() > q.w + r + 0.02);
        if !apart || !(near && touching < 50 || clear && free < 10) {
            continue;
        }
        if near {
            touching += 1;
        } else {
            free += 1;
        }
        start.positions.push(c.extend(r));
        let v = Vec3::new(
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
            rng.random_range(-0.3..0.3),
        );
        start.velocities.push(v.extend(p.mass_of(r)));
        let w = Vec3::new(
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
        );
        start.omegas.push(w.extend(0.0));
        start.colours.push(Vec4::ONE);
    }
    assert!(touching >= 30, "{what}: {touching} spheres touch it");
    let run = |kind: EngineKind, steps: u32| {
        let mut e = kind.build(Some(ctx), physics, &start).unwrap();
        e.run(steps).unwrap();
        (e.read_state().unwrap(), e.wall_loads())
    };
    // One step: each sphere's push from the wall, through its velocity
    // and spin; the wall's load.
    let (seq, seq_loads) = run(EngineKind::CpuSeq, 1);
    let (gpu, gpu_loads) = run(EngineKind::GpuGrid, 1);
    let g = Vec3::from(p.gravity) * p.dt;
    let mut pushed = 0;
    for i in 0..start.len() {
        let dv = seq.velocities[i].truncate() - start.velocities[i].truncate() - g;
        let diff = (gpu.velocities[i] - seq.velocities[i]).truncate().length();
        assert!(
            diff <= 2e-4 * dv.length() + 1e-6,
            "{what}, sphere {i} at {}: gpu-grid {} vs cpu-seq {} (pushed by {dv})",
            start.positions[i],
            gpu.velocities[i],
            seq.velocities[i]
        );
        let spin = (gpu.omegas[i] - seq.omegas[i]).truncate().length();
        let dw = (seq.omegas[i] - start.omegas[i]).truncate().length();
        assert!(
            spin <= 2e-4 * dw + 1e-5,
            "{what}, sphere {i}: spin off by {spin} of {dw}"
        );
        pushed += usize::from(dv.length() > 1e-6);
    }
    assert!(pushed >= 30, "{what}: {pushed} spheres pushed");
    let (a, b) = (seq_loads[0], gpu_loads[0]);
    assert_eq!(a.contacts, b.contacts, "{what}");
    assert!(a.contacts >= 30, "{what}: {a:?}");
    assert!(
        (a.force - b.force).length() <= 1e-4 * a.force.length(),
        "{what}: {a:?} vs {b:?}"
    );
    assert!(
        (a.torque - b.torque).length() <= 1e-4 * a.torque.length().max(1e-3),
        "{what}: {a:?} vs {b:?}"
    );
    // And on for 300 steps, the contacts' springs building up as the
    // wall moves: the same spheres, the same load.
    let steps = 300;
    let (seq, seq_loads) = run(EngineKind::CpuSeq, steps);
    let (gpu, gpu_loads) = run(EngineKind::GpuGrid, steps);
    let c = compare_states(&seq, &gpu, Tolerance::for_response(steps, Response::Dem));
    assert!(c.agrees(), "{what}: cpu-seq and gpu-grid: {c:?}");
    let (a, b) = (seq_loads[0], gpu_loads[0]);
    assert_eq!(a.contacts, b.contacts, "{what}");
    assert!(
        (a.force - b.force).length() <= 1e-3 * a.force.length().max(1e-2),
        "{what}: {a:?} vs {b:?}"
    );
}

#[test]
fn a_bounded_plane_holds_what_lands_on_it_and_lets_the_rest_fall_past() {
    // A plate 20 cm along its edge, 10 cm across, tilted 10° about z: a
    // sphere dropped on its middle sits as on the endless plane (the same
    // place within 10⁻⁶ m, one contact); one dropped 7 cm along x from
    // the middle lands on the plate when its edge runs along x and falls
    // past it when the edge runs along z (the 10 cm side along x then).
    // (Both 2 cm off the plate's diagonal, the edge its two triangles
    // share.)
    let ctx = common::gpu();
    let base = SimParams {
        ground_height: -1e3,
        damping: 20.0,
        damping_mode: 1,
        ..common::full_model(3)
    };
    let turn = Quat::from_rotation_z(10f32.to_radians());
    let n = turn * Vec3::Y;
    let normal = format!("normal = [{}, {}, {}]", n.x, n.y, n.z);
    let plate = |edge: Vec3| {
        let e = turn * edge;
        format!(
            "shape = 'plane'\npoint = [0, 0, 0]\n{normal}\nsize = [0.2, 0.1]\n\
             edge = [{}, {}, {}]",
            e.x, e.y, e.z
        )
    };
    let endless = format!("shape = 'plane'\npoint = [0, 0, 0]\n{normal}");
    let r = 0.01;
    let at = |along: f32| turn * Vec3::new(along, r + 0.002, 0.02);
    let drop = |along: f32| one(&base, at(along), r, Vec3::ZERO, Vec3::ZERO);
    for kind in WALLED {
        let run = |wall: &str, along: f32| {
            let mut e = kind
                .build(Some(&ctx), with_walls(base, &[wall]), &drop(along))
                .unwrap();
            e.run(1500).unwrap();
            (e.read_state().unwrap().positions[0], e.wall_loads()[0])
        };
        let (on_plate, load) = run(&plate(Vec3::X), 0.0);
        let (on_plane, _) = run(&endless, 0.0);
        assert_eq!(load.contacts, 1, "{}: {load:?}", kind.name());
        assert!(
            (on_plate - on_plane).truncate().length() < 1e-6,
            "{}: {on_plate} on the plate, {on_plane} on the plane",
            kind.name()
        );
        let height = |p: Vec4| p.truncate().dot(n);
        assert!(
            height(on_plate) < r && height(on_plate) > 0.95 * r,
            "{}",
            kind.name()
        );
        let (held, _) = run(&plate(Vec3::X), 0.07);
        assert!(height(held) > 0.95 * r, "{}: {held}", kind.name());
        let (fell, load) = run(&plate(Vec3::Z), 0.07);
        assert!(
            height(fell) < -0.05 && load.contacts == 0,
            "{}: {fell}",
            kind.name()
        );
    }
    // What a bounded plane refuses.
    for (extra, needle) in [
        ("size = [0.2, 0]", "both sides must be > 0"),
        (
            "size = [0.2, 0.1]\nedge = [0, 1, 0]",
            "it lies along the normal",
        ),
        ("edge = [1, 0, 0]", "give its size too"),
        (
            "size = [0.2, 0.1]\nservo = { force = 1, max_speed = 1 }",
            "takes no servo yet",
        ),
    ] {
        let spec = format!("shape = 'plane'\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\n{extra}");
        let err = toml::from_str::<WallSpec>(&spec)
            .unwrap()
            .wall(0)
            .unwrap_err();
        assert!(err.contains(needle), "{extra}: {err}");
    }
}

#[test]
fn a_plane_wall_is_the_ground_bit_for_bit_and_a_tilted_one_the_ground_under_tilted_gravity() {
    let ctx = common::gpu();
    let base = common::full_model(7);
    // A sphere thrown onto the floor with spin: it bounces, slides, rolls.
    let start = one(
        &base,
        Vec3::new(0.0, 0.12, 0.0),
        0.1,
        Vec3::new(0.8, -0.5, 0.3),
        Vec3::new(0.0, 4.0, -9.0),
    );
    let plane = "shape = 'plane'\npoint = [0, 0, 0]\nnormal = [0, 1, 0]";
    let no_ground = SimParams {
        ground_height: -1e3,
        ..base
    };
    for kind in WALLED {
        let mut ground = kind.build(Some(&ctx), base, &start).unwrap();
        let mut wall = kind
            .build(Some(&ctx), with_walls(no_ground, &[plane]), &start)
            .unwrap();
        let mut touched = 0;
        for _ in 0..15 {
            ground.run(100).unwrap();
            wall.run(100).unwrap();
            let loads = wall.wall_loads();
            assert_eq!(loads.len(), 1);
            touched += loads[0].contacts;
        }
        let (g, w) = (ground.read_state().unwrap(), wall.read_state().unwrap());
        assert!(g.positions[0].x > 0.05, "{}: it moved along", kind.name());
        assert!(touched > 0, "{}: the wall never felt it", kind.name());
        assert_eq!(
            bits(&g),
            bits(&w),
            "{}: the plane is not the ground",
            kind.name()
        );
    }
    // Tilted by 20° about z: the same run as on the ground with gravity
    // turned by −20°, turned back.
    let turn = Quat::from_rotation_z(20f32.to_radians());
    let normal = turn * Vec3::Y;
    let tilted_plane = format!(
        "shape = 'plane'\npoint = [0, 0, 0]\nnormal = [{}, {}, {}]",
        normal.x, normal.y, normal.z
    );
    let g = Vec3::from(base.gravity);
    let turned = SimParams {
        gravity: (turn.inverse() * g).into(),
        ..base
    };
    let start_turned = |s: &ParticleState| ParticleState {
        positions: vec![(turn * s.positions[0].truncate()).extend(s.positions[0].w)],
        velocities: vec![(turn * s.velocities[0].truncate()).extend(s.velocities[0].w)],
        omegas: vec![(turn * s.omegas[0].truncate()).extend(0.0)],
        colours: s.colours.clone(),
    };
    for kind in CPU {
        let mut ground = kind.build(None, turned, &start).unwrap();
        let mut wall = kind
            .build(
                None,
                with_walls(no_ground, &[&tilted_plane]),
                &start_turned(&start),
            )
            .unwrap();
        ground.run(1500).unwrap();
        wall.run(1500).unwrap();
        let want = start_turned(&ground.read_state().unwrap());
        let got = wall.read_state().unwrap();
        for (a, b, what) in [
            (
                want.positions[0].truncate(),
                got.positions[0].truncate(),
                "position",
            ),
            (
                want.velocities[0].truncate(),
                got.velocities[0].truncate(),
                "velocity",
            ),
            (want.omegas[0].truncate(), got.omegas[0].truncate(), "spin"),
        ] {
            // Rotating the frame rounds differently: 1e-4 of the value.
            assert!(
                (a - b).length() <= 1e-4 * (1.0 + a.length()),
                "{}: {what} {b} on the tilted plane, {a} on the ground",
                kind.name()
            );
        }
    }
}

#[test]
fn a_turning_drum_holds_a_sphere_where_rolling_resistance_balances_its_weight() {
    // A drum of radius R = 0.5 m turning at Ω = 1 rad/s about z drags a
    // sphere (r = 5 cm) up its side: the sphere rolls on the wall (its
    // contact point moves with the wall, so it spins at about Ω R / r)
    // and stays where the friction force that balances the rolling
    // torque μr·Fn·r (on the lever r − δ) balances its weight: tan φ =
    // μr·r / (r − δ), φ from the bottom, towards +x (the bottom moves +x).
    let p = SimParams {
        ground_height: -1e3,
        dt: 5e-5,
        ..common::full_model(3)
    };
    let (big_r, r, omega) = (0.5f32, 0.05f32, 1.0f32);
    let drum = "shape = 'cylinder'\ncentre = [0, 0, 0]\naxis = [0, 0, 1]\nradius = 0.5\n\
                span = [-0.2, 0.2]\nrotate = { axis = [0, 0, 1], omega = 1.0 }";
    let still = "shape = 'cylinder'\ncentre = [0, 0, 0]\naxis = [0, 0, 1]\nradius = 0.5\n\
                 span = [-0.2, 0.2]";
    // Start at the balance (δ from Hertz against a rigid wall), spinning.
    let m = f64::from(p.mass_of(r));
    let e_star = f64::from(p.youngs) / (1.0 - f64::from(p.poisson).powi(2));
    let mut phi = f64::from(p.rolling_friction).atan();
    let mut delta = 0.0;
    for _ in 0..20 {
        let fnorm = m * 9.81 * phi.cos();
        delta = (fnorm / (4.0 / 3.0 * e_star * f64::from(r).sqrt())).powf(2.0 / 3.0);
        phi = (f64::from(p.rolling_friction) * f64::from(r) / (f64::from(r) - delta)).atan();
    }
    let d = f64::from(big_r - r) + delta;
    let at = Vec3::new((d * phi.sin()) as f32, -(d * phi.cos()) as f32, 0.0);
    let spin = omega * big_r / (r - delta as f32);
    let start = one(&p, at, r, Vec3::ZERO, Vec3::new(0.0, 0.0, spin));
    let angle = |s: &ParticleState| f64::from(s.positions[0].x).atan2(-f64::from(s.positions[0].y));
    for kind in CPU {
        let mut e = kind.build(None, with_walls(p, &[drum]), &start).unwrap();
        let mut worst: f64 = 0.0;
        for _ in 0..10 {
            e.run(2000).unwrap();
            let s = e.read_state().unwrap();
            worst = worst.max((angle(&s) - phi).abs());
        }
        let s = e.read_state().unwrap();
        assert!(
            worst < 0.2f64.to_radians(),
            "{}: the sphere strayed {:.3}° from the balance at {:.3}° (now at {:.3}°)",
            kind.name(),
            worst.to_degrees(),
            phi.to_degrees(),
            angle(&s).to_degrees()
        );
        let w = s.omegas[0].z;
        assert!(
            (w - spin).abs() <= 0.01 * spin,
            "{}: spin {w}, rolling {spin}",
            kind.name()
        );
        // The drum carries the weight, and the torque on it about its
        // axis is the weight's about the axis, against its turn: the
        // friction force's −m g sin φ · R and the rolling couple together,
        // −m g sin φ · (R − r + δ) = −m g x, within 2 %: the sphere still
        // sways a little about the balance (by less than 0.2°), and the
        // load is the last step's.
        let l = e.wall_loads()[0];
        let weight = m * 9.81;
        assert!(
            (l.force.y + weight).abs() <= 2e-3 * weight,
            "{}: {l:?}",
            kind.name()
        );
        let torque = -weight * f64::from(s.positions[0].x);
        assert!(
            (l.torque.z - torque).abs() <= 0.02 * torque.abs(),
            "{}: torque {} on the drum, friction gives {torque}",
            kind.name(),
            l.torque.z
        );
        // A drum that does not turn lets it roll back down.
        let mut e = kind.build(None, with_walls(p, &[still]), &start).unwrap();
        e.run(4000).unwrap();
        let back = angle(&e.read_state().unwrap());
        assert!(
            back < phi - 1f64.to_radians(),
            "{}: at {back} in a still drum",
            kind.name()
        );
    }
}

#[test]
fn a_floor_moving_as_a_belt_sets_a_sphere_rolling_at_two_sevenths_of_its_speed() {
    // A plane wall sliding along itself at u = 1 m/s under a sphere at
    // rest: friction drags it until it rolls on the belt, which happens,
    // in the belt's frame, as sliding to rolling from −u: at t* =
    // 2u/(7μg), then at u − 5u/7 = 2u/7 in the world (no rolling
    // resistance, so for ever after).
    // The Mindlin spring, loaded to μFn when the sphere sticks, rings
    // on (±10 % of v with this soft sphere): a tangential dashpot of about
    // half its critical value damps it within the run.
    let p = SimParams {
        ground_height: -1e3,
        rolling_friction: 0.0,
        tangential_damping: 100.0,
        ..common::full_model(9)
    };
    let belt = "shape = 'plane'\npoint = [0, 0, 0]\nnormal = [0, 1, 0]\nvelocity = [1, 0, 0]";
    let r = 0.1;
    let m = p.mass_of(r);
    // Resting at its Hertz overlap, so it does not bounce.
    let e_star = p.youngs / (1.0 - p.poisson * p.poisson);
    let delta = (m * 9.81 / (4.0 / 3.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let start = one(
        &p,
        Vec3::new(0.0, r - delta, 0.0),
        r,
        Vec3::ZERO,
        Vec3::ZERO,
    );
    let (mu, g, u) = (f64::from(p.friction), 9.81, 1.0);
    let (v_roll, t_roll) = jostle::sim::analytic::slide_to_roll(-u, 0.0, mu, g);
    assert!((v_roll + 5.0 / 7.0 * u).abs() < 1e-9 && t_roll > 0.05);
    for kind in CPU {
        let mut e = kind.build(None, with_walls(p, &[belt]), &start).unwrap();
        // While it slides (a quarter and half way), it accelerates at μg
        // (the tangential spring loads within the first millisecond).
        let quarter = (0.25 * t_roll / f64::from(p.dt)).round() as u32;
        let mut v = [0.0; 2];
        for v in &mut v {
            e.run(quarter).unwrap();
            *v = f64::from(e.read_state().unwrap().velocities[0].x);
        }
        let a = (v[1] - v[0]) / (f64::from(quarter) * f64::from(p.dt));
        assert!(
            (a - mu * g).abs() <= 0.01 * mu * g,
            "{}: accelerates at {a}",
            kind.name()
        );
        e.run(14 * quarter).unwrap();
        // The contact point is r − δ below the centre (δ/r = 6 % for this
        // soft sphere), so the angular momentum about it, m·v·l + I·ω,
        // kept from the start (−m·u·l in the belt's frame) gives
        // v = u·(1 − l²/(l² + 2r²/5)) (2u/7 when δ → 0) and ω·l = u − v.
        let s = e.read_state().unwrap();
        let l = f64::from(s.positions[0].y);
        let (r2, l2) = (f64::from(r).powi(2), l * l);
        let want = u * (1.0 - l2 / (l2 + 0.4 * r2));
        let v = f64::from(s.velocities[0].x);
        let rolling = f64::from(s.omegas[0].z) * l;
        assert!(
            (v - want).abs() <= 0.01 * want,
            "{}: {v} rolling, want {want}",
            kind.name()
        );
        assert!(
            (v + rolling - u).abs() <= 0.01 * u,
            "{}: v {v}, ωl {rolling}",
            kind.name()
        );
    }
}

/// Steps `e` on in 0.1 s pieces (1000 steps of 0.1 ms) until wall
/// `wall`'s vertical load has stayed within `still` newtons over the last
/// three pieces, at most `pieces` of them. How long a heap takes to come
/// to rest depends on the seed (a late slump 1–2 s in is common), so a
/// fixed length is either long for most seeds or short for some; three
/// samples, not two, so that a load swinging through the same value twice
/// does not pass for still. The caller asserts the load afterwards.
fn run_until_still(e: &mut dyn Engine, wall: usize, still: f64, pieces: usize) {
    let mut seen: Vec<f64> = Vec::new();
    for _ in 0..pieces {
        e.run(1000).unwrap();
        seen.push(e.wall_loads()[wall].force.y);
        if let [.., a, b, c] = seen[..]
            && a.max(b).max(c) - a.min(b).min(c) <= still
        {
            return;
        }
    }
}

#[test]
fn a_bed_in_a_box_weighs_on_its_floor_and_the_engines_agree_under_a_lid() {
    // 125 spheres settle in a box (block, inside) under strong damping
    // (acting both ways): the box carries their weight (0.1 %).
    let p = SimParams {
        ground_height: -1e3,
        damping: 40.0,
        damping_mode: 1,
        dt: 1e-4,
        ..common::full_model(11)
    };
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("geometry-bed"));
    let start = common::dense_heap(&mut rng, 125, &p, 2.2);
    let lo = start
        .positions
        .iter()
        .fold(Vec3::splat(f32::MAX), |m, q| m.min(q.truncate() - q.w));
    let hi = start
        .positions
        .iter()
        .fold(Vec3::splat(f32::MIN), |m, q| m.max(q.truncate() + q.w));
    let block = format!(
        "shape = 'block'\nlo = [{}, {}, {}]\nhi = [{}, {}, {}]",
        lo.x - 0.01,
        lo.y - 0.005,
        lo.z - 0.01,
        hi.x + 0.01,
        hi.y + 0.1,
        hi.z + 0.01
    );
    let physics = with_walls(p, &[&block]);
    let weight: f64 = start.velocities.iter().map(|v| f64::from(v.w) * 9.81).sum();
    // (Settling takes seconds of simulated time: the CPU engines only, as
    // lavapipe's memory grows with every GPU step; gpu-grid's loads are
    // held to cpu-seq's from the settled bed on.)
    let ctx = common::gpu();
    let mut engines: Vec<_> = CPU
        .iter()
        .map(|k| k.build(None, &physics, &start).unwrap())
        .collect();
    for e in &mut engines {
        run_until_still(e.as_mut(), 0, 1e-4 * weight, 60);
        let l = e.wall_loads()[0];
        assert!(
            (l.force.y + weight).abs() <= 1e-3 * weight,
            "{}: the box carries {} N, the spheres weigh {weight} N",
            e.name(),
            -l.force.y
        );
    }
    // A lid comes down on them at 5 cm/s from 2 mm above the settled bed:
    // every engine, side by side.
    let settled = engines[0].read_state().unwrap();
    let top = settled
        .positions
        .iter()
        .map(|q| q.y + q.w)
        .fold(f32::MIN, f32::max);
    let lid_at = top + 0.002;
    let lid = format!(
        "shape = 'plane'\npoint = [0, {lid_at}, 0]\nnormal = [0, -1, 0]\nvelocity = [0, -0.05, 0]"
    );
    let pressed = with_walls(p, &[&block, &lid]);
    let mut runs: Vec<_> = WALLED
        .iter()
        .map(|k| {
            let mut e = k.build(Some(&ctx), &pressed, &settled).unwrap();
            e.run(3000).unwrap();
            (e.read_state().unwrap(), e.wall_loads())
        })
        .collect();
    let (seq, seq_loads) = runs.remove(0);
    assert!(
        seq_loads[1].contacts >= 1 && seq_loads[1].force.y > 0.01 * weight,
        "the lid pressed on the bed: {:?}",
        seq_loads[1]
    );
    for (kind, (other, loads)) in WALLED[1..].iter().zip(&runs) {
        let c = compare_states(&seq, other, Tolerance::for_response(3000, Response::Dem));
        assert!(
            c.agrees(),
            "cpu-seq and {} under the lid: {c:?}",
            kind.name()
        );
        for (a, b) in seq_loads.iter().zip(loads) {
            assert_eq!(a.contacts, b.contacts, "{}", kind.name());
            assert!(
                (a.force - b.force).length() <= 1e-3 * a.force.length().max(weight),
                "{}: {a:?} vs {b:?}",
                kind.name()
            );
        }
    }
    // A servo lid that holds a quarter of the bed's weight on it: it
    // closes at up to 5 cm/s (these soft spheres give way by 2 cm before
    // they push back with that), then at 2 mm/s per newton short of the
    // target, and settles where the bed pushes back with it (1 %).
    let target = 0.25 * weight;
    let servo = format!(
        "shape = 'plane'\npoint = [0, {lid_at}, 0]\nnormal = [0, -1, 0]\n\
         servo = {{ force = {target}, max_speed = 0.05, gain = 0.002 }}"
    );
    let held = with_walls(p, &[&block, &servo]);
    let mut settled_under_servo = None;
    for kind in CPU {
        let mut e = kind.build(None, &held, &settled).unwrap();
        e.run(12_000).unwrap();
        run_until_still(e.as_mut(), 1, 1e-3 * target, 30);
        let lid = e.wall_loads()[1];
        assert!(
            (lid.force.y - target).abs() <= 0.01 * target,
            "{}: the servo lid holds {} N, its target is {target} N",
            kind.name(),
            lid.force.y
        );
        // And the box carries the weight and the lid's push.
        let floor = e.wall_loads()[0].force.y;
        assert!(
            (floor + weight + target).abs() <= 0.01 * (weight + target),
            "{floor}"
        );
        if settled_under_servo.is_none() {
            let state = e.read_state().unwrap();
            let history = e.read_history().unwrap();
            settled_under_servo = Some((state, history, e.resume_data().unwrap()));
        }
    }
    // gpu-grid's servo beside cpu-seq's, from cpu-seq's settled bed with
    // the target raised by a fifth: the lid moves down to the new target
    // (2.4 mm) in the same way on both. (Servo-to-rest from
    // the start takes ~15,000 steps, 40 s of lavapipe; this 2000.)
    let (state, history, resume) = settled_under_servo.unwrap();
    let before = resume.servos.as_ref().unwrap().shift[1];
    let mut raised = with_walls(
        p,
        &[
            &block,
            &servo.replace(
                &format!("force = {target}"),
                &format!("force = {}", 1.2 * target),
            ),
        ],
    );
    raised.servos.clone_from(&resume.servos);
    let pushed: Vec<_> = [EngineKind::CpuSeq, EngineKind::GpuGrid]
        .iter()
        .map(|kind| {
            let mut e = kind
                .resume(Some(&ctx), raised.clone(), &state, Some(&history), &resume)
                .unwrap();
            e.run(2000).unwrap();
            (
                e.read_state().unwrap(),
                e.servos().unwrap(),
                e.wall_loads()[1],
            )
        })
        .collect();
    let (seq, seq_servo, seq_lid) = &pushed[0];
    let (gpu, gpu_servo, gpu_lid) = &pushed[1];
    assert!(
        seq_servo.shift[1] - before > 1e-3,
        "the raised target moved the lid on: {before} m to {} m",
        seq_servo.shift[1]
    );
    let (a, b) = (seq_servo.shift[1] - before, gpu_servo.shift[1] - before);
    assert!(
        (a - b).abs() <= 0.02 * a,
        "the lid moved {a} m on cpu-seq, {b} m on gpu-grid"
    );
    assert!(
        (seq_lid.force.y - gpu_lid.force.y).abs() <= 0.01 * target,
        "{seq_lid:?} vs {gpu_lid:?}"
    );
    let c = compare_states(seq, gpu, Tolerance::for_response(2000, Response::Dem));
    assert!(
        c.agrees(),
        "cpu-seq and gpu-grid under the raised servo: {c:?}"
    );
}

#[test]
fn a_hopper_holds_its_spheres_until_its_gate_opens_and_gpu_brute_refuses_walls() {
    // A cone narrowing to an 8 cm orifice, closed by a gate (a block
    // below it) until t = 0.1 s: the spheres rest on the gate, then fall
    // through. On every engine that takes walls.
    let p = SimParams {
        ground_height: -1e3,
        dt: 1e-4,
        ..common::full_model(5)
    };
    let cone = "shape = 'cone'\ncentre = [0, 0, 0]\naxis = [0, 1, 0]\nradii = [0.04, 0.3]\n\
                span = [0, 0.4]\ncaps = false";
    let gate = "name = 'gate'\nshape = 'block'\nside = 'out'\nlo = [-0.1, -0.1, -0.1]\n\
                hi = [0.1, 0, 0.1]\nuntil = 0.1";
    let physics = with_walls(p, &[cone, gate]);
    let mut s = ParticleState::default();
    for k in 0..6 {
        let c = Vec3::new(0.0, 0.02 + 0.05 * k as f32, 0.0);
        s.positions.push(c.extend(0.015));
        s.velocities
            .push(Vec4::new(0.0, 0.0, 0.0, p.mass_of(0.015)));
        s.omegas.push(Vec4::ZERO);
        s.colours.push(Vec4::ONE);
    }
    let ctx = common::gpu();
    for kind in WALLED {
        let mut e = kind.build(Some(&ctx), &physics, &s).unwrap();
        e.run(900).unwrap();
        let held = e.read_state().unwrap();
        assert!(
            held.positions.iter().all(|q| q.y > 0.0),
            "{}: held",
            kind.name()
        );
        assert!(e.wall_loads()[1].contacts >= 1);
        e.run(3000).unwrap();
        let gone = e.read_state().unwrap();
        let below = gone.positions.iter().filter(|q| q.y < -0.05).count();
        assert!(below >= 4, "{}: {below} of 6 fell through", kind.name());
        assert_eq!(e.wall_loads()[1].contacts, 0);
    }
    let e = EngineKind::GpuBrute.build(Some(&ctx), &physics, &s);
    let msg = e.err().expect("refused").to_string();
    assert!(msg.contains("gpu-brute takes no walls"), "{msg}");
}

#[test]
fn run_writes_each_walls_forces_and_refuses_what_walls_cannot_do_yet() {
    let dir = tempfile::tempdir().unwrap();
    let case = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/src/cases/drum.toml");
    let case = case.to_str().unwrap();
    let o = common::jostle(
        dir.path(),
        &[
            "run",
            case,
            "-n",
            "150",
            "-s",
            "400",
            "--wall-forces",
            "f.csv",
            "--wall-forces-every",
            "100",
            "--out",
            "end.csv",
            "-q",
        ],
    );
    let (out, err) = common::text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(out.contains("wall         drum: force ("), "{out}");
    let csv = std::fs::read_to_string(dir.path().join("f.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(
        rows[0],
        "step,time,wall,fx,fy,fz,tx,ty,tz,about_x,about_y,about_z,contacts"
    );
    assert_eq!(rows.len(), 1 + 4, "{csv}");
    for (k, row) in rows[1..].iter().enumerate() {
        let f: Vec<&str> = row.split(',').collect();
        assert_eq!(f[0], ((k + 1) * 100).to_string());
        assert_eq!(f[2], "drum");
        let t: f64 = f[1].parse().unwrap();
        assert!((t - (k + 1) as f64 * 100.0 * 2e-5).abs() < 1e-9, "{row}");
        assert_eq!(&f[9..12], &["0", "0.105", "0"]);
    }
    // What walls refuse, each in one line.
    let cases: [(&[&str], &str); 3] = [
        (&["--engine", "gpu-brute"], "gpu-brute takes no walls"),
        (&["--wall-forces-every", "0"], "at least 1"),
        (&["--response", "none"], "need the dem response"),
    ];
    for (extra, want) in cases {
        let mut args = vec![
            "run",
            case,
            "-n",
            "50",
            "-s",
            "10",
            "--wall-forces",
            "g.csv",
        ];
        args.extend_from_slice(extra);
        common::assert_error(&common::jostle(dir.path(), &args), 2, want);
    }
    let o = common::jostle(
        dir.path(),
        &["run", "-n", "50", "-s", "10", "--wall-forces", "g.csv"],
    );
    common::assert_error(&o, 2, "--wall-forces needs walls");
    std::fs::write(
        dir.path().join("bad.toml"),
        "[model]\nresponse = 'dem'\n[[walls]]\nname = 'lid'\nshape = 'plane'\npoint = [0, 1, 0]\n",
    )
    .unwrap();
    let o = common::jostle(dir.path(), &["run", "bad.toml", "-n", "50", "-s", "10"]);
    common::assert_error(&o, 2, "[[walls]] 1 (lid): a plane needs normal");
    assert!(!dir.path().join("g.csv").exists());
    // A start with a sphere through a wall: refused, or that sphere
    // removed.
    std::fs::write(
        dir.path().join("three.csv"),
        "x,y,z,r\n0,0.5,0,0.05\n0,1.0,0,0.05\n0.3,1.5,0,0.05\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("floor.toml"),
        "[model]\nresponse = 'dem'\n[[walls]]\nname = 'floor'\nshape = 'plane'\n\
         point = [0, 0.9, 0]\nnormal = [0, 1, 0]\n",
    )
    .unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["run", "floor.toml", "--init", "three.csv", "-s", "5", "-q"];
        args.extend_from_slice(extra);
        common::jostle(dir.path(), &args)
    };
    common::assert_error(
        &run(&[]),
        2,
        "1 sphere starts overlapping a wall by more than a tenth",
    );
    let o = run(&["--wall-overlaps", "remove", "--out", "kept.csv"]);
    let (out, err) = common::text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        err.contains("removed 1 of 3 spheres") && err.contains("into floor"),
        "{err}"
    );
    let kept = std::fs::read_to_string(dir.path().join("kept.csv")).unwrap();
    assert_eq!(kept.lines().count(), 1 + 2, "{kept}");
}

#[test]
fn the_engines_agree_in_a_drum_that_turns_and_shakes() {
    // 300 spheres tumbling in a capped drum that turns about its axis and
    // wiggles sideways (its surface moves, so cpu-grid must rebuild its
    // lists and re-mark the spheres near it as the drum goes): every
    // engine gives the same spheres and the same loads, analytic and
    // meshed.
    let p = SimParams {
        ground_height: -1e3,
        dt: 1e-4,
        ..common::full_model(13)
    };
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("geometry-drum"));
    let mut start = common::dense_heap(&mut rng, 300, &p, 2.3);
    // Centre the block on the drum's axis.
    centre_on_origin(&mut start);
    let drum = "shape = 'cylinder'\ncentre = [0, 0, 0]\naxis = [0, 0, 1]\nradius = 0.6\n\
                span = [-0.4, 0.4]\nrotate = { axis = [0, 0, 1], omega = 3.0 }\n\
                wiggle = { amplitude = [0.03, 0, 0], period = 0.05 }";
    // The same drum as a mesh: 96 facets round, 8 rows along, capped.
    let dir = tempfile::tempdir().unwrap();
    let tris = jostle::sim::geometry::mesh_shapes::frustum(-0.4, 0.4, 0.6, 0.6, 96, 8, true);
    let meshed = mesh_entry(
        dir.path(),
        "drum",
        &tris,
        "rotate = { axis = [0, 0, 1], omega = 3.0 }
         wiggle = { amplitude = [0.03, 0, 0], period = 0.05 }",
    );
    let ctx = common::gpu();
    for (what, wall) in [("analytic", drum), ("mesh", meshed.as_str())] {
        let physics = with_walls(p, &[wall]);
        assert!(physics.walls.overlapping(&start, 0.0).is_empty());
        let steps = 2500;
        let kinds = WALLED;
        let mut runs: Vec<_> = kinds
            .iter()
            .map(|k| {
                let mut e = k.build(Some(&ctx), &physics, &start).unwrap();
                e.run(steps).unwrap();
                (e.read_state().unwrap(), e.wall_loads())
            })
            .collect();
        let (seq, seq_loads) = runs.remove(0);
        assert!(
            seq_loads[0].contacts > 10,
            "the {what} drum holds them: {:?}",
            seq_loads[0]
        );
        for (kind, (other, loads)) in kinds[1..].iter().zip(&runs) {
            let name = kind.name();
            let c = compare_states(&seq, other, Tolerance::for_response(steps, Response::Dem));
            assert!(c.agrees(), "cpu-seq and {name} in the {what} drum: {c:?}");
            assert_eq!(seq_loads[0].contacts, loads[0].contacts, "{name}");
            let (a, b) = (seq_loads[0].force, loads[0].force);
            assert!(
                (a - b).length() <= 1e-3 * a.length(),
                "{what}, {name}: {a} vs {b}"
            );
        }
    }
}

#[test]
fn a_lid_coming_down_on_a_sphere_at_rest_reaches_it_on_every_engine() {
    let ctx = common::gpu();
    // A sphere at rest on a floor never moves enough to make cpu-grid
    // rebuild its lists; the lid, starting 1 cm (2.5 skins) above it at
    // 10 cm/s, must make it rebuild and mark the sphere as near the lid
    // before it arrives, or it would pass through. Both engines: the same
    // squeeze, the lid's push on the sphere within 0.1 %.
    let p = SimParams {
        ground_height: -1e3,
        ..common::full_model(17)
    };
    let r = 0.04;
    let e_star = p.youngs / (1.0 - p.poisson * p.poisson);
    let delta = (p.mass_of(r) * 9.81 / (4.0 / 3.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let start = one(
        &p,
        Vec3::new(0.0, r - delta, 0.0),
        r,
        Vec3::ZERO,
        Vec3::ZERO,
    );
    let floor = "shape = 'plane'\npoint = [0, 0, 0]\nnormal = [0, 1, 0]";
    let lid = format!(
        "shape = 'plane'\npoint = [0, {}, 0]\nnormal = [0, -1, 0]\nvelocity = [0, -0.1, 0]",
        2.0 * r - delta + 0.01
    );
    let physics = with_walls(p, &[floor, &lid]);
    let mut pushes = Vec::new();
    for kind in WALLED {
        let mut e = kind.build(Some(&ctx), &physics, &start).unwrap();
        e.run(1500).unwrap();
        let s = e.read_state().unwrap();
        let l = e.wall_loads()[1];
        assert_eq!(l.contacts, 1, "{}: the lid reached the sphere", kind.name());
        assert!(s.positions[0].y < r - delta, "{}: squeezed", kind.name());
        pushes.push(l.force.y);
    }
    assert!(pushes[0] > 1.0, "{pushes:?}");
    assert!(
        (pushes[0] - pushes[1]).abs() <= 1e-3 * pushes[0],
        "{pushes:?}"
    );
}

/// A `[[walls]]` entry for a mesh of `triangles`, written as an STL into
/// `dir` under `name`, with the TOML `extra` keys.
fn mesh_entry(dir: &std::path::Path, name: &str, triangles: &[[Vec3; 3]], extra: &str) -> String {
    let path = dir.join(format!("{name}.stl"));
    jostle::io::mesh_file::write_stl(&path, triangles).unwrap();
    format!(
        "name = '{name}'\nshape = 'mesh'\nfile = '{}'\n{extra}",
        path.display()
    )
}

#[test]
fn a_triangulated_floor_is_the_plane_whether_its_triangles_are_small_or_large() {
    // The thrown, spinning sphere of the plane test above, and a sphere at
    // rest on a belt: on a mesh floor of 2 cm triangles (a fifth of the
    // sphere's radius: its contact moves over hundreds of them, across
    // edges and six-triangle corners) and of two 2 m triangles, as on the
    // analytic plane, within 1 % (of the value, or of the speed the run
    // has: 1 m/s).
    let dir = tempfile::tempdir().unwrap();
    let p = SimParams {
        ground_height: -1e3,
        rolling_friction: 0.0,
        tangential_damping: 100.0,
        ..common::full_model(7)
    };
    let r = 0.1;
    let thrown = one(
        &p,
        Vec3::new(0.0, 0.12, 0.0),
        r,
        Vec3::new(0.8, -0.5, 0.3),
        Vec3::new(0.0, 4.0, -9.0),
    );
    let e_star = p.youngs / (1.0 - p.poisson * p.poisson);
    let delta = (p.mass_of(r) * 9.81 / (4.0 / 3.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let resting = one(
        &p,
        Vec3::new(0.0, r - delta, 0.0),
        r,
        Vec3::ZERO,
        Vec3::ZERO,
    );
    let plane = "shape = 'plane'\npoint = [0, 0, 0]\nnormal = [0, 1, 0]";
    let belt = "velocity = [1, 0, 0]";
    let fine = jostle::sim::geometry::mesh_shapes::grid_square([-1.0, -1.0], [1.0, 1.0], 0.0, 100);
    let coarse = jostle::sim::geometry::mesh_shapes::grid_square([-1.0, -1.0], [1.0, 1.0], 0.0, 1);
    for (name, tris) in [("fine", &fine), ("coarse", &coarse)] {
        for (start, moving, steps) in [(&thrown, "", 3000), (&resting, belt, 2400)] {
            let analytic = with_walls(p, &[&format!("{plane}\n{moving}")]);
            let mesh = with_walls(p, &[&mesh_entry(dir.path(), name, tris, moving)]);
            for kind in CPU {
                let mut a = kind.build(None, &analytic, start).unwrap();
                let mut m = kind.build(None, &mesh, start).unwrap();
                let mut most = 0;
                for _ in 0..steps / 100 {
                    a.run(100).unwrap();
                    m.run(100).unwrap();
                    most = most.max(m.wall_loads()[0].contacts);
                }
                assert_eq!(most, 1, "{name}, {}: one contact at most", kind.name());
                let (a, m) = (a.read_state().unwrap(), m.read_state().unwrap());
                for (x, y, what) in [
                    (
                        a.positions[0].truncate(),
                        m.positions[0].truncate(),
                        "position",
                    ),
                    (
                        a.velocities[0].truncate(),
                        m.velocities[0].truncate(),
                        "velocity",
                    ),
                    (
                        a.omegas[0].truncate() * r,
                        m.omegas[0].truncate() * r,
                        "spin × r",
                    ),
                ] {
                    assert!(
                        (x - y).length() <= 0.01 * x.length().max(0.1),
                        "{name} mesh{moving}, {}: {what} {y}, {x} on the plane",
                        kind.name()
                    );
                }
                assert!(
                    a.velocities[0].x.abs() > 0.2,
                    "it moved: {:?}",
                    a.velocities[0]
                );
            }
        }
    }
}

#[test]
fn a_sphere_on_a_corner_of_six_triangles_rests_on_one_contact() {
    let ctx = common::gpu();
    // A sphere at rest on the centre of a hexagon of six triangles, and
    // others on an edge and on a face of it: each sits at its Hertz
    // overlap against one contact (six would hold it higher, at 6^(-2/3)
    // of it), and the mesh carries their weight (1 %).
    let dir = tempfile::tempdir().unwrap();
    let p = SimParams {
        ground_height: -1e3,
        ..common::full_model(5)
    };
    let r = 0.05;
    let m = p.mass_of(r);
    let e_star = p.youngs / (1.0 - p.poisson * p.poisson);
    let delta = (m * 9.81 / (4.0 / 3.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let hexagon = mesh_entry(
        dir.path(),
        "hexagon",
        &jostle::sim::geometry::mesh_shapes::hexagon(0.1),
        "",
    );
    let physics = with_walls(p, &[&hexagon]);
    for at in [
        Vec3::ZERO,
        Vec3::new(0.03, 0.0, 0.0),
        Vec3::new(0.04, 0.0, -0.01),
    ] {
        let start = one(&p, at + Vec3::Y * (r - delta), r, Vec3::ZERO, Vec3::ZERO);
        // gpu-grid on the corner, the hardest (its memory on lavapipe grows
        // with every step it runs).
        let kinds: &[EngineKind] = if at == Vec3::ZERO { &WALLED } else { &CPU };
        for &kind in kinds {
            let mut e = kind.build(Some(&ctx), &physics, &start).unwrap();
            e.run(3000).unwrap();
            let s = e.read_state().unwrap();
            let sunk = r - s.positions[0].y;
            assert!(
                (sunk - delta).abs() <= 0.01 * delta,
                "{}, at {at}: overlap {sunk}, Hertz {delta}",
                kind.name()
            );
            let l = e.wall_loads()[0];
            let weight = f64::from(m) * 9.81;
            assert_eq!(l.contacts, 1, "{}, at {at}", kind.name());
            assert!((l.force.y + weight).abs() <= 0.01 * weight, "{l:?}");
        }
    }
}

#[test]
fn spheres_on_a_triangulated_incline_do_not_creep() {
    // A 20° incline (μ = 0.5 > tan 20°, rolling resistance 0.6 > tan 20°)
    // made of triangles a third of a sphere's radius: spheres set down on
    // a face, across an edge and on a corner hold still, as on the
    // analytic plane: from 0.3 s to 2.3 s they move less than 10⁻³ r.
    // Their tangential and rolling springs load as they settle and then
    // hold; the contact keeps one history id over the whole flat mesh (a
    // unit test in sim/geometry/mesh.rs checks the id is the same
    // anywhere on a grid), so a sphere over an edge or a corner holds as
    // one on a face does.
    let dir = tempfile::tempdir().unwrap();
    // Normal damping both ways (as the bed above), so that they come to
    // rest on the incline within the first 0.3 s.
    let p = SimParams {
        ground_height: -1e3,
        rolling_friction: 0.6,
        damping: 40.0,
        damping_mode: 1,
        ..common::full_model(21)
    };
    let r = 0.03;
    let e_star = p.youngs / (1.0 - p.poisson * p.poisson);
    let load = p.mass_of(r) * 9.81 * 20f32.to_radians().cos();
    let delta = (load / (4.0 / 3.0 * e_star * r.sqrt())).powf(2.0 / 3.0);
    let cell = 0.01;
    let n = 40;
    let half = cell * n as f32 / 2.0;
    let tris =
        jostle::sim::geometry::mesh_shapes::grid_square([-half, -half], [half, half], 0.0, n);
    let incline = mesh_entry(
        dir.path(),
        "incline",
        &tris,
        "orient = { axis = [0, 0, 1], degrees = 20 }",
    );
    let turn = Quat::from_rotation_z(20f32.to_radians());
    let normal = turn * Vec3::Y;
    let plane = format!(
        "shape = 'plane'\npoint = [0, 0, 0]\nnormal = [{}, {}, {}]",
        normal.x, normal.y, normal.z
    );
    // On a face, across an edge, on a corner (in the incline's frame),
    // 3 r apart, at their Hertz overlap.
    let spots = [
        Vec3::new(-0.093, 0.0, -0.0965),
        Vec3::new(0.0, 0.0, -0.0032),
        Vec3::new(0.1, 0.0, 0.1),
    ];
    let start = ParticleState {
        positions: spots
            .iter()
            .map(|s| (turn * (*s + Vec3::Y * (r - delta))).extend(r))
            .collect(),
        velocities: vec![Vec3::ZERO.extend(p.mass_of(r)); 3],
        omegas: vec![Vec4::ZERO; 3],
        colours: vec![Vec4::ONE; 3],
    };
    for (what, wall) in [("mesh", &incline), ("plane", &plane)] {
        let physics = with_walls(p, &[wall]);
        for kind in CPU {
            let mut e = kind.build(None, &physics, &start).unwrap();
            e.run(3000).unwrap();
            let before = e.read_state().unwrap();
            e.run(20_000).unwrap();
            let after = e.read_state().unwrap();
            for (k, (a, b)) in before.positions.iter().zip(&after.positions).enumerate() {
                let moved = (b.truncate() - a.truncate()).length();
                assert!(
                    moved < 1e-3 * r,
                    "{what}, {}: sphere {k} crept {:.2e} r",
                    kind.name(),
                    moved / r
                );
            }
        }
    }
}

#[test]
fn a_case_files_mesh_is_read_beside_it_and_broken_meshes_are_named() {
    // A case whose mesh (relative to the case file) is a funnel: a cone
    // of 24 facets, open at the bottom, about the default block of
    // spheres (those it cuts through removed); it runs, and the mesh's
    // force is written. Then what is wrong with a
    // mesh, each in one line naming the file.
    let dir = tempfile::tempdir().unwrap();
    let cases = dir.path().join("cases");
    std::fs::create_dir(&cases).unwrap();
    let funnel = jostle::sim::geometry::mesh_shapes::frustum(0.0, 0.3, 0.06, 0.25, 24, 2, false);
    jostle::io::mesh_file::write_stl(&cases.join("funnel.stl"), &funnel).unwrap();
    let case = "[model]\nresponse = 'dem'\n[[walls]]\nname = 'funnel'\nshape = 'mesh'\n\
                file = 'funnel.stl'\norient = { axis = [1, 0, 0], degrees = -90 }\n\
                translate = [0, 0.3, 0]\n";
    std::fs::write(cases.join("funnel.toml"), case).unwrap();
    let o = common::jostle(
        dir.path(),
        &[
            "run",
            "cases/funnel.toml",
            "-n",
            "40",
            "-s",
            "200",
            "--wall-forces",
            "f.csv",
            "--wall-overlaps",
            "remove",
            "-q",
        ],
    );
    let (out, err) = common::text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(err.contains("into funnel"), "{err}");
    assert!(out.contains(" funnel: force ("), "{out}");
    assert!(dir.path().join("f.csv").exists());
    let bad = |name: &str, bytes: &[u8], want: &str| {
        std::fs::write(cases.join(name), bytes).unwrap();
        std::fs::write(cases.join("bad.toml"), case.replace("funnel.stl", name)).unwrap();
        let o = common::jostle(
            dir.path(),
            &["run", "cases/bad.toml", "-n", "10", "-s", "5"],
        );
        common::assert_error(&o, 2, want);
        let (_, err) = common::text(&o);
        assert!(err.contains(name) && err.lines().count() <= 2, "{err}");
    };
    let mut cut = std::fs::read(cases.join("funnel.stl")).unwrap();
    cut.truncate(cut.len() - 7);
    bad(
        "cut.stl",
        &cut,
        "header says 96 triangles (4884 bytes) but the file has 4877",
    );
    bad(
        "holes.obj",
        b"v 0 0 0\nv 1 0 0\nf 1 2 9\n",
        "index out of bounds",
    );
    bad(
        "nan.obj",
        b"v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n",
        "triangle 1 has a corner that is not a finite",
    );
    bad("empty.stl", b"", "0 bytes: too short for a binary STL");
    bad("points.obj", b"v 0 0 0\nv 1 0 0\n", "has no triangles");
    // A zero-area triangle is left out, with a warning that counts it.
    let mut obj = String::new();
    for t in &funnel {
        for v in t {
            obj += &format!("v {} {} {}\n", v.x, v.y, v.z);
        }
    }
    obj += "v 0 0 0\nv 1 0 0\nv 2 0 0\n";
    for k in 0..=funnel.len() {
        obj += &format!("f {} {} {}\n", 3 * k + 1, 3 * k + 2, 3 * k + 3);
    }
    std::fs::write(cases.join("flat.obj"), obj).unwrap();
    std::fs::write(
        cases.join("flat.toml"),
        case.replace("funnel.stl", "flat.obj"),
    )
    .unwrap();
    let o = common::jostle(
        dir.path(),
        &[
            "run",
            "cases/flat.toml",
            "-n",
            "10",
            "-s",
            "5",
            "--wall-overlaps",
            "remove",
        ],
    );
    let (out, err) = common::text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        err.contains("wall funnel: 1 zero-area triangles of its mesh are left out"),
        "{err}"
    );
    std::fs::write(
        cases.join("side.toml"),
        case.replace("shape = 'mesh'", "shape = 'mesh'\nside = 'in'"),
    )
    .unwrap();
    let o = common::jostle(
        dir.path(),
        &["run", "cases/side.toml", "-n", "10", "-s", "5"],
    );
    common::assert_error(&o, 2, "a mesh has no side");
}

#[test]
fn falling_spheres_leave_through_an_outlet_when_free_fall_says_on_every_engine() {
    // A column of spheres 0.16 m apart falling freely (nothing touches):
    // an outlet below y = 0 looked at every 10 steps takes, at each look,
    // exactly those whose free fall (the integrator's: y₀ − g·dt²·n(n+1)/2
    // after n steps) has crossed it, with their mass; with an inlet they
    // come back in at rest and N stays. On every engine (outlets need no
    // wall: the GPU engines run them too).
    // A long step: nothing touches, and the GPU engines on a CPU driver
    // take their time.
    let p = SimParams {
        ground_height: -1e3,
        dt: 1e-3,
        ..common::full_model(19)
    };
    let n = 24;
    let start = ParticleState {
        positions: (0..n)
            .map(|k| Vec4::new(0.0, 0.1 + 0.16 * k as f32, 0.0, 0.05 + 0.001 * k as f32))
            .collect(),
        velocities: (0..n)
            .map(|k| Vec3::ZERO.extend(p.mass_of(0.05 + 0.001 * k as f32)))
            .collect(),
        omegas: vec![Vec4::ZERO; n],
        colours: vec![Vec4::ONE; n],
    };
    let below = "shape = 'plane'\npoint = [0, 0, 0]\nnormal = [0, -1, 0]";
    let with_inlet = format!("{below}\nreinsert = {{ lo = [5, 0, -1], hi = [7, 20, 1] }}");
    let outlet = |t: &str| {
        toml::from_str::<jostle::sim::geometry::OutletSpec>(t)
            .unwrap()
            .outlet(0)
            .unwrap()
    };
    let (every, looks) = (10u32, 60u32);
    let dt = f64::from(p.dt);
    let fallen = |steps: u64| {
        let drop = 9.81 * dt * dt * (steps * (steps + 1)) as f64 / 2.0;
        start
            .positions
            .iter()
            .filter(|q| f64::from(q.y) - drop < 0.0)
            .count()
    };
    let gpu = common::gpu();
    for kind in EngineKind::ALL {
        for (text, back) in [(below, false), (with_inlet.as_str(), true)] {
            let inner = kind.build(Some(&gpu), p, &start).unwrap();
            let mut e = jostle::engines::OutletEngine::new(
                kind,
                Some(&gpu),
                Physics::single(p),
                inner,
                vec![outlet(text)],
                every,
            )
            .unwrap();
            e.run(every * looks).unwrap();
            let mut total = 0;
            for (k, l) in e.looks().iter().enumerate() {
                assert_eq!(l.step, u64::from(every) * (k as u64 + 1));
                let t = l.tallies[0];
                let want = fallen(l.step) - total;
                assert_eq!(t.count as usize, want, "{}: look {k}", kind.name());
                assert_eq!(t.reinserted, if back { t.count } else { 0 });
                total += want;
            }
            assert!(total > 5 && total < n, "{total} of {n} fell through");
            let s = e.read_state().unwrap();
            if back {
                assert_eq!(s.len(), n, "{}", kind.name());
                let put = s.positions.iter().filter(|q| q.x > 4.0).count();
                assert_eq!(put, total);
            } else {
                assert_eq!(s.len(), n - total, "{}", kind.name());
                // The lowest, which went first, were the lightest: the
                // mass counted is theirs.
                let mass: f64 = e.looks().iter().map(|l| l.tallies[0].mass).sum();
                let want: f64 = start.velocities[..total]
                    .iter()
                    .map(|v| f64::from(v.w))
                    .sum();
                assert!((mass - want).abs() <= 1e-9 * want, "{mass} {want}");
            }
        }
    }
}

#[test]
fn run_logs_what_leaves_through_its_outlets_and_refuses_what_they_cannot_do() {
    // The default scene's spheres fall onto the ground into a thin outlet
    // over it (every 20 steps); what the log counts is what the final
    // state lacks, and the summary gives the totals.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("out.toml"),
        "[model]\nresponse = 'dem'\n[[outlets]]\nname = 'floor'\nshape = 'block'\n\
         lo = [-10, -1, -10]\nhi = [10, 0.2, 10]\n",
    )
    .unwrap();
    let o = common::jostle(
        dir.path(),
        &[
            "run",
            "out.toml",
            "-n",
            "60",
            "-s",
            "3000",
            "--outlet-log",
            "left.csv",
            "--outlet-every",
            "20",
            "--out",
            "end.csv",
            "-q",
        ],
    );
    let (out, err) = common::text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let log = std::fs::read_to_string(dir.path().join("left.csv")).unwrap();
    let rows: Vec<Vec<&str>> = log
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(
        log.lines().next(),
        Some("step,time,outlet,removed,mass,reinserted")
    );
    assert_eq!(rows.len(), 3000 / 20);
    let left: u32 = rows.iter().map(|r| r[3].parse::<u32>().unwrap()).sum();
    let kept = std::fs::read_to_string(dir.path().join("end.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(
        left > 0 && left as usize + kept == 60,
        "{left} left, {kept} kept"
    );
    assert!(rows.iter().all(|r| r[2] == "floor" && r[5] == "0"));
    assert!(
        out.contains(&format!("floor: {left} spheres left (")) && out.contains("0 put back in"),
        "{out}"
    );
    // What outlets refuse.
    let o = common::jostle(
        dir.path(),
        &["run", "-n", "20", "-s", "10", "--outlet-log", "x.csv"],
    );
    common::assert_error(&o, 2, "--outlet-log needs outlets");
    let o = common::jostle(
        dir.path(),
        &["run", "out.toml", "-n", "20", "-s", "10", "--scene", "pour"],
    );
    common::assert_error(&o, 2, "outlets do not go with the pour scene");
    std::fs::write(
        dir.path().join("bad.toml"),
        "[model]\nresponse = 'dem'\n[[outlets]]\nshape = 'cone'\n",
    )
    .unwrap();
    let o = common::jostle(dir.path(), &["run", "bad.toml", "-n", "20", "-s", "10"]);
    common::assert_error(&o, 2, "[[outlets]] 1 (outlet 1): unknown shape cone");
}

#[test]
fn run_draws_its_walls_beside_its_frames_where_they_are_then() {
    use jostle::io::vtk::{read_pvd, read_surface_vtp};
    let dir = tempfile::tempdir().unwrap();
    let case = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/src/cases/drum.toml");
    let case = case.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["run", case, "-n", "40", "-s", "400", "-q"];
        args.extend_from_slice(extra);
        common::jostle(dir.path(), &args)
    };
    // A trajectory: the drum beside it, a surface a frame, turned by ω·t
    // about its axis (once every 4 s).
    let o = run(&["--save-every", "200", "--out", "d.pvd"]);
    let (out, err) = common::text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        out.contains("d-walls.pvd (3 surfaces, one a frame)"),
        "{out}"
    );
    let series = read_pvd(&dir.path().join("d-walls.pvd")).unwrap();
    assert_eq!(series.len(), 3);
    let (first, _) = read_surface_vtp(&series[0].file).unwrap();
    assert!(first.triangles.len() > 100 && first.wall.iter().all(|&w| w == 0));
    let centre = Vec3::new(0.0, 0.105, 0.0);
    for (k, entry) in series.iter().enumerate() {
        let (s, time) = read_surface_vtp(&entry.file).unwrap();
        let t = k as f64 * 200.0 * 2e-5;
        // dt is an f32: 2e-5 to 1e-8.
        assert!((time.unwrap() - t).abs() < 1e-9 && (entry.time - t).abs() < 1e-9);
        let turn = Quat::from_rotation_z((std::f64::consts::TAU / 4.0 * t) as f32);
        assert_eq!(s.triangles, first.triangles);
        for (p, p0) in s.points.iter().zip(&first.points) {
            let want = turn * (*p0 - centre) + centre;
            assert!((*p - want).length() < 1e-6, "frame {k}: {p} vs {want}");
            let r = (*p - centre).truncate().length();
            assert!(r <= 0.1 + 1e-6 && p.z.abs() <= 0.03 + 1e-6, "{p}");
        }
    }
    // `render` draws them beside the trajectory by default: the picture
    // differs from the one without them (`--wall-surfaces none`).
    let render = |extra: &[&str]| {
        let mut args = vec![
            "render", "d.pvd", "--frame", "2", "--width", "160", "--height", "120",
        ];
        args.extend_from_slice(extra);
        common::jostle(dir.path(), &args)
    };
    let o = render(&["-o", "with.png"]);
    let (out, err) = common::text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(err.contains("drawing the walls of d-walls.pvd"), "{err}");
    let o = render(&["-o", "without.png", "--wall-surfaces", "none"]);
    assert!(o.status.success(), "{}", common::text(&o).1);
    let (a, b) = (
        image::open(dir.path().join("with.png")).unwrap().to_rgba8(),
        image::open(dir.path().join("without.png"))
            .unwrap()
            .to_rgba8(),
    );
    let changed = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert!(
        changed > 160 * 120 / 20,
        "the drum covers {changed} pixels only"
    );
    common::assert_error(&render(&["--wall-surfaces", "nope.pvd"]), 2, "no such file");
    // One frame: where the walls end. `none`: nothing.
    let o = run(&["--out", "end.vtp", "--walls-out", "w.vtp"]);
    assert!(o.status.success(), "{}", common::text(&o).1);
    let (_, time) = read_surface_vtp(&dir.path().join("w.vtp")).unwrap();
    assert!((time.unwrap() - 400.0 * 2e-5).abs() < 1e-9);
    let o = run(&["--out", "end2.vtp", "--walls-out", "none"]);
    assert!(o.status.success(), "{}", common::text(&o).1);
    assert!(!dir.path().join("end2-walls.vtp").exists());
    common::assert_error(&run(&["--walls-out", "w.stl"]), 2, "name it .pvd");
    let o = common::jostle(
        dir.path(),
        &["run", "-n", "9", "-s", "2", "--walls-out", "x.pvd"],
    );
    common::assert_error(&o, 2, "--walls-out needs walls");
    // A servo lid closing on nothing, at its top speed: drawn where it
    // has got to, 0.5 m/s × t below where it began.
    std::fs::write(
        dir.path().join("lid.toml"),
        "[model]\nresponse = 'dem'\n[[walls]]\nname = 'lid'\nshape = 'plane'\n\
         point = [0, 50, 0]\nnormal = [0, -1, 0]\nservo = { force = 1.0, max_speed = 0.5 }\n",
    )
    .unwrap();
    let o = common::jostle(
        dir.path(),
        &[
            "run",
            "lid.toml",
            "-n",
            "9",
            "-s",
            "1000",
            "--dt",
            "1e-4",
            "--save-every",
            "500",
            "--out",
            "lid.xyz",
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", common::text(&o).1);
    let series = read_pvd(&dir.path().join("lid-walls.pvd")).unwrap();
    for (k, entry) in series.iter().enumerate() {
        let (s, _) = read_surface_vtp(&entry.file).unwrap();
        let want = 50.0 - 0.5 * (k as f32 * 500.0 * 1e-4);
        assert_eq!(s.triangles.len(), 2);
        for p in &s.points {
            assert!(
                (p.y - want).abs() < 1e-4,
                "frame {k}: lid at {} not {want}",
                p.y
            );
        }
    }
}

#[test]
fn bench_drum_quick_times_the_bed_in_a_box_an_analytic_drum_and_a_meshed_one() {
    let dir = tempfile::tempdir().unwrap();
    let o = common::jostle(dir.path(), &["bench", "drum", "--quick", "-o", "d.csv"]);
    let (out, err) = common::text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let text = std::fs::read_to_string(dir.path().join("d.csv")).unwrap();
    let mut rows = csv::Reader::from_reader(text.as_bytes());
    let header = rows.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = rows.records().map(Result::unwrap).collect();
    let holders: Vec<&str> = rows.iter().map(|r| &r[col("holder")]).collect();
    assert_eq!(holders, ["periodic-box", "analytic-drum", "mesh-drum"]);
    for r in &rows {
        assert_eq!(&r[col("status")], "ok", "{r:?}");
        let rate: f64 = r[col("particle_steps_per_s")].parse().unwrap();
        let contacts: f64 = r[col("contacts_per_sphere")].parse().unwrap();
        assert!(rate > 0.0 && rate.is_finite(), "{r:?}");
        // A dense bed: about six contacts a sphere, in the drums too.
        assert!(contacts > 4.0, "{r:?}");
    }
    assert_eq!(&rows[0][col("cost_vs_box")], "1.000");
    let triangles: usize = rows[2][col("triangles")].parse().unwrap();
    assert!(triangles > 90_000, "{triangles}");
    assert!(out.contains("vs box"), "{out}");
    assert!(rows.iter().all(|r| &r[col("engine")] == "cpu-grid"));
    // On gpu-grid: the same three.
    let o = common::jostle(
        dir.path(),
        &["bench", "drum", "--quick", "-e", "gpu-grid", "-o", "g.csv"],
    );
    let (out, err) = common::text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let text = std::fs::read_to_string(dir.path().join("g.csv")).unwrap();
    let mut rows = csv::Reader::from_reader(text.as_bytes());
    let rows: Vec<csv::StringRecord> = rows.records().map(Result::unwrap).collect();
    let holders: Vec<&str> = rows.iter().map(|r| &r[col("holder")]).collect();
    assert_eq!(holders, ["periodic-box", "analytic-drum", "mesh-drum"]);
    for r in &rows {
        assert_eq!(&r[col("engine")], "gpu-grid");
        assert_eq!(&r[col("status")], "ok", "{r:?}");
        let contacts: f64 = r[col("contacts_per_sphere")].parse().unwrap();
        assert!(contacts > 4.0, "{r:?}");
    }
    common::assert_error(
        &common::jostle(dir.path(), &["bench", "drum", "--sizes", "10"]),
        2,
        "at least 64 spheres",
    );
    common::assert_error(
        &common::jostle(dir.path(), &["bench", "drum", "-e", "gpu-brute"]),
        2,
        "cpu-grid or gpu-grid",
    );
}

#[test]
fn walls_keep_their_loads_and_servos_through_the_rebuild_an_outlet_makes() {
    // A sphere resting on a shelf under a servo lid while another falls
    // through an outlet: at the look that removes it the engine is
    // rebuilt; the walls' loads are still the last step's and the lid goes
    // on from where it stands, as on the same shelf without the outlet
    // (bit for bit), not from the new engine's zeros and start.
    let p = SimParams {
        ground_height: -1e3,
        ..common::full_model(23)
    };
    let physics = with_walls(
        p,
        &[
            "name = 'shelf'\nshape = 'block'\nside = 'out'\nlo = [4, 0, -1]\nhi = [6, 1, 1]",
            // A servo lid closing on the shelf's sphere: it must go on
            // from where it stands through the rebuild.
            "name = 'lid'\nshape = 'plane'\npoint = [0, 1.12, 0]\nnormal = [0, -1, 0]\n\
             servo = { force = 0.5, max_speed = 0.5 }",
        ],
    );
    let r = 0.05;
    let start = ParticleState {
        positions: vec![
            Vec4::new(5.0, 1.0 + 0.999 * r, 0.0, r),
            Vec4::new(0.0, -0.001, 0.0, r),
        ],
        velocities: vec![Vec3::ZERO.extend(p.mass_of(r)); 2],
        omegas: vec![Vec4::ZERO; 2],
        colours: vec![Vec4::ONE; 2],
    };
    let outlet = toml::from_str::<jostle::sim::geometry::OutletSpec>(
        "shape = 'block'\nlo = [-1, -5, -1]\nhi = [1, 0, 1]",
    )
    .unwrap()
    .outlet(0)
    .unwrap();
    let every = 20;
    for kind in CPU {
        let mut plain = kind.build(None, physics.clone(), &start).unwrap();
        let inner = kind.build(None, physics.clone(), &start).unwrap();
        let mut e = jostle::engines::OutletEngine::new(
            kind,
            None,
            physics.clone(),
            inner,
            vec![outlet.clone()],
            every,
        )
        .unwrap();
        let (mut rebuilt, mut pressed) = (false, false);
        for _ in 0..40 {
            plain.run(every).unwrap();
            e.run(every).unwrap();
            let (want, got) = (plain.wall_loads(), e.wall_loads());
            assert_eq!(
                want[0].contacts,
                1,
                "{}: the shelf holds its sphere",
                kind.name()
            );
            assert_eq!(got, want, "{}", kind.name());
            assert_eq!(e.servos(), plain.servos(), "{}", kind.name());
            rebuilt |= e.len() == 1;
            pressed |= got[1].contacts > 0;
        }
        assert!(rebuilt, "{}: the falling sphere left", kind.name());
        // The lid came down onto the sphere and pressed it.
        let shift = e.servos().unwrap().shift[1];
        assert!(
            pressed && shift > 0.015,
            "{}: lid {shift} m down",
            kind.name()
        );
    }
}

#[test]
fn a_servo_lid_goes_on_closing_through_a_pours_rebuilds() {
    // A pour under a servo lid high above it: every batch rebuilds the
    // engine, and the lid, which meets nothing, closes at its top speed
    // throughout: drawn 0.5 m/s × t lower at every frame.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("pour.toml"),
        "[scene]\nkind = 'pour'\npour_rate = 200.0\n[model]\nresponse = 'dem'\n[[walls]]\nname = 'lid'\n\
         shape = 'plane'\npoint = [0, 30, 0]\nnormal = [0, -1, 0]\n\
         servo = { force = 1.0, max_speed = 0.5 }\n",
    )
    .unwrap();
    let o = common::jostle(
        dir.path(),
        &[
            "run",
            "pour.toml",
            "-n",
            "200",
            "-s",
            "20000",
            "--save-every",
            "5000",
            "--out",
            "p.xyz",
            "-q",
        ],
    );
    let (out, err) = common::text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let series = jostle::io::vtk::read_pvd(&dir.path().join("p-walls.pvd")).unwrap();
    assert_eq!(series.len(), 5);
    let grew = jostle::io::Trajectory::open(&dir.path().join("p.xyz"), None).unwrap();
    let (first, last) = (grew.read(0).unwrap(), grew.read(4).unwrap());
    assert!(last.len() > first.len(), "the pour inserted batches");
    for entry in &series {
        let (s, time) = jostle::io::vtk::read_surface_vtp(&entry.file).unwrap();
        let want = 30.0 - 0.5 * time.unwrap() as f32;
        for p in &s.points {
            assert!(
                (p.y - want).abs() < 1e-3,
                "t = {:?}: lid at {} not {want}",
                time,
                p.y
            );
        }
    }
}

#[test]
fn a_table_moves_and_turns_a_wall_as_its_rows_say_on_every_engine() {
    // A drum turned by a table's angle column (3 rad/s, two rows a second
    // apart, straight) and slid by its y column, against the same drum
    // with rotate and velocity: the same spheres on every engine.
    let dir = tempfile::tempdir().unwrap();
    let table = dir.path().join("turn.csv");
    std::fs::write(&table, "t,y,angle\n0,0,0\n1,0.02,3\n").unwrap();
    let p = SimParams {
        ground_height: -1e3,
        ..common::full_model(23)
    };
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("geometry-table"));
    let mut start = common::dense_heap(&mut rng, 120, &p, 2.3);
    centre_on_origin(&mut start);
    let drum = "shape = 'cylinder'\ncentre = [0, 0, 0]\naxis = [0, 0, 1]\nradius = 0.5\n\
                span = [-0.4, 0.4]\n";
    let by_table = format!(
        "{drum}table = {{ file = '{}', axis = [0, 0, 1] }}",
        table.display()
    );
    let by_keys =
        format!("{drum}rotate = {{ axis = [0, 0, 1], omega = 3.0 }}\nvelocity = [0, 0.02, 0]");
    let tabled = with_walls(p, &[&by_table]);
    let keyed = with_walls(p, &[&by_keys]);
    // The poses agree to f32 (the table's 0.02 and 3 are exact in f64).
    for t in [0.0, 0.013, 0.5] {
        let (a, b) = (tabled.walls.at(t)[0].pose, keyed.walls.at(t)[0].pose);
        assert!((a.offset - b.offset).length() < 1e-7, "{t}: {a:?} vs {b:?}");
        let turned = |q: Quat| q * Vec3::X;
        assert!((a.spin - b.spin).length() < 1e-6, "{t}: {a:?} vs {b:?}");
        assert!(
            (turned(a.rotation) - turned(b.rotation)).length() < 1e-6,
            "{t}"
        );
    }
    let ctx = common::gpu();
    // Long enough for the block to fall onto the drum and be dragged.
    let steps = 2500;
    for kind in WALLED {
        let mut a = kind.build(Some(&ctx), &tabled, &start).unwrap();
        let mut b = kind.build(Some(&ctx), &keyed, &start).unwrap();
        a.run(steps).unwrap();
        b.run(steps).unwrap();
        let (sa, sb) = (a.read_state().unwrap(), b.read_state().unwrap());
        let c = compare_states(&sb, &sa, Tolerance::for_response(steps, Response::Dem));
        assert!(c.agrees(), "{}: table vs keys: {c:?}", kind.name());
        let held = a.wall_loads()[0].contacts;
        assert!(held > 10, "{}: {held} contacts with the drum", kind.name());
    }
    // Bad tables and keys, each in one line naming the file.
    for (text, want) in [
        ("t,y\n0,0\n0,1\n", "times must increase"),
        ("t,angle\n0,0\n1,1\n", "give the axis"),
    ] {
        std::fs::write(&table, text).unwrap();
        let entry = format!("{drum}table = {{ file = '{}' }}", table.display());
        let e = toml::from_str::<WallSpec>(&entry)
            .unwrap()
            .wall(0)
            .unwrap_err();
        assert!(e.contains(want) && e.contains("turn.csv"), "{e}");
    }
    std::fs::write(&table, "t,angle\n0,0\n1,1\n").unwrap();
    let both = format!(
        "{by_keys}\ntable = {{ file = '{}', axis = [0, 0, 1] }}",
        table.display()
    );
    let e = toml::from_str::<WallSpec>(&both)
        .unwrap()
        .wall(0)
        .unwrap_err();
    assert!(e.contains("give one"), "{e}");
}

#[test]
fn a_case_files_table_is_read_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("lift.csv"), "t,y\n0,0\n0.01,0.001\n").unwrap();
    std::fs::write(
        dir.path().join("lift.toml"),
        "[model]\nresponse = 'dem'\n[[walls]]\nname = 'floor'\nshape = 'plane'\n\
         point = [0, 0, 0]\nnormal = [0, 1, 0]\ntable = { file = 'lift.csv' }\n",
    )
    .unwrap();
    let sub = dir.path().join("elsewhere");
    std::fs::create_dir(&sub).unwrap();
    let o = common::jostle(
        &sub,
        &[
            "run",
            "../lift.toml",
            "-n",
            "20",
            "-s",
            "20",
            "-q",
            "--write-case",
            "w.toml",
        ],
    );
    let (out, err) = common::text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    // The written case names the table by an absolute path to it.
    let written = std::fs::read_to_string(sub.join("w.toml")).unwrap();
    let line = written
        .lines()
        .find(|l| l.contains("lift.csv"))
        .unwrap_or_else(|| panic!("{written}"));
    let path = line.split('"').nth(1).unwrap();
    assert!(std::path::Path::new(path).is_absolute(), "{line}");
    assert!(std::path::Path::new(path).exists(), "{line}");
    std::fs::write(dir.path().join("lift.csv"), "t,y\n0,0\n0.01,high\n").unwrap();
    let o = common::jostle(&sub, &["run", "../lift.toml", "-n", "20", "-s", "20"]);
    common::assert_error(&o, 2, "lift.csv, line 3: y = \"high\" is not a number");
}
