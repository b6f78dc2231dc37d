//! Checkpoints (`run --checkpoint`, `run --restart`, `info FILE`):
//! everything a run's next step depends on, in one versioned binary file
//! with a SHA-256 checksum, written atomically (a temporary file beside it,
//! synced, then renamed: the previous checkpoint stays valid until the new
//! one is complete).
//!
//! Layout, little-endian:
//!
//! ```text
//! "JOSTLE-CHECKPOINT\n"   magic, 18 bytes
//! u32                     format version (FORMAT_VERSION)
//! u64, then that many     the header: JSON (`Header`): what `info` prints,
//!   bytes                 run bookkeeping, and the section table
//! sections                one after another, each exactly as long as the
//!                         header says
//! 32 bytes                SHA-256 of everything before them
//! ```
//!
//! Sections: `params` (the `SimParams` uniform as it is, whose layout the
//! version pins), `pairs` (the pair table's entries, `PairCoeffs` as they
//! are, `pair_types` × `pair_bodies` of them; from version 2), `positions` `velocities` `colours` `omegas` (N × 4 f32),
//! `history` (the occupied contact slots only: sphere, slot, partner id,
//! two vec4 each), and for `cpu-grid` `list_ids` (N × u32) and
//! `list_anchor` (N × 3 f32). The checksum is checked before anything
//! else is read, so a flipped bit or a cut file is refused, never loaded.

use std::io::Write;
use std::path::Path;

use glam::{Vec3, Vec4};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::text::io_error;
use crate::Error;
use crate::sim::history::{ContactHistory, EMPTY};
use crate::sim::{
    Engine, ListResume, PairCoeffs, PairTable, ParticleState, Physics, PourResume, Resume,
    SimParams,
};

const MAGIC: &[u8; 18] = b"JOSTLE-CHECKPOINT\n";
/// Bumped whenever the layout or `SimParams` changes. Version 2 added the
/// pair table, version 3 the cohesion fields of `SimParams`, version 4
/// walls (`[[walls]]`, kept by the run's case in the header, read again
/// from it), where servo walls stand and the walls' time in `cpu-grid`'s
/// lists (header fields; an older jostle refuses the file rather than go on
/// without its walls); version 1 files (one material: the parameters' own),
/// 2 and 3 are read too (their parameters without cohesion before 3).
pub const FORMAT_VERSION: u32 = 4;

/// The bytes of [`SimParams`] in formats 1 and 2, before the cohesion
/// fields (format 3).
const PARAMS_BEFORE_COHESION: usize = 192;
const DIGEST: usize = 32;

/// Everything a restart needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The engine that wrote it (`cpu-grid`, …).
    pub engine: String,
    /// What that engine ran on.
    pub device: String,
    /// Steps done since the run's start (the first run, through restarts).
    pub steps: u64,
    /// Simulated time, s.
    pub time: f64,
    /// How the run started (the scene, or the `--init` file), for `info`.
    pub origin: String,
    /// The uniform and the pair table.
    pub params: Physics,
    /// Original order.
    pub state: ParticleState,
    /// Original order; no slots for runs without history.
    pub history: ContactHistory,
    pub resume: Resume,
    /// The run's full case file (TOML, every default spelled out), when
    /// the run that wrote it knew it: what reproduces the run.
    pub case: Option<String>,
}

#[derive(Serialize, Deserialize)]
struct Header {
    jostle: String,
    engine: String,
    device: String,
    steps: u64,
    time: f64,
    spheres: u64,
    origin: String,
    written: String,
    params_bytes: u64,
    /// The pair table's shape (its entries are the `pairs` section);
    /// absent before version 2.
    #[serde(default)]
    pair_types: u32,
    #[serde(default)]
    pair_bodies: u32,
    /// Human-readable parameters for `info` (the `params` section is what
    /// a restart uses).
    settings: Vec<(String, String)>,
    history_slots: u64,
    history_entries: u64,
    lists: Option<ListsHeader>,
    pour: Option<PourHeader>,
    /// Where the servo walls stand; absent without servos.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    servos: Option<ServosHeader>,
    /// An outlets run's looks and stream; absent without outlets.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    outlets: Option<OutletsHeader>,
    /// The energy books, J (JSON numbers carry an f64 exactly); absent
    /// where none were kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ledger: Option<LedgerHeader>,
    /// The run's full case file, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    case: Option<String>,
    sections: Vec<Section>,
}

/// [`Ledger`](crate::sim::contact::Ledger)'s sums.
#[derive(Serialize, Deserialize)]
struct LedgerHeader {
    normal: f64,
    tangential: f64,
    friction: f64,
    rolling: f64,
    twisting: f64,
    walls: f64,
    stiffening: f64,
    exchanged: f64,
}

/// The header's copy of a ledger, field by field (the two must name the
/// same sums: `Ledger` is not serde's, the header is).
macro_rules! ledger_fields {
    ($($f:ident),*) => {
        impl From<crate::sim::contact::Ledger> for LedgerHeader {
            fn from(l: crate::sim::contact::Ledger) -> Self {
                LedgerHeader { $($f: l.$f),* }
            }
        }

        impl LedgerHeader {
            fn ledger(&self) -> crate::sim::contact::Ledger {
                crate::sim::contact::Ledger { $($f: self.$f),* }
            }
        }
    };
}
ledger_fields!(
    normal, tangential, friction, rolling, twisting, walls, stiffening, exchanged
);

#[derive(Serialize, Deserialize)]
struct ListsHeader {
    stale: bool,
    rebuilds: u64,
    /// The walls' time and servo shifts in the lists (`ListResume`);
    /// absent before version 4 (no walls).
    #[serde(default)]
    time: f64,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    servo_shift: Vec<f64>,
}

