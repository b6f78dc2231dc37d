//! The full DEM model (Hertz, Mindlin history, rolling resistance) across
//! engines on fresh random input, its conservation laws, and its errors:
//! history tables that overflow are reported, never cut.

mod common;

use glam::{Vec3, Vec4};
use jostle::engines::EngineKind;
use jostle::sim::{
    CohesionModel, Engine, Material, Materials, PairOverride, ParticleState, Physics, Response,
    SimParams, Tolerance, WallMaterial, compare_states,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The model variants every engine runs against the reference: the full
/// model with twisting; hooke with a viscous tangential force and only
/// twisting keeping history (the GPU engines once kept none there, so the
/// twist spring reset every step), per-mass damping that always acts;
/// hooke with a Cundall–Strack spring, rolling and no-tension ratio
/// damping.
fn model_variants(seed: u32) -> Vec<(&'static str, SimParams)> {
    let full = common::full_model(seed);
    vec![
        (
            "full model + twisting",
            SimParams {
                twisting_friction: 0.3,
                ..full
            },
        ),
        (
            "hooke, viscous, twisting only, per-mass always",
            SimParams {
                normal_model: 0,
                stiffness: 2e4,
                tangential_model: 0,
                rolling_friction: 0.0,
                twisting_friction: 0.4,
                twisting_stiffness: 1e-3,
                damping_form: 1,
                damping: 20.0,
                tangential_damping: 10.0,
                damping_mode: 1,
                ..full
            },
        ),
        (
            "hooke, history, rolling, ratio no-tension",
            SimParams {
                normal_model: 0,
                stiffness: 2e4,
                tangential_stiffness: 2e4 * 2.0 / 7.0,
                damping_form: 2,
                damping: 0.2,
                tangential_damping: 0.2,
                damping_mode: 2,
                ..full
            },
        ),
    ]
}

#[test]
fn every_engine_agrees_with_the_reference_under_each_model() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("full model"));
    for (name, params) in model_variants(rng.random()) {
        assert!(params.needs_history(), "{name}");
        let start = common::dense_heap(&mut rng, 700, &params, 1.95);
        let steps = 100;
        let mut reference = None;
        for kind in EngineKind::ALL {
            let mut e = kind.build(Some(&ctx), params, &start).unwrap();
            let stats = e.run(steps).unwrap();
            let s = e.read_state().unwrap();
            let h = e.read_history().unwrap();
            let contacts: u32 = stats.iter().map(|s| s.colliding).sum();
            assert!(
                contacts > 1000,
                "{name}, {}: a poor contact-heavy case ({contacts})",
                kind.name()
            );
            let twists = (0..h.ids.len())
                .filter(|&k| h.ids[k] != u32::MAX && h.hist[2 * k].w != 0.0)
                .count();
            assert!(
                params.twisting_friction == 0.0 || twists > 100,
                "{name}, {}: {twists} contacts keep a twist",
                kind.name()
            );
            match &reference {
                None => reference = Some((s, h)),
                Some((r, rh)) => {
                    let c = compare_states(r, &s, Tolerance::for_response(steps, Response::Dem));
                    assert!(c.agrees(), "{name}, {}: {c:?}", kind.name());
                    let dw = r
                        .omegas
                        .iter()
                        .zip(&s.omegas)
                        .map(|(a, b)| (*a - *b).abs().max_element() / (1.0 + a.abs().max_element()))
                        .fold(0.0, f32::max);
                    assert!(dw < 1e-3, "{name}, {}: spins differ by {dw}", kind.name());
                    // The same contacts keep history (each sphere's
                    // partners, in whatever order its engine meets them),
                    // twist included.
                    let partners = |h: &jostle::sim::history::ContactHistory| {
                        h.ids
                            .chunks(h.slots)
                            .map(|t| {
                                let mut t: Vec<u32> =
                                    t.iter().copied().filter(|&id| id != u32::MAX).collect();
                                t.sort_unstable();
                                t
                            })
                            .collect::<Vec<_>>()
                    };
                    let differ = partners(rh)
                        .iter()
                        .zip(partners(&h))
                        .filter(|(a, b)| **a != *b)
                        .count();
                    assert!(
                        differ <= start.len() / 100,
                        "{name}, {}: {differ} spheres' partners differ",
                        kind.name()
                    );
                    let twist = |h: &jostle::sim::history::ContactHistory| -> f64 {
                        h.hist.iter().step_by(2).map(|v| f64::from(v.w.abs())).sum()
                    };
                    let (a, b) = (twist(rh), twist(&h));
                    assert!(
                        (a - b).abs() <= 1e-3 * a.max(1e-12),
                        "{name}, {}: total twist {a} vs {b}",
                        kind.name()
                    );
                }
            }
        }
    }
}

