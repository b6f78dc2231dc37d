//! The bulk check: a heap poured onto the ground with μ = 0.5 and rolling
//! resistance μr = 0.1 stands at an angle of repose in the range the
//! literature gives for such spheres (20°–40°; Zhou et al., Phys. Rev. E
//! 64, 021301, 2001, see `experiments::heap`), holds it within 1° over a
//! further 2 s, and stands steeper than the same pour with the viscous
//! model the `dem` response had before. On cpu-grid (the physics suite
//! holds all engines to the same contact law; a heap of 1500 spheres over
//! 9 simulated seconds is too long for the O(N²) reference and lavapipe).

use jostle::engines::EngineKind;
use jostle::experiments::heap::pour_heap;

#[test]
fn a_poured_heap_stands_at_its_angle_of_repose() {
    let full = pour_heap(EngineKind::CpuGrid, None, true, 1500, 2.0, 2.0).unwrap();
    eprintln!("{full:?}");
    assert_eq!(full.spheres, 1500);
    assert!(
        (20.0..=40.0).contains(&full.angle),
        "angle of repose {:.1}° outside 20°–40°: {full:?}",
        full.angle
    );
    assert!(
        (full.angle_later - full.angle).abs() < 1.0,
        "the heap crept: {:.2}° → {:.2}°",
        full.angle,
        full.angle_later
    );
    let viscous = pour_heap(EngineKind::CpuGrid, None, false, 1500, 2.0, 0.5).unwrap();
    eprintln!("{viscous:?}");
    assert!(
        viscous.angle + 3.0 < full.angle,
        "the viscous model's heap ({:.1}°) should be flatter than the full model's ({:.1}°)",
        viscous.angle,
        full.angle
    );
}
