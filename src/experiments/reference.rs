//! The paper's own figures (`../shared/paper/SUMMARY.md`), to print beside
//! ours. `None` where the paper gives no figure for that N. GeForce GTX
//! 590, GLSL compute shaders; its parallel times sit at one 60 Hz frame
//! (16 ms) because they were bounded by the frame, not kernel times.

/// One N of the paper's results.
#[derive(Clone, Copy, Debug)]
pub struct PaperFigure {
    pub n: u32,
    /// Sphere–sphere detection, sequential and parallel, ms.
    pub detect_seq_ms: Option<f64>,
    pub detect_par_ms: Option<f64>,
    /// Colliding spheres, sequential and parallel, as the paper wrote them.
    pub colliding_seq: Option<&'static str>,
    pub colliding_par: Option<&'static str>,
    /// Sphere–plane, sequential and parallel, ms.
    pub plane_seq_ms: Option<f64>,
    pub plane_par_ms: Option<f64>,
    /// The CPU rendering pass (one draw per sphere), ms.
    pub draw_seq_ms: Option<f64>,
    /// Frames per second, sequential drawing and instanced.
    pub fps_seq: Option<f64>,
    pub fps_instanced: Option<f64>,
}

const fn f(
    n: u32,
    detect: (Option<f64>, Option<f64>),
    colliding: (Option<&'static str>, Option<&'static str>),
    plane: (Option<f64>, Option<f64>),
    draw_seq_ms: Option<f64>,
    fps: (Option<f64>, Option<f64>),
) -> PaperFigure {
    PaperFigure {
        n,
        detect_seq_ms: detect.0,
        detect_par_ms: detect.1,
        colliding_seq: colliding.0,
        colliding_par: colliding.1,
        plane_seq_ms: plane.0,
        plane_par_ms: plane.1,
        draw_seq_ms,
        fps_seq: fps.0,
        fps_instanced: fps.1,
    }
}

/// The paper's Table 1 and the figures around it, by N.
pub const PAPER: &[PaperFigure] = &[
    f(
        64,
        (Some(0.0), Some(16.0)),
        (Some("0–4"), Some("0–4")),
        (Some(0.0), Some(0.0)),
        None,
        (Some(60.0), Some(60.0)),
    ),
    f(
        128,
        (Some(0.0), Some(16.0)),
        (Some("7–15"), Some("6–20")),
        (Some(0.0), Some(0.0)),
        Some(1.0),
        (Some(60.0), Some(60.0)),
    ),
    f(
        256,
        (Some(0.0), Some(16.0)),
        (Some("20–40"), Some("15–48")),
        (Some(0.0), Some(0.0)),
        Some(2.0),
        (Some(60.0), Some(60.0)),
    ),
    f(
        512,
        (Some(16.0), Some(16.0)),
        (Some("~100–159"), Some("~93–139")),
        (None, Some(0.0)),
        Some(3.0),
        (None, Some(60.0)),
    ),
    f(
        1024,
        (Some(23.0), Some(16.0)),
        (None, None),
        (Some(2.0), Some(0.0)),
        Some(8.0),
        (Some(36.0), Some(60.0)),
    ),
    f(
        2048,
        (Some(87.0), Some(16.0)),
        (None, None),
        (Some(3.0), Some(0.0)),
        Some(15.0),
        (Some(12.0), Some(60.0)),
    ),
    f(
        4096,
        (Some(340.0), Some(16.0)),
        (None, None),
        (None, Some(0.0)),
        Some(32.0),
        (None, Some(60.0)),
    ),
    f(
        8192,
        (Some(1390.0), Some(16.0)),
        (None, None),
        (Some(7.0), Some(0.0)),
        Some(60.0),
        (Some(4.0), Some(60.0)),
    ),
    f(
        16384,
        (Some(5560.0), Some(16.0)),
        (None, None),
        (Some(13.0), Some(0.0)),
        Some(120.0),
        (Some(4.0), Some(60.0)),
    ),
    f(
        32768,
        (None, Some(47.0)),
        (None, Some("~32000")),
        (None, None),
        None,
        (None, None),
    ),
];

/// The paper's figure for N, if it reports one.
pub fn paper_at(n: u32) -> Option<&'static PaperFigure> {
    PAPER.iter().find(|p| p.n == n)
}