/// Where the servo walls stand (`Servos`): JSON numbers, which carry an
/// f64 exactly.
#[derive(Serialize, Deserialize)]
struct ServosHeader {
    shift: Vec<f64>,
    speed: Vec<f64>,
}

/// `OutletResume`: the stream as the pour's is written, each look as
/// (step, [(count, mass, reinserted) per outlet]).
#[derive(Serialize, Deserialize)]
struct OutletsHeader {
    every: u32,
    steps_done: u64,
    rng_seed: String,
    rng_stream: u64,
    rng_word_pos: String,
    looks: Vec<(u64, Vec<TallyRow>)>,
}

/// One outlet's tally of a look: (count, mass, reinserted).
type TallyRow = (u32, f64, u32);

#[derive(Serialize, Deserialize)]
struct PourHeader {
    total: u32,
    rate: f32,
    region: [f32; 6],
    radius_range: [f32; 2],
    velocity: [f32; 3],
    steps_done: u64,
    rng_seed: String,
    rng_stream: u64,
    rng_word_pos: String,
    /// The materials the pour draws from (absent: one material).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mixture: Option<crate::sim::Mixture>,
}

#[derive(Serialize, Deserialize)]
struct Section {
    name: String,
    len: u64,
}

/// One history entry on disk: sphere, slot, partner, two vec4.
pub const ENTRY: usize = 12 + 32;

impl Checkpoint {
    /// The outlets of the run's case (`[[outlets]]`, read again from the
    /// recorded case) when the checkpoint kept their looks; none else.
    pub fn outlets(&self) -> Result<Vec<crate::sim::geometry::Outlet>, Error> {
        if self.resume.outlets.is_none() {
            return Ok(Vec::new());
        }
        let settings: crate::sim::settings::Settings =
            toml::from_str(self.case.as_deref().unwrap_or_default())
                .map_err(|e| Error::invalid(format!("the checkpoint's case does not read: {e}")))?;
        let outlets = settings.outlets()?;
        if outlets.is_empty() {
            return Err(Error::invalid(
                "the checkpoint kept outlet looks, but its case has no [[outlets]]",
            ));
        }
        Ok(outlets)
    }

    /// The checkpoint of `engine` after `steps` steps of the run (`origin`:
    /// how the run started). A state that is not finite is refused, so the
    /// previous checkpoint is never replaced by a diverged one.
    pub fn of(
        engine: &mut dyn Engine,
        params: impl Into<Physics>,
        steps: u64,
        origin: &str,
    ) -> Result<Self, Error> {
        let mut params: Physics = params.into();
        let state = engine.read_state()?;
        if let Some(i) = state.first_non_finite() {
            return Err(Error::NonFinite(format!(
                "{}: sphere {i} is not finite after {steps} steps (position {}, velocity {}), so \
                 no checkpoint is written: try a smaller --dt",
                engine.name(),
                state.positions[i],
                state.velocities[i]
            )));
        }
        let resume = engine.resume_data()?;
        // The physics the run goes on with from here, as a restart reads it.
        params.first_step = steps;
        params.servos.clone_from(&resume.servos);
        Ok(Checkpoint {
            engine: engine.name().into(),
            device: engine.device(),
            steps,
            time: steps as f64 * f64::from(params.dt),
            origin: origin.into(),
            params,
            state,
            history: engine.read_history()?,
            resume,
            case: None,
        })
    }

    /// The checkpoint recording `case`, the run's full case file.
    pub fn with_case(mut self, case: Option<String>) -> Self {
        self.case = case;
        self
    }

    /// Writes it to `path` atomically; returns the bytes written. A run
    /// with walls keeps them through its case ([`Checkpoint::with_case`]):
    /// without one it is refused.
    pub fn write(&self, path: &Path) -> Result<u64, Error> {
        if !self.params.walls.is_empty() && self.case.is_none() {
            return Err(Error::invalid(format!(
                "{}: a checkpoint keeps walls ([[walls]]) through the run's case file, and this \
                 run has none recorded: run it from a case file",
                path.display()
            )));
        }
        let h = &self.history;
        let head = CheckpointHead {
            engine: &self.engine,
            device: &self.device,
            steps: self.steps,
            time: self.time,
            origin: &self.origin,
            params: &self.params,
            spheres: self.state.len() as u64,
            history_slots: h.slots,
            history_entries: occupied(h).count() as u64,
            resume: &self.resume,
            case: self.case.as_deref(),
        };
        let mut w = CheckpointWriter::create(path, &head)?;
        const CHUNK: usize = 1 << 16;
        for v in [
            &self.state.positions,
            &self.state.velocities,
            &self.state.colours,
            &self.state.omegas,
        ] {
            for c in v.chunks(CHUNK) {
                w.write(&vec4s(c))?;
            }
            w.end_section()?;
        }
        let mut entries = Vec::with_capacity(CHUNK * ENTRY);
        for (i, slot, id, a, b) in occupied(h) {
            entries.extend_from_slice(&entry_bytes(i, slot, id, a, b));
            if entries.len() >= CHUNK * ENTRY {
                w.write(&entries)?;
                entries.clear();
            }
        }
        w.write(&entries)?;
        w.end_section()?;
        if let Some(l) = &self.resume.lists {
            for c in l.ids.chunks(CHUNK) {
                w.write(&c.iter().flat_map(|i| i.to_le_bytes()).collect::<Vec<u8>>())?;
            }
            w.end_section()?;
            for c in l.anchor.chunks(CHUNK) {
                let b: Vec<u8> = c
                    .iter()
                    .flat_map(|a| a.to_array())
                    .flat_map(f32::to_le_bytes)
                    .collect();
                w.write(&b)?;
            }
            w.end_section()?;
        }
        w.finish()
    }

