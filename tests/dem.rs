//! The `dem` response: the spring–dashpot gives the restitution and the
//! resting overlap its formulas predict, and the GPU engine agrees with
//! the CPU reference (the pile test is in `grid.rs`, on the fast engine).

mod common;

use glam::{Vec3, Vec4};
use jostle::engines::EngineKind;
use jostle::measure::{Thermo, ThermoRow};
use jostle::sim::DampingMode;
use jostle::sim::analytic::linear_restitution;
use jostle::sim::contact::Ledger;
use jostle::sim::{ParticleState, SimParams, Tolerance, compare_states};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const MASS: f32 = 1.0 / 64.0;

fn dem(params: SimParams) -> SimParams {
    SimParams {
        response: 1,
        ..params
    }
}

fn state(spheres: &[(Vec3, f32, Vec3)]) -> ParticleState {
    ParticleState {
        positions: spheres.iter().map(|(c, r, _)| c.extend(*r)).collect(),
        velocities: spheres.iter().map(|(_, _, v)| v.extend(MASS)).collect(),
        colours: vec![Vec4::ONE; spheres.len()],
        omegas: vec![Vec4::ZERO; spheres.len()],
    }
}

#[test]
fn head_on_collision_restitution_matches_the_spring_dashpot_formula() {
    let ctx = common::gpu();
    // No gravity, no ground contact: two equal spheres meet head on.
    let params = dem(SimParams {
        gravity: [0.0; 3],
        dt: 1e-5,
        ground_height: -10.0,
        ..Default::default()
    });
    let zeta = f64::from(params.damping)
        / (2.0 * (f64::from(params.stiffness) * f64::from(MASS) / 2.0).sqrt());
    let predicted = linear_restitution(DampingMode::Closing, zeta);
    assert!(predicted > 0.5 && predicted < 0.95, "{predicted}");
    for kind in EngineKind::ALL {
        let start = state(&[
            (Vec3::new(-0.1005, 1.0, 0.0), 0.1, Vec3::new(0.5, 0.0, 0.0)),
            (Vec3::new(0.1005, 1.0, 0.0), 0.1, Vec3::new(-0.5, 0.0, 0.0)),
        ]);
        let mut engine = kind.build(Some(&ctx), params, &start).unwrap();
        // 1 ms to meet, about 3 ms in contact, then apart: 8 ms.
        engine.run(800).unwrap();
        let s = engine.read_state().unwrap();
        let gap = s.positions[1].x - s.positions[0].x - 0.2;
        assert!(gap > 0.0, "{}: still in contact", kind.name());
        let e = f64::from(s.velocities[1].x - s.velocities[0].x) / 1.0;
        assert!(
            (e - predicted).abs() <= 0.02 * predicted,
            "{}: restitution {e:.4}, formula {predicted:.4}",
            kind.name()
        );
    }
}

#[test]
fn a_sphere_resting_on_the_ground_settles_at_overlap_mg_over_k() {
    let ctx = common::gpu();
    let params = dem(SimParams {
        dt: 1e-4,
        damping: 1.0,
        ..Default::default()
    });
    let expected = MASS * 9.81 / params.stiffness;
    for kind in EngineKind::ALL {
        let start = state(&[(Vec3::new(0.0, 0.1, 0.0), 0.1, Vec3::ZERO)]);
        let mut engine = kind.build(Some(&ctx), params, &start).unwrap();
        // The dashpot (ζ ≈ 0.045 of critical, acting while the contact
        // closes) damps the bounce e-fold every ~60 ms: after 0.4 s the
        // overlap is within 0.2 % of mg/k, ten times inside the check.
        engine.run(4_000).unwrap();
        let s = engine.read_state().unwrap();
        let overlap = 0.1 - s.positions[0].y;
        assert!(
            (overlap - expected).abs() <= 0.02 * expected,
            "{}: overlap {overlap:e}, mg/k = {expected:e}",
            kind.name()
        );
        assert!(
            s.velocities[0].y.abs() < 1e-3,
            "{}: still moving",
            kind.name()
        );
    }
}