/// Four materials of different stiffness, density, restitution and
/// friction, two resisting rolling, one twisting, three cohesive (JKR
/// surface energies 1–5 J/m²: pull-off forces of a tenth to half a
/// sphere's weight); the walls steel (not cohesive); one pair's friction
/// and surface energy overridden.
fn four_materials() -> Materials {
    let base = Material::of_params("", &SimParams::default());
    let m = |name: &str, density: f32, youngs: f32, poisson: f32, e: f32, mu: f32| Material {
        name: name.into(),
        density,
        youngs,
        poisson,
        restitution: Some(e),
        damping: None,
        tangential_damping: None,
        friction: mu,
        ..base.clone()
    };
    Materials {
        list: vec![
            Material {
                surface_energy: 2.0,
                ..m("glass", 1000.0, 2e5, 0.24, 0.9, 0.4)
            },
            Material {
                rolling_friction: 0.1,
                surface_energy: 5.0,
                ..m("rubber", 800.0, 5e4, 0.45, 0.5, 0.9)
            },
            Material {
                twisting_friction: 0.3,
                ..m("steel", 3000.0, 6e5, 0.3, 0.7, 0.3)
            },
            Material {
                rolling_friction: 0.05,
                surface_energy: 1.0,
                ..m("sand", 1500.0, 1e5, 0.2, 0.3, 0.6)
            },
        ],
        wall: WallMaterial::Named("steel".into()),
        pairs: vec![PairOverride {
            materials: ["glass".into(), "sand".into()],
            friction: Some(0.1),
            surface_energy: Some(3.0),
            ..PairOverride::default()
        }],
    }
}

/// Contacts of `s`'s tables between spheres apart by more than `gap`
/// (held in tension by JKR), and all contacts.
fn held_apart(
    s: &jostle::sim::ParticleState,
    h: &jostle::sim::history::ContactHistory,
    gap: f32,
) -> (usize, usize) {
    let (mut apart, mut all) = (0, 0);
    for i in 0..h.spheres() {
        for &j in &h.ids[i * h.slots..(i + 1) * h.slots] {
            if (j as usize) < s.len() {
                all += 1;
                let (a, b) = (s.positions[i], s.positions[j as usize]);
                let d = (a.truncate() - b.truncate()).length();
                apart += usize::from(d > a.w + b.w + gap);
            }
        }
    }
    (apart, all)
}