    /// Whether `path` starts like a checkpoint (or is named `.ckpt`), so
    /// `info` and `--init` can tell one from a particle file.
    pub fn is_checkpoint(path: &Path) -> bool {
        use std::io::Read;
        let mut head = [0u8; 18];
        let named = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("ckpt"));
        named
            || std::fs::File::open(path)
                .and_then(|mut f| f.read_exact(&mut head))
                .is_ok_and(|()| &head == MAGIC)
    }

    /// Reads a checkpoint, refusing (with the reason) one that is not a
    /// jostle checkpoint, of another version, cut short or corrupted.
    pub fn read(path: &Path) -> Result<Self, Error> {
        CheckpointReader::open(path)?.read_all()
    }

    /// [`Checkpoint::read`] on bytes in memory (`path` names them in errors).
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Self, Error> {
        CheckpointReader::new(path, std::io::Cursor::new(bytes))?.read_all()
    }
}

/// What `info` says of a checkpoint ([`CheckpointReader::describe`]).
struct Summary<'a> {
    engine: &'a str,
    device: &'a str,
    steps: u64,
    time: f64,
    origin: &'a str,
    spheres: usize,
    slots: usize,
    contacts: u64,
    pour: Option<&'a PourResume>,
    params: &'a SimParams,
    case: Option<&'a str>,
}

/// `info FILE` lines: (label, value).
fn describe(c: &Summary<'_>) -> Vec<(String, String)> {
    let mut out = vec![
        (
            "format".into(),
            format!("jostle checkpoint, version {FORMAT_VERSION}"),
        ),
        ("spheres".into(), c.spheres.to_string()),
        ("steps".into(), format!("{} (t = {} s)", c.steps, c.time)),
        ("engine".into(), format!("{} on {}", c.engine, c.device)),
        ("started".into(), c.origin.to_string()),
    ];
    out.push((
        "history".into(),
        if c.slots == 0 {
            "none (this model keeps no contact history)".into()
        } else {
            format!("{} contacts in {} slots per sphere", c.contacts, c.slots)
        },
    ));
    if let Some(p) = c.pour {
        out.push((
            "pour".into(),
            format!(
                "{} of {} spheres inserted, {} per second",
                c.spheres, p.spec.total, p.spec.rate
            ),
        ));
    }
    if let Some(case) = c.case {
        out.push((
            "case".into(),
            format!(
                "recorded ({} lines: `jostle info --case FILE` prints it)",
                case.lines().count()
            ),
        ));
    }
    for (k, v) in c.params.settings() {
        out.push((k, v));
    }
    out
}

/// What a checkpoint holds beside its per-sphere sections: enough to write
/// its header before the spheres, which a [`CheckpointWriter`] then takes
/// section by section (in memory for one process; from every process in
/// turn for a run over MPI, so that no process holds the whole run).
#[derive(Clone, Copy, Debug)]
pub struct CheckpointHead<'a> {
    pub engine: &'a str,
    pub device: &'a str,
    pub steps: u64,
    pub time: f64,
    pub origin: &'a str,
    pub params: &'a Physics,
    pub spheres: u64,
    /// Contact slots per sphere (0 without history), and how many hold a
    /// contact in the whole run.
    pub history_slots: usize,
    pub history_entries: u64,
    /// `lists` adds the `list_ids` and `list_anchor` sections.
    pub resume: &'a Resume,
    /// The run's full case file, when known.
    pub case: Option<&'a str>,
}

/// A checkpoint being written: its header is on disk, its sections follow
/// in order ([`CheckpointWriter::sections`]), each ended with
/// [`CheckpointWriter::end_section`] at exactly the length the header
/// states; [`CheckpointWriter::finish`] appends the checksum and moves the
/// file into place. Dropped before that, it leaves nothing behind (the
/// previous checkpoint stays).
pub struct CheckpointWriter {
    path: std::path::PathBuf,
    temp: tempfile::NamedTempFile,
    out: Hashing<std::io::BufWriter<std::fs::File>>,
    /// The per-sphere sections to come, with their lengths; the current
    /// one first.
    sections: Vec<(&'static str, u64)>,
    at: usize,
    written: u64,
}

/// The bytes of one history entry on disk.
pub fn entry_bytes(sphere: u32, slot: u32, partner: u32, a: Vec4, b: Vec4) -> [u8; ENTRY] {
    let mut e = [0u8; ENTRY];
    for (k, w) in [sphere, slot, partner].into_iter().enumerate() {
        e[4 * k..4 * k + 4].copy_from_slice(&w.to_le_bytes());
    }
    e[12..].copy_from_slice(&vec4s(&[a, b]));
    e
}

/// The occupied slots of `h` in sphere then slot order: (sphere, slot,
/// partner, the two vec4 of its history).
pub fn occupied(h: &ContactHistory) -> impl Iterator<Item = (u32, u32, u32, Vec4, Vec4)> + '_ {
    (0..h.spheres())
        .flat_map(move |i| (0..h.slots).map(move |s| (i, s)))
        .filter_map(move |(i, s)| {
            let k = i * h.slots + s;
            (h.ids[k] != EMPTY).then(|| {
                (
                    i as u32,
                    s as u32,
                    h.ids[k],
                    h.hist[2 * k],
                    h.hist[2 * k + 1],
                )
            })
        })
}