#[test]
fn gpu_brute_agrees_with_cpu_seq_under_dem() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("dem agreement"));
    let mut start = common::random_state(&mut rng, 800, 0.9, 0.04..0.07);
    let params = dem(SimParams {
        dt: 1e-4,
        workgroup_size: 64,
        wall_half_extent: 0.5,
        ..Default::default()
    });
    for (p, v) in start.positions.iter().zip(&mut start.velocities) {
        v.w = params.mass_of(p.w);
    }
    let steps = 100;
    let mut cpu = EngineKind::CpuSeq.build(None, params, &start).unwrap();
    let mut gpu = EngineKind::GpuBrute
        .build(Some(&ctx), params, &start)
        .unwrap();
    cpu.run(steps).unwrap();
    gpu.run(steps).unwrap();
    let (a, b) = (cpu.read_state().unwrap(), gpu.read_state().unwrap());
    let c = compare_states(
        &a,
        &b,
        Tolerance::for_response(steps, jostle::sim::Response::Dem),
    );
    assert!(c.agrees(), "{c:?}");
    assert!(c.colliding.0 > 100, "the state should be in contact: {c:?}");
    // The forces did something: the states moved apart from a free fall.
    let moved = a
        .velocities
        .iter()
        .zip(&start.velocities)
        .filter(|(x, y)| (x.x - y.x).abs() > 1e-3)
        .count();
    assert!(moved > 50, "only {moved} spheres were pushed sideways");
}

/// The energy books (`sim::contact::energy`) of a run of `case` (a case
/// file's text) on `kind` for `steps` steps of `spheres`, one thermo row
/// every `every` steps.
fn books(kind: EngineKind, case: &str, spheres: u32, steps: u32, every: u32) -> Thermo {
    let case = jostle::sim::case::Case::parse(case, std::path::Path::new("books.toml")).unwrap();
    let physics = case.settings.physics().unwrap();
    let spec = case.settings.scene(spheres).unwrap();
    let (mut engine, _) = kind.build_scene(None, &physics, &spec).unwrap();
    engine.meter_energy(Some(Ledger::default())).unwrap();
    let mut thermo = Thermo::new(&physics);
    thermo.sample(engine.as_mut(), &physics, 0).unwrap();
    for k in 1..=steps / every {
        engine.run(every).unwrap();
        thermo
            .sample(engine.as_mut(), &physics, u64::from(k * every))
            .unwrap();
    }
    thermo
}

/// Beads poured into a drum that turns once a second: hooke normal,
/// Cundall–Strack spring, rolling resistance, every dashpot.
const DRUM: &str = r#"
[scene]
kind = "pour"
radius = 0.004
pour_rate = 1000.0
pour_width = 0.05
seed = 7

[model]
response = "dem"
normal = "hooke"
tangential = "history"
damping_form = "ratio"
dt = 1e-5

[material]
density = 2500.0
stiffness = 2000.0
damping = 0.2
tangential_damping = 0.2
friction = 0.5
rolling_friction = 0.02

[boundaries]
ground = 0.0

[[walls]]
name = "drum"
shape = "cylinder"
centre = [0.0, 0.065, 0.0]
axis = [0.0, 0.0, 1.0]
radius = 0.06
span = [-0.02, 0.02]
rotate = { point = [0.0, 0.065, 0.0], axis = [0.0, 0.0, 1.0], period = 1.0 }
"#;

