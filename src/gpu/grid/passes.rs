//! The passes of a `gpu-grid` step in `grid.wgsl` and their bindings:
//! each pass its own entry point with a pipeline layout of only the
//! bindings it uses (so that none binds more storage buffers than a
//! browser allows), and the map from a group-0 binding number to the
//! buffer it is bound to (`group0_resource`).

use super::Set;
use crate::gpu::pipeline::{dynamic_storage_entry, storage_entry, uniform_entry};
use crate::gpu::split::{Array, Split};

/// The passes of a step in `grid.wgsl`, each its own entry point with a
/// pipeline layout of only the bindings it uses (so that none binds more
/// storage buffers than a browser allows).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Pass {
    Bin,
    Place,
    Move,
    DetectNone,
    DetectDem,
}

impl Pass {
    pub(super) const ALL: [Pass; 5] = [
        Pass::Bin,
        Pass::Place,
        Pass::Move,
        Pass::DetectNone,
        Pass::DetectDem,
    ];

    /// The passes of a step under `dem` or `none`, in order (the
    /// engine builds only these).
    pub(super) fn step(dem: bool) -> [Pass; 4] {
        let detect = if dem {
            Pass::DetectDem
        } else {
            Pass::DetectNone
        };
        [Pass::Bin, Pass::Place, Pass::Move, detect]
    }

    pub(super) fn entry_point(self) -> &'static str {
        match self {
            Pass::Bin => "bin",
            Pass::Place => "place",
            Pass::Move => "move_state",
            Pass::DetectNone => "detect_none",
            Pass::DetectDem => "detect_dem",
        }
    }

    /// The group-0 bindings of `grid.wgsl` the entry point uses: 0–2 the
    /// uniforms, 3–6 and 15 the current set, 7–10 and 16 the sorted set,
    /// 11 the keys, 12–14 the buckets' counts, starts and cursors.
    pub(super) fn bindings(self) -> &'static [u32] {
        match self {
            Pass::Bin => &[0, 1, 2, 3, 11, 12],
            Pass::Place => &[0, 5, 6, 9, 10, 11, 13, 14],
            Pass::Move => &[0, 1, 3, 4, 7, 8, 11, 15, 16],
            Pass::DetectNone => &[0, 1, 2, 7, 8, 9, 10, 13, 16],
            Pass::DetectDem => &[0, 1, 2, 7, 8, 10, 13, 16],
        }
    }

    /// Group 0's layout under `split` (the `vec4` arrays' parts after
    /// each).
    pub(super) fn group0(self, split: Split) -> Vec<wgpu::BindGroupLayoutEntry> {
        let entries = self
            .bindings()
            .iter()
            .map(|&b| match b {
                0..=2 => uniform_entry(b),
                3..=6 | 13 | 15 => storage_entry(b, true),
                _ => storage_entry(b, false),
            })
            .collect();
        split.expand(entries, &ARRAYS_GROUP0)
    }

    /// Group 1: the detection passes' outputs (forces, counters of
    /// `counter_bytes` a step, torques; `none` only the counters). Group 2,
    /// the contact tables, is [`crate::gpu::contact::layout_entries`];
    /// group 3, `dem`'s walls, [`super::walls::layout_entries`].
    pub(super) fn group1(
        self,
        split: Split,
        counter_bytes: u64,
    ) -> Vec<wgpu::BindGroupLayoutEntry> {
        let entries = match self {
            Pass::DetectDem => vec![
                storage_entry(0, false),
                dynamic_storage_entry(1, counter_bytes),
                storage_entry(3, false),
            ],
            Pass::DetectNone => vec![dynamic_storage_entry(1, counter_bytes)],
            _ => Vec::new(),
        };
        split.expand(entries, &[0, 3])
    }

    pub(super) fn detects(self) -> bool {
        matches!(self, Pass::DetectNone | Pass::DetectDem)
    }
}

/// The `vec4` arrays of `grid.wgsl`: group 0's current and sorted sets,
/// group 1's forces and torques.
pub(super) const ARRAYS: [Array; 10] = [
    Array::read("positions", 0, 3),
    Array::read("velocities", 0, 4),
    Array::read("colours", 0, 5),
    Array::write("sorted_positions", 0, 7),
    Array::write("sorted_velocities", 0, 8),
    Array::write("sorted_colours", 0, 9),
    Array::read("omegas", 0, 15),
    Array::write("sorted_omegas", 0, 16),
    Array::write("forces", 1, 0),
    Array::write("torques", 1, 3),
];

/// Group 0's bindings among [`ARRAYS`].
const ARRAYS_GROUP0: [u32; 8] = [3, 4, 5, 7, 8, 9, 15, 16];

/// The grid's own buffers, bound beside the two state sets.
pub(super) struct GridBuffers<'a> {
    /// `GridParams` (binding 2).
    pub params: &'a wgpu::Buffer,
    /// Each sphere's bucket (11).
    pub key: &'a wgpu::Buffer,
    /// Spheres per bucket (12), where each bucket starts (13), and the
    /// place pass's cursors (14).
    pub counts: &'a wgpu::Buffer,
    pub starts: &'a wgpu::Buffer,
    pub cursor: &'a wgpu::Buffer,
}

/// What group-0 binding `b` (a part `Split::part_of` names, past one
/// storage binding) of a pass reading set `from` and writing set `to` is
/// bound to: see [`Pass::bindings`] for the numbers.
pub(super) fn group0_resource<'a>(
    b: u32,
    from: &'a Set,
    to: &'a Set,
    grid: &GridBuffers<'a>,
    split: Split,
    n: u32,
) -> wgpu::BindingResource<'a> {
    let (base, k) = Split::part_of(b);
    let array = match base {
        0 => return from.state.dispatch.as_entire_binding(),
        1 => return from.state.params.as_entire_binding(),
        2 => return grid.params.as_entire_binding(),
        6 => return from.ids.as_entire_binding(),
        10 => return to.ids.as_entire_binding(),
        11 => return grid.key.as_entire_binding(),
        12 => return grid.counts.as_entire_binding(),
        13 => return grid.starts.as_entire_binding(),
        14 => return grid.cursor.as_entire_binding(),
        3 => &from.state.positions,
        4 => &from.state.velocities,
        5 => &from.state.colours,
        7 => &to.state.positions,
        8 => &to.state.velocities,
        9 => &to.state.colours,
        15 => &from.state.omegas,
        16 => &to.state.omegas,
        _ => unreachable!("grid.wgsl has no group-0 binding {b}"),
    };
    split.part(array, k, n)
}