impl CheckpointWriter {
    /// Starts the checkpoint `head` describes in a temporary file beside
    /// `path`: magic, version, header, parameters.
    pub fn create(path: &Path, head: &CheckpointHead<'_>) -> Result<Self, Error> {
        let n = head.spheres;
        let mut sections: Vec<(&'static str, u64)> = vec![
            ("positions", n * 16),
            ("velocities", n * 16),
            ("colours", n * 16),
            ("omegas", n * 16),
            ("history", head.history_entries * ENTRY as u64),
        ];
        if head.resume.lists.is_some() {
            sections.push(("list_ids", n * 4));
            sections.push(("list_anchor", n * 12));
        }
        let params_bytes = std::mem::size_of::<SimParams>() as u64;
        let pairs = &head.params.pairs;
        let pair_bytes = std::mem::size_of_val(pairs.entries.as_slice()) as u64;
        let p = head.resume.pour.as_ref();
        let header = Header {
            jostle: env!("CARGO_PKG_VERSION").into(),
            engine: head.engine.into(),
            device: head.device.into(),
            steps: head.steps,
            time: head.time,
            spheres: n,
            origin: head.origin.into(),
            written: jiff::Timestamp::now().to_string(),
            params_bytes,
            pair_types: pairs.types,
            pair_bodies: pairs.bodies,
            settings: head.params.settings(),
            history_slots: head.history_slots as u64,
            history_entries: head.history_entries,
            lists: head.resume.lists.as_ref().map(|l| ListsHeader {
                stale: l.stale,
                rebuilds: l.rebuilds,
                time: l.time,
                servo_shift: l.servo_shift.clone(),
            }),
            servos: head.resume.servos.as_ref().map(|s| ServosHeader {
                shift: s.shift.clone(),
                speed: s.speed.clone(),
            }),
            ledger: head.resume.ledger.map(LedgerHeader::from),
            outlets: head.resume.outlets.as_ref().map(|o| OutletsHeader {
                every: o.every,
                steps_done: o.steps_done,
                rng_seed: hex_of(&o.stream.seed),
                rng_stream: o.stream.stream,
                rng_word_pos: o.stream.word_pos.to_string(),
                looks: o
                    .looks
                    .iter()
                    .map(|(step, t)| {
                        let t = t.iter().map(|t| (t.count, t.mass, t.reinserted)).collect();
                        (*step, t)
                    })
                    .collect(),
            }),
            pour: p.map(|p| PourHeader {
                total: p.spec.total,
                rate: p.spec.rate,
                region: [
                    p.spec.region.0.x,
                    p.spec.region.0.y,
                    p.spec.region.0.z,
                    p.spec.region.1.x,
                    p.spec.region.1.y,
                    p.spec.region.1.z,
                ],
                radius_range: [p.spec.radius_range.0, p.spec.radius_range.1],
                velocity: p.spec.velocity.to_array(),
                steps_done: p.steps_done,
                rng_seed: hex_of(&p.rng_seed),
                rng_stream: p.rng_stream,
                rng_word_pos: p.rng_word_pos.to_string(),
                mixture: p.spec.mixture,
            }),
            case: head.case.map(str::to_string),
            sections: [("params", params_bytes), ("pairs", pair_bytes)]
                .into_iter()
                .chain(sections.iter().copied())
                .map(|(name, len)| Section {
                    name: name.into(),
                    len,
                })
                .collect(),
        };
        let temp = super::temp_beside(path)?;
        let file = temp.as_file().try_clone().map_err(|e| io_error(path, e))?;
        let mut w = CheckpointWriter {
            path: path.to_path_buf(),
            temp,
            out: Hashing {
                inner: std::io::BufWriter::with_capacity(1 << 20, file),
                hash: Sha256::new(),
                len: 0,
            },
            sections,
            at: 0,
            written: 0,
        };
        let json =
            serde_json::to_vec_pretty(&header).map_err(|e| w.io(std::io::Error::other(e)))?;
        let mut head_bytes = MAGIC.to_vec();
        head_bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        head_bytes.extend_from_slice(&(json.len() as u64).to_le_bytes());
        head_bytes.extend_from_slice(&json);
        head_bytes.extend_from_slice(bytemuck::bytes_of(&head.params.params));
        head_bytes.extend_from_slice(bytemuck::cast_slice(&pairs.entries));
        w.out.write_all(&head_bytes).map_err(|e| w.io(e))?;
        Ok(w)
    }

    fn io(&self, e: std::io::Error) -> Error {
        io_error(&self.path, e)
    }

    /// The per-sphere sections, in the order they are written.
    pub fn sections(&self) -> Vec<&'static str> {
        self.sections.iter().map(|(n, _)| *n).collect()
    }

    /// Appends `bytes` to the current section.
    pub fn write(&mut self, bytes: &[u8]) -> Result<(), Error> {
        let Some(&(name, len)) = self.sections.get(self.at) else {
            return Err(Error::invalid(
                "a checkpoint written past its last section (a bug)",
            ));
        };
        if self.written + bytes.len() as u64 > len {
            return Err(Error::invalid(format!(
                "checkpoint section {name} would hold more than its {len} bytes (a bug)"
            )));
        }
        self.out.write_all(bytes).map_err(|e| self.io(e))?;
        self.written += bytes.len() as u64;
        Ok(())
    }

    /// Ends the current section, which must hold what the header says.
    pub fn end_section(&mut self) -> Result<(), Error> {
        let (name, len) = self.sections[self.at];
        if self.written != len {
            return Err(Error::invalid(format!(
                "checkpoint section {name} holds {} bytes, not the {len} its header says (a bug)",
                self.written
            )));
        }
        self.at += 1;
        self.written = 0;
        Ok(())
    }

    /// Appends the checksum, syncs and moves the file into place; returns
    /// the bytes written.
    pub fn finish(mut self) -> Result<u64, Error> {
        if self.at != self.sections.len() {
            return Err(Error::invalid(format!(
                "checkpoint {} finished before its {} section (a bug)",
                self.path.display(),
                self.sections[self.at].0
            )));
        }
        let digest = self.out.hash.finalize_reset();
        self.out.inner.write_all(&digest).map_err(|e| self.io(e))?;
        self.out.inner.flush().map_err(|e| self.io(e))?;
        let len = self.out.len + DIGEST as u64;
        let CheckpointWriter {
            path, temp, out, ..
        } = self;
        drop(out);
        super::persist(temp, &path)?;
        Ok(len)
    }
}