/// Energy is neither made nor lost in the books: spheres poured into a
/// turning drum (new spheres bring their energy, the drum works on them,
/// every dashpot and slider spends) keep kinetic + potential + elastic +
/// dissipated − the drum's work − what the new spheres brought equal to
/// the start's within 1% of the energy in play at every row, on both
/// engines that keep the books. (The rest is the first-order integrator's
/// own error, which halves with dt: the guide's analysis chapter.)
#[test]
fn the_energy_books_balance_as_spheres_pour_into_a_turning_drum() {
    for kind in [EngineKind::CpuSeq, EngineKind::CpuGrid] {
        let thermo = books(kind, DRUM, 150, 36_000, 4000);
        let rows = thermo.rows();
        let start = rows[0].balance().unwrap();
        let last = rows.last().unwrap();
        let books = last.ledger.unwrap();
        let in_play = start + books.exchanged + books.walls;
        for r in rows {
            let err = r.balance().unwrap() - start;
            assert!(
                err.abs() <= 0.01 * in_play,
                "{}: step {}: the balance moved {err:.3e} J of {in_play:.3e} J in play",
                kind.name(),
                r.step
            );
        }
        assert_eq!(last.n, 150, "{}: every sphere poured", kind.name());
        assert!(
            last.contacts > 50,
            "{}: a bed formed: {last:?}",
            kind.name()
        );
        for (what, v) in [
            ("the drum's work", books.walls),
            ("the poured spheres' energy", books.exchanged),
            ("normal damping", books.normal),
            ("tangential damping", books.tangential),
            ("friction", books.friction),
            ("rolling", books.rolling),
        ] {
            assert!(v > 0.001 * in_play, "{}: {what} is {v:.3e} J", kind.name());
        }
        assert_eq!(
            books.twisting,
            0.0,
            "{}: no twisting resistance",
            kind.name()
        );
        // Hooke's tangential stiffness is constant: no stiffening (rounding).
        assert!(books.stiffening.abs() < 1e-6 * in_play, "{books:?}");
    }
}

/// A jittered lattice settling on the ground, every mechanism on but those
/// `off` names.
fn settling(off: &str) -> String {
    let line = |key: &str, on: &str| {
        if off == key {
            format!("{key} = 0.0\n")
        } else {
            format!("{key} = {on}\n")
        }
    };
    format!(
        "[scene]\nkind = \"lattice\"\nradius = 0.01\nseed = 3\n\n[model]\nresponse = \"dem\"\n\
         tangential = \"history\"\ndamping_form = \"ratio\"\ndamping_mode = \"always\"\n\
         dt = 2e-5\n\n[material]\ndensity = 2500.0\nstiffness = 5000.0\n{}{}{}{}{}",
        line("damping", "0.3"),
        line("tangential_damping", "0.3"),
        line("friction", "0.5"),
        line("rolling_friction", "0.05"),
        line("twisting_friction", "0.05"),
    )
}

/// Each term of the books is zero when its mechanism is off, and only
/// then; and cpu-seq and cpu-grid keep the same books (the same
/// arithmetic, summed in another order: within 10⁻³ of the energy in play
/// while the bed settles).
#[test]
fn each_mechanism_switched_off_spends_nothing_and_both_engines_agree() {
    let spent = |r: &ThermoRow| {
        let l = r.ledger.unwrap();
        [l.normal, l.tangential, l.friction, l.rolling, l.twisting]
    };
    let names = ["normal", "tangential", "friction", "rolling", "twisting"];
    let on = books(EngineKind::CpuGrid, &settling(""), 216, 3000, 1000);
    for (name, v) in names.iter().zip(spent(on.rows().last().unwrap())) {
        assert!(v > 0.0, "{name}: {v}");
    }
    for (k, key) in [
        "damping",
        "tangential_damping",
        "friction",
        "rolling_friction",
        "twisting_friction",
    ]
    .iter()
    .enumerate()
    {
        for kind in [EngineKind::CpuSeq, EngineKind::CpuGrid] {
            let thermo = books(kind, &settling(key), 216, 3000, 1000);
            let row = thermo.rows().last().unwrap();
            let last = spent(row);
            let others = last.iter().enumerate().filter(|(j, _)| *j != k);
            // Without friction nothing sticks: no tangential damping
            // either, and the friction term is minus what the springs the
            // back-solve sets against the dashpots hold (given back as the
            // contacts open): nothing is spent, to rounding.
            match *key {
                "friction" => {
                    assert_eq!(last[1], 0.0, "{}: {last:?}", kind.name());
                    let net = last[2] + row.elastic.tangential;
                    assert!(
                        net.abs() < 1e-6 * last[0],
                        "{}: {net:e}: {row:?}",
                        kind.name()
                    );
                    assert!(row.elastic.tangential > 0.0, "{}: {row:?}", kind.name());
                }
                _ => assert_eq!(last[k], 0.0, "{} {key} off: {last:?}", kind.name()),
            }
            // Every other mechanism spends. (Friction's term can be
            // negative: on slip the back-solve stores the dashpot's force in
            // the spring, which the dashpot spends later; the tangential
            // model's two terms together are positive.)
            for (j, v) in others {
                match (*key, j) {
                    // Without friction nothing turns the spheres: no
                    // rolling or twisting either.
                    ("friction", 1 | 3 | 4) => {}
                    (_, 2) => {
                        assert!(*v != 0.0, "{} {key} off: friction: {last:?}", kind.name());
                        assert!(v + last[1] > 0.0, "{} {key} off: {last:?}", kind.name());
                    }
                    _ => assert!(
                        *v > 0.0,
                        "{} {key} off: {} spends: {last:?}",
                        kind.name(),
                        names[j]
                    ),
                }
            }
        }
    }
    let seq = books(EngineKind::CpuSeq, &settling(""), 216, 3000, 1000);
    let scale = seq.rows()[0].held();
    for (a, b) in seq.rows().iter().zip(on.rows()) {
        let (va, vb) = (Thermo::values(a), Thermo::values(b));
        for ((name, x), y) in seq.columns().iter().zip(&va).zip(&vb) {
            let tol = match name.as_str() {
                "contacts" | "wall_contacts" => 0.02 * x.max(1.0),
                "coordination" | "max_overlap" => 0.02 * x.abs().max(1e-3),
                "px" | "py" | "pz" => 1e-3 * scale.sqrt(),
                _ => 1e-3 * scale,
            };
            assert!(
                (x - y).abs() <= tol,
                "step {}: {name}: cpu-seq {x}, cpu-grid {y}",
                a.step
            );
        }
    }
}