#[test]
fn every_engine_agrees_on_a_four_material_mixture_with_cohesion() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("four materials"));
    let params = SimParams {
        damping_form: 2,
        damping_mode: 1,
        wall_half_extent: 0.6,
        cohesion_model: CohesionModel::Jkr.code(),
        ..common::full_model(rng.random())
    };
    let materials = four_materials();
    let physics = Physics::new(params, materials.table(&params).unwrap()).unwrap();
    assert_eq!((physics.pairs.types, physics.pairs.bodies), (4, 5));
    let mut start = common::dense_heap(&mut rng, 700, &params, 1.95);
    let mut counts = [0usize; 4];
    for i in 0..start.len() {
        let t = rng.random_range(0..4usize);
        counts[t] += 1;
        start.omegas[i].w = t as f32;
        start.velocities[i].w = materials.list[t].mass_of(start.positions[i].w);
    }
    assert!(counts.iter().all(|&c| c > 100), "{counts:?}");
    let steps = 100;
    let mut reference: Option<jostle::sim::ParticleState> = None;
    for kind in EngineKind::ALL {
        let mut e = kind.build(Some(&ctx), &physics, &start).unwrap();
        let stats = e.run(steps).unwrap();
        let s = e.read_state().unwrap();
        let contacts: u32 = stats.iter().map(|s| s.colliding).sum();
        assert!(contacts > 1000, "{}: a poor case ({contacts})", kind.name());
        // Some contacts hold in tension (apart by more than a step's move).
        let (apart, all) = held_apart(&s, &e.read_history().unwrap(), 1e-4);
        eprintln!("{}: {apart} of {all} contacts held apart", kind.name());
        assert!(apart > 10, "{}: {apart} of {all} held apart", kind.name());
        // Types travel with the spheres through every engine's sorting.
        assert_eq!(
            s.omegas.iter().map(|w| w.w).collect::<Vec<_>>(),
            start.omegas.iter().map(|w| w.w).collect::<Vec<_>>(),
            "{}: types",
            kind.name()
        );
        match &reference {
            None => reference = Some(s),
            Some(r) => {
                let c = compare_states(r, &s, Tolerance::for_response(steps, Response::Dem));
                assert!(c.agrees(), "{}: {c:?}", kind.name());
            }
        }
    }
    // The mixture matters: the same start of one material moves otherwise;
    // so does cohesion.
    let mut one = start.clone();
    one.omegas.iter_mut().for_each(|w| w.w = 0.0);
    let r = reference.unwrap();
    let no_cohesion = SimParams {
        cohesion_model: 0,
        ..params
    };
    let without = Physics::new(no_cohesion, materials.table(&no_cohesion).unwrap()).unwrap();
    for (what, physics, start) in [
        ("one material", &physics, &one),
        ("no cohesion", &without, &start),
    ] {
        let mut e = EngineKind::CpuGrid.build(None, physics, start).unwrap();
        e.run(steps).unwrap();
        let s = e.read_state().unwrap();
        let c = compare_states(&r, &s, Tolerance::for_response(steps, Response::Dem));
        assert!(!c.agrees(), "{what}: {c:?}");
    }
}

#[test]
fn a_sphere_of_a_type_without_a_material_is_refused() {
    let params = SimParams {
        damping_form: 2,
        ..common::full_model(1)
    };
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut start = common::dense_heap(&mut rng, 8, &params, 2.5);
    start.omegas[3].w = 4.0;
    let physics = Physics::new(params, four_materials().table(&params).unwrap());
    let err = match physics {
        Ok(p) => EngineKind::CpuSeq
            .build(None, &p, &start)
            .err()
            .unwrap()
            .to_string(),
        Err(e) => e.to_string(),
    };
    assert!(
        err.contains("sphere 3 is of type 4") && err.contains("4 materials"),
        "{err}"
    );
}

/// Total linear momentum, angular momentum about the origin (orbital plus
/// spin, I = 2/5·m·r²) and kinetic energy.
fn invariants(s: &ParticleState) -> (glam::DVec3, glam::DVec3, f64) {
    let (mut p, mut l, mut k) = (glam::DVec3::ZERO, glam::DVec3::ZERO, 0.0);
    for i in 0..s.len() {
        let m = f64::from(s.velocities[i].w);
        let r = f64::from(s.positions[i].w);
        let x = s.positions[i].truncate().as_dvec3();
        let v = s.velocities[i].truncate().as_dvec3();
        let w = s.omegas[i].truncate().as_dvec3();
        let inertia = 0.4 * m * r * r;
        p += v * m;
        l += x.cross(v) * m + w * inertia;
        k += 0.5 * m * v.length_squared() + 0.5 * inertia * w.length_squared();
    }
    (p, l, k)
}