/// A checkpoint opened to be read in pieces, so that no reader holds more
/// than it asks for: [`CheckpointReader::new`] checks the checksum in one
/// pass over the file (a buffer of 1 MiB), then the header, the sections'
/// sizes and every history entry (in range, in sphere then slot order, as
/// every writer puts them); [`CheckpointReader::read_range`] then reads the
/// spheres of a range of ids with their history (the entries found by
/// bisection), and [`CheckpointReader::read_all`] the whole checkpoint. A
/// run over MPI starts from one this way, rank 0 reading one process's
/// range at a time.
pub struct CheckpointReader<R> {
    path: std::path::PathBuf,
    src: R,
    header: Header,
    /// Where each section starts in the source, and its length.
    sections: Vec<(String, u64, u64)>,
    spheres: usize,
    params: Physics,
    slots: usize,
}

impl CheckpointReader<std::io::BufReader<std::fs::File>> {
    /// Opens and checks `path` (see [`CheckpointReader`]).
    pub fn open(path: &Path) -> Result<Self, Error> {
        let file = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
        // A small buffer: the large reads (sections, the checksum's pass)
        // bypass it, and each probe of the bisection over the history
        // fills it once.
        Self::new(path, std::io::BufReader::with_capacity(1 << 16, file))
    }
}

impl<R: std::io::Read + std::io::Seek> CheckpointReader<R> {
    /// Checks the checkpoint in `src` (`path` names it in errors): refused,
    /// with the reason, when it is not a checkpoint, comes from another
    /// format version, fails its checksum (cut short or corrupted) or is
    /// inconsistent. Nothing but the header is kept.
    pub fn new(path: &Path, mut src: R) -> Result<Self, Error> {
        use std::io::SeekFrom;
        let io = |e: std::io::Error| io_error(path, e);
        let bad = |m: &str| {
            Error::invalid(format!(
                "{} is not a usable checkpoint: {m}",
                path.display()
            ))
        };
        let len = src.seek(SeekFrom::End(0)).map_err(io)?;
        src.seek(SeekFrom::Start(0)).map_err(io)?;
        let mut lead = [0u8; 30];
        let got = read_up_to(&mut src, &mut lead).map_err(io)?;
        if got < MAGIC.len() || &lead[..MAGIC.len()] != MAGIC {
            return Err(bad("it does not start like a jostle checkpoint"));
        }
        let min = (MAGIC.len() + 12 + DIGEST) as u64;
        if len < min {
            return Err(bad(&format!(
                "{len} bytes is shorter than any checkpoint: the file was cut short"
            )));
        }
        let version = u32::from_le_bytes(lead[18..22].try_into().expect("4 bytes"));
        if !(1..=FORMAT_VERSION).contains(&version) {
            return Err(bad(&format!(
                "format version {version}; this jostle ({}) reads versions 1 to \
                 {FORMAT_VERSION}: restart it with the jostle that wrote it",
                env!("CARGO_PKG_VERSION")
            )));
        }
        // The checksum over everything before it, streamed.
        let body = len - DIGEST as u64;
        src.seek(SeekFrom::Start(0)).map_err(io)?;
        let mut hash = Sha256::new();
        let mut buf = vec![0u8; 1 << 20];
        let mut left = body;
        while left > 0 {
            let k = left.min(buf.len() as u64) as usize;
            src.read_exact(&mut buf[..k]).map_err(io)?;
            hash.update(&buf[..k]);
            left -= k as u64;
        }
        let mut digest = [0u8; DIGEST];
        src.read_exact(&mut digest).map_err(io)?;
        if hash.finalize().as_slice() != digest {
            return Err(bad(
                "its checksum does not match (the file is cut short or corrupted); use an \
                 earlier checkpoint",
            ));
        }
        let header_len = u64::from_le_bytes(lead[22..30].try_into().expect("8 bytes"));
        if header_len > body - 30 {
            return Err(bad("its header runs past the end"));
        }
        let mut json = vec![0u8; header_len as usize];
        src.seek(SeekFrom::Start(30)).map_err(io)?;
        src.read_exact(&mut json).map_err(io)?;
        let header: Header = serde_json::from_slice(&json)
            .map_err(|e| bad(&format!("its header is not valid: {e}")))?;
        let data = body - 30 - header_len;
        let total = header
            .sections
            .iter()
            .try_fold(0u64, |a, s| a.checked_add(s.len));
        if total != Some(data) {
            return Err(bad(&format!(
                "its sections add up to {} bytes but {data} follow the header",
                total.map_or("more than 2^64".into(), |t| t.to_string())
            )));
        }
        let mut at = 30 + header_len;
        let sections = header
            .sections
            .iter()
            .map(|s| {
                let here = at;
                at += s.len;
                (s.name.clone(), here, s.len)
            })
            .collect();
        let spheres =
            usize::try_from(header.spheres).map_err(|_| bad("its sphere count is too large"))?;
        let mut r = CheckpointReader {
            path: path.to_path_buf(),
            src,
            header,
            sections,
            spheres,
            params: Physics::single(SimParams::default()),
            slots: 0,
        };
        let params_bytes = r.section_bytes("params", 0, u64::MAX)?;
        let size = std::mem::size_of::<SimParams>();
        let len = params_bytes.len();
        // Formats 1 and 2 end the parameters after the twisting damping:
        // the cohesion fields that follow read as 0 (no cohesion).
        if r.header.params_bytes != len as u64
            || !(len == size || (version < 3 && len == PARAMS_BEFORE_COHESION))
        {
            return Err(bad("its parameters have another layout than this jostle's"));
        }
        let mut full = vec![0u8; size];
        full[..len].copy_from_slice(&params_bytes);
        let params: SimParams = bytemuck::pod_read_unaligned(&full);
        params
            .validate()
            .map_err(|e| bad(&format!("its parameters are invalid: {e}")))?;
        r.params = if version == 1 {
            Physics::single(params)
        } else {
            let (types, bodies) = (r.header.pair_types, r.header.pair_bodies);
            let bytes = r.section_bytes("pairs", 0, u64::MAX)?;
            let count = types as usize * bodies as usize;
            if bytes.len() != count * std::mem::size_of::<PairCoeffs>() {
                return Err(bad(&format!(
                    "its pair table holds {} bytes, not {types} × {bodies} entries",
                    bytes.len()
                )));
            }
            let entries: Vec<PairCoeffs> = bytemuck::pod_collect_to_vec(&bytes);
            let table = PairTable::new(&params, types, entries);
            Physics::new(params, table)
                .map_err(|e| bad(&format!("its pair table is invalid: {e}")))?
        };
        r.params = r.run_physics()?;
        for name in ["positions", "velocities", "colours", "omegas"] {
            let (_, _, l) = r.section(name)?;
            if Some(l) != (spheres as u64).checked_mul(16) {
                return Err(bad(&format!(
                    "section {name} holds {l} bytes, not {spheres} spheres × 16"
                )));
            }
        }
        let slots = usize::try_from(r.header.history_slots).unwrap_or(usize::MAX);
        if slots != params.contact_slots as usize && slots != 0 {
            return Err(bad(&format!(
                "its history has {slots} slots per sphere but its parameters say {}",
                params.contact_slots
            )));
        }
        r.slots = slots;
        let (_, _, hl) = r.section("history")?;
        if hl != r.header.history_entries.saturating_mul(ENTRY as u64) {
            return Err(bad("its history section does not hold its entry count"));
        }
        if slots == 0 && hl > 0 {
            return Err(bad("it has history entries but no slots"));
        }
        r.check_history()?;
        Ok(r)
    }