/// The GPU engines keep no books yet, and say which engines do.
#[test]
fn an_engine_without_energy_books_says_which_engines_keep_them() {
    let ctx = common::gpu();
    let start = state(&[(Vec3::new(0.0, 0.2, 0.0), 0.1, Vec3::ZERO)]);
    for kind in [EngineKind::GpuBrute, EngineKind::GpuGrid] {
        let mut e = kind
            .build(Some(&ctx), dem(SimParams::default()), &start)
            .unwrap();
        let err = e
            .meter_energy(Some(Ledger::default()))
            .unwrap_err()
            .to_string();
        assert!(err.contains("cpu-seq") && err.contains("cpu-grid"), "{err}");
        assert!(e.ledger().is_none());
    }
}

/// 125 spheres of a jittered lattice (r = 1 cm, seed `seed`), hooke, a
/// Cundall–Strack spring, restitution 0.2 and rolling resistance so that
/// they come to rest, `extra` added to the case (a `[boundaries]`), run
/// `steps` steps of 20 µs on cpu-grid and checked to be at rest (no sphere
/// faster than 5 mm/s).
fn settled_bed(
    seed: u32,
    extra: &str,
    steps: u32,
) -> (jostle::sim::Physics, Box<dyn jostle::engines::AnyEngine>) {
    let text = format!(
        "[scene]\nkind = \"lattice\"\nradius = 0.01\nseed = {seed}\n[model]\nresponse = \"dem\"\n\
         tangential = \"history\"\ndt = 2e-5\n[material]\ndensity = 2500.0\nstiffness = 5000.0\n\
         restitution_coeff = 0.2\nfriction = 0.5\nrolling_friction = 0.3\n{extra}"
    );
    let case = jostle::sim::case::Case::parse(&text, std::path::Path::new("bed.toml")).unwrap();
    let physics = case.settings.physics().unwrap();
    let spec = case.settings.scene(125).unwrap();
    let (mut e, _) = EngineKind::CpuGrid
        .build_scene(None, &physics, &spec)
        .unwrap();
    e.run(steps).unwrap();
    let s = e.read_state().unwrap();
    let fastest = s
        .velocities
        .iter()
        .map(|v| v.truncate().length())
        .fold(0.0, f32::max);
    assert!(fastest < 5e-3, "settled: {fastest} m/s");
    (physics, e)
}

