//! The analytic verification suite (`jostle verify physics`) as tests, on
//! every engine: each quantity within the tolerance its row states (1 %
//! for the Hertz impacts, restitution, rolling; 2 % for spin and rebound
//! angle in the oblique impacts). A failing row prints every engine's value.

mod common;

use jostle::engines::EngineKind;
use jostle::experiments::physics::{self, PhysicsRow, Runner};

fn check(rows: Vec<PhysicsRow>) {
    assert!(!rows.is_empty());
    let mut bad = Vec::new();
    for r in &rows {
        assert_eq!(
            r.values.len(),
            EngineKind::ALL.len(),
            "{}: an engine is missing",
            r.test
        );
        let worst = r
            .values
            .iter()
            .map(|(_, v)| r.error(*v))
            .fold(0.0, f64::max);
        eprintln!("{} — {}: worst {:.3} %", r.test, r.quantity, 100.0 * worst);
        if !r.passes() {
            bad.push(format!(
                "{} — {}: analytic {:.5e}, measured {:?}, tolerance {} %",
                r.test,
                r.quantity,
                r.analytic,
                r.values,
                100.0 * r.tolerance
            ));
        }
    }
    assert!(bad.is_empty(), "outside tolerance:\n{}", bad.join("\n"));
}

fn runner<'a>(ctx: &'a std::sync::Arc<jostle::gpu::GpuContext>) -> Runner<'a> {
    Runner {
        engines: EngineKind::ALL.to_vec(),
        gpu: Some(ctx),
    }
}

#[test]
fn hertz_impacts_match_chung_and_ooi_tests_one_and_two() {
    let ctx = common::gpu();
    check(physics::hertz_sphere_sphere(&runner(&ctx)).unwrap());
    check(physics::hertz_sphere_wall(&runner(&ctx)).unwrap());
}

#[test]
fn output_restitution_matches_input_and_the_linear_theory_misses() {
    let ctx = common::gpu();
    // Half the report's twelve inputs (`jostle verify physics` runs them
    // all): both ends, the middle and near 1, where each mapping is tried
    // hardest; each case is a thousand steps on every engine.
    let sweep = [0.05, 0.3, 0.6, 0.9, 0.95, 1.0];
    let (ours, naive) = physics::restitution_sweep_at(&runner(&ctx), &sweep).unwrap();
    assert_eq!(ours.len(), sweep.len());
    check(ours);
    // The mapping that is exact only for linear springs misses Hertz by
    // more than the tolerance somewhere in the sweep.
    assert!(
        naive.iter().any(|r| !r.passes()),
        "the linear-theory mapping should miss"
    );
}

#[test]
fn oblique_impacts_follow_the_gross_sliding_formulas() {
    let ctx = common::gpu();
    check(physics::oblique_impact(&runner(&ctx)).unwrap());
}

#[test]
fn a_sliding_ball_rolls_at_five_sevenths() {
    let ctx = common::gpu();
    check(physics::slide_to_roll(&runner(&ctx)).unwrap());
}

#[test]
fn rolling_resistance_decelerates_the_spin_linearly() {
    let ctx = common::gpu();
    check(physics::rolling_resistance(&runner(&ctx)).unwrap());
}

#[test]
fn twisting_resistance_decelerates_the_spin_about_the_normal_linearly() {
    let ctx = common::gpu();
    check(physics::twisting_resistance(&runner(&ctx)).unwrap());
}

#[test]
fn linear_spring_dashpot_matches_its_closed_forms() {
    let ctx = common::gpu();
    check(physics::linear_spring_dashpot(&runner(&ctx)).unwrap());
}

#[test]
fn per_mass_damping_and_two_materials_match_their_closed_forms() {
    let ctx = common::gpu();
    check(physics::per_mass_damping(&runner(&ctx)).unwrap());
    check(physics::two_material_impact(&runner(&ctx)).unwrap());
}

#[test]
fn jkr_and_dmt_spheres_pull_off_at_their_closed_forms() {
    let ctx = common::gpu();
    check(jostle::experiments::cohesion::jkr_pull_off(&runner(&ctx)).unwrap());
    check(jostle::experiments::cohesion::dmt_pull_off(&runner(&ctx)).unwrap());
}

#[test]
fn chung_and_ooi_five_to_eight_slide_as_the_impulse_says() {
    let ctx = common::gpu();
    check(jostle::experiments::impacts::sliding_impacts(&runner(&ctx)).unwrap());
}

#[test]
fn a_sticking_impact_reverses_the_contact_point_by_the_spring_s_phase() {
    let ctx = common::gpu();
    check(jostle::experiments::impacts::sticking_impact(&runner(&ctx)).unwrap());
}

#[test]
fn a_sphere_rolling_off_another_leaves_where_energy_says() {
    let ctx = common::gpu();
    check(jostle::experiments::impacts::rolling_off_a_sphere(&runner(&ctx)).unwrap());
}