    /// Spheres it holds.
    pub fn spheres(&self) -> usize {
        self.spheres
    }

    /// The run's parameters and pair table.
    pub fn params(&self) -> &Physics {
        &self.params
    }

    /// Steps done since the run's start.
    pub fn steps(&self) -> u64 {
        self.header.steps
    }

    /// The engine that wrote it.
    pub fn engine(&self) -> &str {
        &self.header.engine
    }

    /// How the run started.
    pub fn origin(&self) -> &str {
        &self.header.origin
    }

    /// The physics a restart goes on with: the parameters and pair table,
    /// the walls of the run's case (their meshes read again from where it
    /// names them), the first step the run's own, the servos where they
    /// stood.
    fn run_physics(&self) -> Result<Physics, Error> {
        let mut params = self.params.clone();
        if let Some(text) = self.header.case.as_deref() {
            params = with_case_walls(params, text).map_err(|e| self.bad(&e))?;
        }
        params.first_step = self.header.steps;
        params.servos = self.servos()?;
        Ok(params)
    }

    /// Whether it kept an outlets run's looks (`[[outlets]]`).
    pub fn has_outlets(&self) -> bool {
        self.header.outlets.is_some()
    }

    /// The run's full case file, when it was recorded.
    pub fn case(&self) -> Option<&str> {
        self.header.case.as_deref()
    }

    fn bad(&self, m: &str) -> Error {
        Error::invalid(format!(
            "{} is not a usable checkpoint: {m}",
            self.path.display()
        ))
    }

    /// Section `name`: (name, offset, length).
    fn section(&self, name: &str) -> Result<(String, u64, u64), Error> {
        self.sections
            .iter()
            .find(|s| s.0 == name)
            .cloned()
            .ok_or_else(|| self.bad(&format!("it has no {name} section")))
    }

    /// `len` bytes (at most: to the section's end) of section `name` from
    /// byte `from` of it.
    fn section_bytes(&mut self, name: &str, from: u64, len: u64) -> Result<Vec<u8>, Error> {
        use std::io::SeekFrom;
        let (_, at, size) = self.section(name)?;
        let from = from.min(size);
        let len = len.min(size - from);
        let mut b = vec![0u8; len as usize];
        let path = self.path.clone();
        self.src
            .seek(SeekFrom::Start(at + from))
            .and_then(|_| self.src.read_exact(&mut b))
            .map_err(|e| io_error(&path, e))?;
        Ok(b)
    }

    /// Rows `range` of a per-sphere section (16 bytes a row), read a
    /// chunk at a time so that only the rows are held.
    fn rows(&mut self, name: &str, range: std::ops::Range<usize>) -> Result<Vec<Vec4>, Error> {
        const CHUNK: usize = 1 << 16;
        let mut out = Vec::with_capacity(range.len());
        let mut at = range.start;
        while at < range.end {
            let k = (range.end - at).min(CHUNK);
            let bytes = self.section_bytes(name, at as u64 * 16, k as u64 * 16)?;
            out.extend(read_vec4s(&bytes));
            at += k;
        }
        Ok(out)
    }

    /// Every history entry in range and after the one before it (sphere,
    /// then slot), streamed.
    fn check_history(&mut self) -> Result<(), Error> {
        const CHUNK: u64 = (ENTRY as u64) << 14;
        let entries = self.header.history_entries;
        let mut last: Option<(u32, u32)> = None;
        let mut at = 0u64;
        while at < entries * ENTRY as u64 {
            let b = self.section_bytes("history", at, CHUNK)?;
            for e in b.chunks_exact(ENTRY) {
                let (i, s, id) = entry_head(e);
                if i as usize >= self.spheres || s as usize >= self.slots || id == EMPTY {
                    return Err(self.bad(&format!(
                        "history entry for sphere {i} slot {s} is out of range"
                    )));
                }
                if let Some((pi, ps)) = last
                    && (pi, ps) >= (i, s)
                {
                    return Err(self.bad(&format!(
                        "its history entry for sphere {i} slot {s} comes after sphere {pi} slot \
                         {ps}: the entries are not in sphere order"
                    )));
                }
                last = Some((i, s));
            }
            at += b.len() as u64;
        }
        Ok(())
    }