/// The contacts of a settled bed (`measure::contacts`) carry its weight:
/// the forces of the ground and the box walls (which carry a share by
/// friction) sum to the spheres' weight within 0.1%, and each sphere's
/// contact forces balance its own weight (within 1% of it).
#[test]
fn a_settled_beds_contact_forces_carry_its_weight() {
    let (physics, mut e) = settled_bed(5, "[boundaries]\nwalls = 0.06\n", 100_000);
    let s = e.read_state().unwrap();
    let contacts = jostle::measure::contact_list(&s, &e.read_history().unwrap(), &physics, &[]);
    let g = -physics.params.gravity[1] as f64;
    let weight: f64 = s.velocities.iter().map(|v| f64::from(v.w) * g).sum();
    let force =
        |c: &jostle::measure::ContactRecord| (c.normal_force + c.tangential_force).as_dvec3();
    let held = |body: fn(u32) -> bool| -> f64 {
        contacts
            .iter()
            .filter(|c| body(c.body()))
            .map(|c| force(c).y)
            .sum()
    };
    let (ground, walls) = (held(|b| b == 1), held(|b| b == 2));
    assert!(
        ground > 0.9 * weight && walls > 0.0,
        "ground {ground} N, walls {walls} N"
    );
    let total = ground + walls;
    assert!(
        (total - weight).abs() < 1e-3 * weight,
        "ground and walls {total} N, weight {weight} N"
    );
    let mut on = vec![glam::DVec3::ZERO; s.len()];
    for c in &contacts {
        on[c.a as usize] += force(c);
        if let Some(b) = c.b() {
            on[b as usize] -= force(c);
        }
    }
    assert!(contacts.iter().filter(|c| c.b().is_some()).count() > 100);
    for (i, f) in on.iter().enumerate() {
        let w = f64::from(s.velocities[i].w) * g;
        let net = *f - glam::DVec3::new(0.0, w, 0.0);
        assert!(
            net.length() < 0.01 * w,
            "sphere {i}: contacts {f}, weight {w}"
        );
    }
}

/// Each sphere's Love–Weber stress (`measure::spheres`), summed with its
/// volume over a settled bed on the ground (y = 0, no other boundary), is
/// what static equilibrium gives in closed form: Σᵢ Vᵢ·σᵢ,yy = −g·Σᵢ mᵢ·yᵢ
/// (the pairs' f ⊗ l sum to f ⊗ (x_b − x_a); each sphere's forces to its
/// weight), within 1%; nine spheres in ten are in compression (σyy < 0),
/// and each counts its contacts.
#[test]
fn a_settled_beds_particle_stress_sums_to_the_weights_moment() {
    let (physics, mut e) = settled_bed(6, "", 60_000);
    let s = e.read_state().unwrap();
    let records = jostle::measure::contact_list(&s, &e.read_history().unwrap(), &physics, &[]);
    let sums = jostle::measure::spheres::SphereSums::of(&s, &records);
    let g = -f64::from(physics.params.gravity[1]);
    let moment: f64 = s
        .positions
        .iter()
        .zip(&s.velocities)
        .map(|(x, v)| -g * f64::from(v.w) * f64::from(x.y))
        .sum();
    let summed: f64 = sums.moment.iter().map(|m| m.col(1)[1]).sum();
    assert!(
        (summed - moment).abs() < 0.01 * moment.abs(),
        "Σ V σyy = {summed}, −g Σ m y = {moment}"
    );
    let mut compressive = 0;
    for (i, x) in s.positions.iter().enumerate() {
        let st = sums.stress(i, x.w);
        compressive += usize::from(st[1] < 0.0);
        assert_eq!(
            sums.contacts[i] as usize,
            records
                .iter()
                .filter(|r| r.a as usize == i || r.b() == Some(i as u32))
                .count()
        );
    }
    assert!(
        compressive as f64 > 0.9 * s.len() as f64,
        "σyy < 0 in {compressive} spheres"
    );
}