#[test]
fn momentum_and_angular_momentum_are_conserved_and_damping_only_takes_energy() {
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("conservation"));
    // No gravity, ground far below, no walls; a dense cloud of spheres.
    let free = SimParams {
        gravity: [0.0; 3],
        ground_height: -100.0,
        ..common::full_model(rng.random())
    };
    // Nothing touches at the start, so no elastic energy is stored: the
    // kinetic energy can never exceed its start value when damping is on.
    let start = common::dense_heap(&mut rng, 343, &free, 2.12);
    for damped in [false, true] {
        let p = SimParams {
            damping_form: 2,
            damping: if damped { 0.3 } else { 0.0 },
            tangential_damping: if damped { 0.3 } else { 0.0 },
            ..free
        };
        for kind in [EngineKind::CpuSeq, EngineKind::CpuGrid] {
            let mut e = kind.build(None, p, &start).unwrap();
            let (p0, l0, k0) = invariants(&start);
            let mut k_prev = k0;
            let scale_p = start
                .velocities
                .iter()
                .map(|v| f64::from(v.w) * f64::from(v.truncate().length()))
                .sum::<f64>();
            let mut contacts = 0;
            for _ in 0..100 {
                contacts += e.run(100).unwrap().iter().map(|s| s.colliding).sum::<u32>();
                let s = e.read_state().unwrap();
                let (p1, l1, k1) = invariants(&s);
                assert!(
                    (p1 - p0).length() < 1e-5 * scale_p,
                    "{}: momentum {p0} → {p1}",
                    kind.name()
                );
                assert!(
                    (l1 - l0).length() < 1e-4 * (l0.length() + scale_p),
                    "{}: angular momentum {l0} → {l1}",
                    kind.name()
                );
                if damped {
                    assert!(
                        k1 <= k0 * (1.0 + 1e-4),
                        "{}: energy rose {k0} → {k1}",
                        kind.name()
                    );
                }
                k_prev = k1;
            }
            assert!(contacts > 1000, "a poor contact-heavy case ({contacts})");
            if damped {
                assert!(
                    k_prev < 0.9 * k0,
                    "{}: damping took nothing ({k0} → {k_prev})",
                    kind.name()
                );
            }
        }
    }
}

#[test]
fn a_table_that_overflows_is_reported_with_sphere_and_count_on_every_engine() {
    let ctx = common::gpu();
    // One big sphere among 20 small ones all touching it; 8 slots.
    let params = SimParams {
        contact_slots: 8,
        gravity: [0.0; 3],
        ground_height: -10.0,
        ..common::full_model(1)
    };
    let mut s = ParticleState::default();
    let mut push = |c: Vec3, r: f32| {
        s.positions.push(c.extend(r));
        s.velocities
            .push(Vec4::new(0.0, 0.0, 0.0, params.mass_of(r)));
        s.colours.push(Vec4::ZERO);
        s.omegas.push(Vec4::ZERO);
    };
    for k in 0..20 {
        // Points spread over the sphere (golden spiral), just overlapping.
        let y = 1.0 - 2.0 * (k as f32 + 0.5) / 20.0;
        let rho = (1.0 - y * y).sqrt();
        let phi = k as f32 * 2.399_963;
        let dir = Vec3::new(rho * phi.cos(), y, rho * phi.sin());
        push(dir * 0.59, 0.1);
    }
    // The big one last: the sphere named is found, not a default of 0.
    push(Vec3::ZERO, 0.5);
    for kind in EngineKind::ALL {
        let mut e = kind.build(Some(&ctx), params, &s).unwrap();
        let err = e.run(2).unwrap_err().to_string();
        assert!(
            err.contains("sphere 20 touches 20 bodies")
                && err.contains("8 slots")
                && err.contains("--contact-slots"),
            "{}: {err}",
            kind.name()
        );
    }
}

#[test]
fn history_starts_at_zero_and_is_dropped_when_a_contact_opens() {
    // Two spheres graze past each other: history builds while they touch
    // and is gone once they part.
    let params = SimParams {
        gravity: [0.0; 3],
        ground_height: -10.0,
        ..common::full_model(1)
    };
    let mut s = ParticleState::default();
    for (c, v) in [
        (Vec3::new(-0.1, 0.0, 0.0), Vec3::X),
        (Vec3::new(0.1, 0.095, 0.0), -Vec3::X),
    ] {
        s.positions.push(c.extend(0.05));
        s.velocities.push(v.extend(params.mass_of(0.05)));
        s.colours.push(Vec4::ZERO);
        s.omegas.push(Vec4::ZERO);
    }
    let mut e = jostle::cpu::CpuSeqEngine::new(params, s).unwrap();
    assert_eq!(e.tables().held(), 0);
    let mut touched = false;
    for _ in 0..3000 {
        e.run(1).unwrap();
        touched |= e.tables().held() == 2;
    }
    assert!(touched, "the two sides of the contact were never held");
    assert_eq!(e.tables().held(), 0, "history outlived the contact");
}