    /// The first history entry whose sphere is at least `sphere`
    /// (bisection over the entries, which are in sphere order).
    fn first_entry(&mut self, sphere: u32) -> Result<u64, Error> {
        let (mut lo, mut hi) = (0u64, self.header.history_entries);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            let b = self.section_bytes("history", mid * ENTRY as u64, ENTRY as u64)?;
            if entry_head(&b).0 < sphere {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        Ok(lo)
    }

    /// The spheres of ids `range` (clamped to the checkpoint's) and their
    /// contact tables (no slots without history), checked as a start.
    pub fn read_range(
        &mut self,
        range: std::ops::Range<usize>,
    ) -> Result<(ParticleState, ContactHistory), Error> {
        let (a, b) = (range.start.min(self.spheres), range.end.min(self.spheres));
        let (a, b) = (a, b.max(a));
        let state = ParticleState {
            positions: self.rows("positions", a..b)?,
            velocities: self.rows("velocities", a..b)?,
            colours: self.rows("colours", a..b)?,
            omegas: self.rows("omegas", a..b)?,
        };
        // An empty range is fine (a process may start with none); an empty
        // checkpoint is not.
        if !state.is_empty() || self.spheres == 0 {
            state
                .validate()
                .map_err(|e| self.bad(&format!("its state is invalid: {e}")))?;
        }
        // Free slots EMPTY; their history zero from the allocator, so the
        // pages of slots never filled are never touched.
        let cells = (b - a) * self.slots;
        let mut history = ContactHistory {
            slots: self.slots,
            ids: vec![EMPTY; cells],
            hist: bytemuck::zeroed_vec(2 * cells),
        };
        if self.slots > 0 {
            let first = self.first_entry(a as u32)?;
            let end = self.first_entry(b as u32)?;
            const CHUNK: u64 = 1 << 14;
            let mut at = first;
            while at < end {
                let k = (end - at).min(CHUNK);
                let bytes = self.section_bytes("history", at * ENTRY as u64, k * ENTRY as u64)?;
                for e in bytes.chunks_exact(ENTRY) {
                    let (i, s, id) = entry_head(e);
                    let v = read_vec4s(&e[12..]);
                    let k = (i as usize - a) * self.slots + s as usize;
                    history.ids[k] = id;
                    history.hist[2 * k] = v[0];
                    history.hist[2 * k + 1] = v[1];
                }
                at += k;
            }
        }
        Ok((state, history))
    }

    /// What the run's engine and a pour need to go on exactly (`cpu-grid`'s
    /// lists: N ids and anchors).
    pub fn resume(&mut self) -> Result<Resume, Error> {
        let lists = match &self.header.lists {
            None => None,
            Some(l) => {
                let (stale, rebuilds, time) = (l.stale, l.rebuilds, l.time);
                let servo_shift = l.servo_shift.clone();
                let ids: Vec<u32> = self
                    .section_bytes("list_ids", 0, u64::MAX)?
                    .chunks_exact(4)
                    .map(|c| u32::from_le_bytes(c.try_into().expect("4")))
                    .collect();
                let anchor: Vec<Vec3> = self
                    .section_bytes("list_anchor", 0, u64::MAX)?
                    .chunks_exact(12)
                    .map(|c| {
                        let f = |k: usize| {
                            f32::from_le_bytes(c[4 * k..4 * k + 4].try_into().expect("4"))
                        };
                        Vec3::new(f(0), f(1), f(2))
                    })
                    .collect();
                Some(ListResume {
                    ids,
                    anchor,
                    stale,
                    rebuilds,
                    time,
                    servo_shift,
                })
            }
        };
        Ok(Resume {
            lists,
            pour: self.pour()?,
            servos: self.servos()?,
            outlets: self.outlets()?,
            ledger: self.header.ledger.as_ref().map(LedgerHeader::ledger),
        })
    }

    /// An outlets run's looks and stream (from the header).
    fn outlets(&self) -> Result<Option<crate::sim::OutletResume>, Error> {
        let Some(o) = &self.header.outlets else {
            return Ok(None);
        };
        let tally = |&(count, mass, reinserted): &TallyRow| crate::sim::geometry::Tally {
            count,
            mass,
            reinserted,
        };
        Ok(Some(crate::sim::OutletResume {
            every: o.every,
            steps_done: o.steps_done,
            stream: crate::sim::StreamAt {
                seed: self.seed_of(&o.rng_seed, "outlets'")?,
                stream: o.rng_stream,
                word_pos: o
                    .rng_word_pos
                    .parse()
                    .map_err(|_| self.bad("its outlets' random position is not a number"))?,
            },
            looks: o
                .looks
                .iter()
                .map(|(step, t)| (*step, t.iter().map(tally).collect()))
                .collect(),
        }))
    }

    /// 32 bytes from 64 hex digits (a random stream's seed; `whose` names
    /// it in the error).
    fn seed_of(&self, hex: &str, whose: &str) -> Result<[u8; 32], Error> {
        let hex = hex.as_bytes();
        if hex.len() != 64 || !hex.iter().all(u8::is_ascii_hexdigit) {
            return Err(self.bad(&format!("its {whose} random seed is not 64 hex digits")));
        }
        let digit = |c: u8| (c as char).to_digit(16).expect("checked hex") as u8;
        let mut seed = [0u8; 32];
        for (s, d) in seed.iter_mut().zip(hex.chunks(2)) {
            *s = digit(d[0]) << 4 | digit(d[1]);
        }
        Ok(seed)
    }

    /// Where the servo walls stood, if the run has any (from the header).
    fn servos(&self) -> Result<Option<crate::sim::geometry::Servos>, Error> {
        match &self.header.servos {
            None => Ok(None),
            Some(s) if s.shift.len() == s.speed.len() => Ok(Some(crate::sim::geometry::Servos {
                shift: s.shift.clone(),
                speed: s.speed.clone(),
            })),
            Some(_) => Err(self.bad("its servos' shifts and speeds differ in number")),
        }
    }

    /// Where a pour stands, if the run is one (from the header).
    pub fn pour(&self) -> Result<Option<PourResume>, Error> {
        Ok(match &self.header.pour {
            None => None,
            Some(p) => {
                let seed = self.seed_of(&p.rng_seed, "pour's")?;
                let r = p.region;
                Some(PourResume {
                    spec: crate::sim::pour::PourSpec {
                        total: p.total,
                        rate: p.rate,
                        region: (Vec3::new(r[0], r[1], r[2]), Vec3::new(r[3], r[4], r[5])),
                        radius_range: (p.radius_range[0], p.radius_range[1]),
                        velocity: Vec3::from_array(p.velocity),
                        mixture: p.mixture,
                    },
                    steps_done: p.steps_done,
                    rng_seed: seed,
                    rng_stream: p.rng_stream,
                    rng_word_pos: p
                        .rng_word_pos
                        .parse()
                        .map_err(|_| self.bad("its pour's random position is not a number"))?,
                })
            }
        })
    }

    /// The smallest mass and the smallest radius of its spheres (for the
    /// time-step check), a range of spheres at a time.
    pub fn smallest(&mut self) -> Result<(f32, f32), Error> {
        const CHUNK: u64 = 1 << 16;
        let n = self.spheres as u64;
        let (mut mass, mut radius) = (f32::INFINITY, f32::INFINITY);
        let mut at = 0;
        while at < n {
            let k = (n - at).min(CHUNK);
            let range = at as usize..(at + k) as usize;
            for p in self.rows("positions", range.clone())? {
                radius = radius.min(p.w);
            }
            for v in self.rows("velocities", range)? {
                mass = mass.min(v.w);
            }
            at += k;
        }
        Ok((mass, radius))
    }

    /// `info FILE` lines (label, value), from the header: nothing per
    /// sphere is read.
    pub fn describe(&self) -> Result<Vec<(String, String)>, Error> {
        let pour = self.pour()?;
        let h = &self.header;
        Ok(describe(&Summary {
            engine: &h.engine,
            device: &h.device,
            steps: h.steps,
            time: h.time,
            origin: &h.origin,
            spheres: self.spheres,
            slots: self.slots,
            contacts: h.history_entries,
            pour: pour.as_ref(),
            params: &self.params,
            case: h.case.as_deref(),
        }))
    }

    /// The whole checkpoint.
    pub fn read_all(mut self) -> Result<Checkpoint, Error> {
        let resume = self.resume()?;
        let (state, history) = self.read_range(0..self.spheres)?;
        let params = self.params.clone();
        let h = self.header;
        Ok(Checkpoint {
            engine: h.engine,
            device: h.device,
            steps: h.steps,
            time: h.time,
            origin: h.origin,
            params,
            state,
            history,
            resume,
            case: h.case,
        })
    }
}

/// Sphere, slot and partner id of a history entry on disk.
fn entry_head(e: &[u8]) -> (u32, u32, u32) {
    let w = |k: usize| u32::from_le_bytes(e[4 * k..4 * k + 4].try_into().expect("4 bytes"));
    (w(0), w(1), w(2))
}

/// Reads into `buf` until it is full or the source ends; the bytes read.
fn read_up_to(src: &mut impl std::io::Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match src.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(k) => got += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

fn vec4s(v: &[Vec4]) -> Vec<u8> {
    v.iter()
        .flat_map(|x| x.to_array())
        .flat_map(f32::to_le_bytes)
        .collect()
}

fn read_vec4s(b: &[u8]) -> Vec<Vec4> {
    b.chunks_exact(16)
        .map(|c| {
            let f = |k: usize| f32::from_le_bytes(c[4 * k..4 * k + 4].try_into().expect("4"));
            Vec4::new(f(0), f(1), f(2), f(3))
        })
        .collect()
}

/// A writer that hashes what passes through it.
struct Hashing<W: Write> {
    inner: W,
    hash: Sha256,
    len: u64,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let k = self.inner.write(buf)?;
        self.hash.update(&buf[..k]);
        self.len += k as u64;
        Ok(k)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Lower-case hex digits of `bytes` (a random seed in the header).
fn hex_of(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// `params` with the walls of the case file `text` (a checkpoint's): its
/// meshes read again from where it names them. Only a case with walls is
/// read (walls came with version 4: an older file's case is kept as it is,
/// whatever keys it has). The error says what is wrong, for the caller to
/// name the file.
pub fn with_case_walls(params: Physics, text: &str) -> Result<Physics, String> {
    if !text.contains("[[walls]]") {
        return Ok(params);
    }
    let settings: crate::sim::settings::Settings =
        toml::from_str(text).map_err(|e| format!("its case does not read: {e}"))?;
    if settings.walls.is_empty() {
        return Ok(params);
    }
    let walls = settings
        .physics()
        .map_err(|e| format!("the walls of its case: {e}"))?
        .walls;
    params
        .with_walls((*walls).clone())
        .map_err(|e| format!("the walls of its case: {e}"))
}