/// A dense block that tiles a periodic domain in x and z (its far faces
/// press into the near ones through the boundary): every engine agrees
/// with the reference, spheres wrap, and nothing leaves the domain.
#[test]
fn periodic_domain_every_engine_agrees_and_positions_wrap() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("periodic"));
    let side = 8usize;
    let l = side as f32 * 1.95 * 0.04;
    let params = SimParams {
        periodic: jostle::sim::PERIODIC_X | jostle::sim::PERIODIC_Z,
        period: [l, l],
        wall_half_extent: 0.1, // ignored along periodic axes
        ..common::full_model(rng.random())
    };
    let mut start = common::dense_heap(&mut rng, side * side * 4, &params, 1.95);
    // Drift the whole block along +x so spheres cross the boundary.
    for v in &mut start.velocities {
        v.x += 1.0;
    }
    let steps = 150;
    let tol = Tolerance::for_response(steps, Response::Dem).with_period(&params);
    let mut reference = None;
    for kind in EngineKind::ALL {
        let mut e = kind.build(Some(&ctx), params, &start).unwrap();
        e.run(steps).unwrap();
        let s = e.read_state().unwrap();
        for p in &s.positions {
            assert!(
                p.x >= -0.5 * l && p.x <= 0.5 * l && p.z >= -0.5 * l && p.z <= 0.5 * l,
                "{}: {p} outside the domain",
                kind.name()
            );
        }
        match &reference {
            None => reference = Some(s),
            Some(r) => {
                let c = compare_states(r, &s, tol);
                assert!(c.agrees(), "{}: {c:?}", kind.name());
            }
        }
    }
    // Spheres that touch only through the boundary (the block's first and
    // last columns) are in contact: the start was pressed everywhere.
    let r = reference.unwrap();
    assert!(
        r.colliding_count() as usize > r.len() * 9 / 10,
        "{}",
        r.colliding_count()
    );
}

#[test]
fn two_spheres_touching_through_the_boundary_repel() {
    let ctx = common::gpu();
    let params = SimParams {
        periodic: jostle::sim::PERIODIC_X,
        period: [1.0, 0.0],
        gravity: [0.0; 3],
        ground_height: -10.0,
        ..common::full_model(1)
    };
    let mut s = ParticleState::default();
    for x in [-0.46f32, 0.46] {
        s.positions.push(Vec4::new(x, 0.0, 0.0, 0.05));
        s.velocities
            .push(Vec4::new(0.0, 0.0, 0.0, params.mass_of(0.05)));
        s.colours.push(Vec4::ZERO);
        s.omegas.push(Vec4::ZERO);
    }
    for kind in EngineKind::ALL {
        let mut e = kind.build(Some(&ctx), params, &s).unwrap();
        let stats = e.run(10).unwrap();
        assert_eq!(
            stats[0].colliding,
            2,
            "{}: the contact through x = ±0.5",
            kind.name()
        );
        let out = e.read_state().unwrap();
        // Pushed apart through the boundary: the image of the right one
        // sits left of the left one, so the left one moves +x.
        assert!(
            out.velocities[0].x > 0.0 && out.velocities[1].x < 0.0,
            "{}: {:?}",
            kind.name(),
            out.velocities
        );
    }
}

/// Radii differing fourfold (0.01–0.04 m): both grids (cells sized by the
/// largest sphere) find the same contacts as the reference, and the
/// contact tables sized for that ratio hold every contact.
#[test]
fn polydisperse_size_ratio_four_every_engine_agrees() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("polydisperse"));
    let params = SimParams {
        contact_slots: SimParams::contact_slots_for(4.0),
        youngs: 1e6,
        ..common::full_model(rng.random())
    };
    let mut spec = jostle::sim::SceneSpec {
        radius_range: Some((0.01, 0.04)),
        ..jostle::sim::SceneSpec::new(jostle::sim::SceneKind::Random, 1000)
    };
    // A box 0.8 of the default side (twice the packing), so that every
    // seed gives a contact-heavy case: at the default some gave 1570
    // contacts in 300 steps, others 4900.
    spec.box_size = Some(0.8 * spec.random_box_side(&params));
    let start = spec.build(&params).unwrap();
    let (lo, hi) = start
        .positions
        .iter()
        .fold((f32::MAX, 0f32), |(a, b), p| (a.min(p.w), b.max(p.w)));
    assert!(lo < 0.012 && hi > 0.038, "radii {lo}..{hi}");
    let steps = 300;
    let mut reference = None;
    for kind in EngineKind::ALL {
        let mut e = kind.build(Some(&ctx), params, &start).unwrap();
        let contacts: u32 = e.run(steps).unwrap().iter().map(|s| s.colliding).sum();
        assert!(contacts > 2000, "{}: {contacts} contacts", kind.name());
        let s = e.read_state().unwrap();
        match &reference {
            None => reference = Some(s),
            Some(r) => {
                let c = compare_states(r, &s, Tolerance::for_response(steps, Response::Dem));
                assert!(c.agrees(), "{}: {c:?}", kind.name());
            }
        }
    }
}

/// An engine rebuilt from another's state and contact history goes on as
/// if nothing happened: bit for bit on cpu-seq, within tolerance across
/// engines (what insertion does, and what checkpoints will).
#[test]
fn history_hands_over_between_engines() {
    let ctx = common::gpu();
    let mut rng = ChaCha8Rng::seed_from_u64(common::fresh_seed("handover"));
    let params = common::full_model(rng.random());
    let start = common::dense_heap(&mut rng, 343, &params, 1.95);
    let mut straight = jostle::cpu::CpuSeqEngine::new(params, start.clone()).unwrap();
    straight.run(120).unwrap();
    let want = straight.read_state().unwrap();
    for kind in EngineKind::ALL {
        let mut first = EngineKind::CpuSeq.build(None, params, &start).unwrap();
        first.run(60).unwrap();
        let (mid, history) = (first.read_state().unwrap(), first.read_history().unwrap());
        assert!(
            history.ids.iter().any(|&id| id != u32::MAX),
            "no history to hand over"
        );
        let mut second = kind
            .build_with_history(Some(&ctx), params, &mid, Some(&history))
            .unwrap();
        // The history comes back out as it went in (original order).
        assert_eq!(second.read_history().unwrap(), history, "{}", kind.name());
        second.run(60).unwrap();
        let got = second.read_state().unwrap();
        if kind == EngineKind::CpuSeq {
            assert_eq!(got, want, "cpu-seq: not bit-identical after the handover");
        } else {
            let c = compare_states(&want, &got, Tolerance::for_response(120, Response::Dem));
            assert!(c.agrees(), "{}: {c:?}", kind.name());
        }
        // Without the history the handover is not the same run.
        if kind == EngineKind::CpuSeq {
            let mut amnesic = kind.build(None, params, &mid).unwrap();
            amnesic.run(60).unwrap();
            assert_ne!(
                amnesic.read_state().unwrap(),
                want,
                "history made no difference"
            );
        }
    }
}

/// The pour scene inserts batches without overlaps until it holds N, on
/// every engine, its contact history carried across each insertion.
#[test]
fn pour_inserts_every_sphere_without_overlaps_on_every_engine() {
    let ctx = common::gpu();
    let (params, spec) = common::small_pour();
    for kind in EngineKind::ALL {
        let (mut e, start) = kind.build_scene(Some(&ctx), params, &spec).unwrap();
        assert!(
            !start.is_empty() && start.len() < 240,
            "{}: first batch {}",
            kind.name(),
            start.len()
        );
        let mut seen = start.len();
        let mut grew = 0;
        let mut contacts = 0;
        for _ in 0..12 {
            contacts += e.run(250).unwrap().iter().map(|s| s.colliding).sum::<u32>();
            if e.len() > seen {
                grew += 1;
                // The newest spheres (the last added) overlap nothing.
                let s = e.read_state().unwrap();
                for i in seen..s.len() {
                    for j in 0..s.len() {
                        if j != i {
                            let d = (s.positions[i] - s.positions[j]).truncate().length();
                            assert!(
                                d > s.positions[i].w + s.positions[j].w - 1e-3,
                                "{}: new sphere {i} overlaps {j}",
                                kind.name()
                            );
                        }
                    }
                }
                seen = s.len();
            }
        }
        assert!(grew >= 2, "{}: grew {grew} times", kind.name());
        assert_eq!(e.len(), 240, "{}: all inserted", kind.name());
        assert!(contacts > 0, "{}: the pour never landed", kind.name());
    }
}
