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
//! version pins), `positions` `velocities` `colours` `omegas` (N × 4 f32),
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
use crate::sim::contact::{ContactHistory, EMPTY};
use crate::sim::{Engine, ListResume, ParticleState, PourResume, Resume, SimParams};

const MAGIC: &[u8; 18] = b"JOSTLE-CHECKPOINT\n";
/// Bumped whenever the layout or `SimParams` changes.
pub const FORMAT_VERSION: u32 = 1;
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
    pub params: SimParams,
    /// Original order.
    pub state: ParticleState,
    /// Original order; no slots for runs without history.
    pub history: ContactHistory,
    pub resume: Resume,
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
    /// Human-readable parameters for `info` (the `params` section is what
    /// a restart uses).
    settings: Vec<(String, String)>,
    history_slots: u64,
    history_entries: u64,
    lists: Option<ListsHeader>,
    pour: Option<PourHeader>,
    sections: Vec<Section>,
}

#[derive(Serialize, Deserialize)]
struct ListsHeader {
    stale: bool,
    rebuilds: u64,
}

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
}

#[derive(Serialize, Deserialize)]
struct Section {
    name: String,
    len: u64,
}

/// One history entry on disk: sphere, slot, partner, two vec4.
pub const ENTRY: usize = 12 + 32;

impl Checkpoint {
    /// The checkpoint of `engine` after `steps` steps of the run (`origin`:
    /// how the run started). A state that is not finite is refused, so the
    /// previous checkpoint is never replaced by a diverged one.
    pub fn of(
        engine: &mut dyn Engine,
        params: SimParams,
        steps: u64,
        origin: &str,
    ) -> Result<Self, Error> {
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
        Ok(Checkpoint {
            engine: engine.name().into(),
            device: engine.device(),
            steps,
            time: steps as f64 * f64::from(params.dt),
            origin: origin.into(),
            params,
            state,
            history: engine.read_history()?,
            resume: engine.resume_data()?,
        })
    }

    /// Writes it to `path` atomically; returns the bytes written.
    pub fn write(&self, path: &Path) -> Result<u64, Error> {
        let h = &self.history;
        let head = CheckpointHead {
            engine: &self.engine,
            device: &self.device,
            steps: self.steps,
            time: self.time,
            origin: &self.origin,
            params: self.params,
            spheres: self.state.len() as u64,
            history_slots: h.slots,
            history_entries: occupied(h).count() as u64,
            resume: &self.resume,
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
        let bytes = std::fs::read(path).map_err(|e| io_error(path, e))?;
        Self::from_bytes(path, &bytes)
    }

    /// [`Checkpoint::read`] on bytes in memory (`path` names them in errors).
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Self, Error> {
        let bad = |m: &str| {
            Error::invalid(format!(
                "{} is not a usable checkpoint: {m}",
                path.display()
            ))
        };
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(bad("it does not start like a jostle checkpoint"));
        }
        let min = MAGIC.len() + 12 + DIGEST;
        if bytes.len() < min {
            return Err(bad(&format!(
                "{} bytes is shorter than any checkpoint: the file was cut short",
                bytes.len()
            )));
        }
        let version = u32::from_le_bytes(bytes[18..22].try_into().expect("4 bytes"));
        if version != FORMAT_VERSION {
            return Err(bad(&format!(
                "format version {version}; this jostle ({}) reads version {FORMAT_VERSION}: \
                 restart it with the jostle that wrote it",
                env!("CARGO_PKG_VERSION")
            )));
        }
        let (body, digest) = bytes.split_at(bytes.len() - DIGEST);
        if Sha256::digest(body).as_slice() != digest {
            return Err(bad(
                "its checksum does not match (the file is cut short or corrupted); use an \
                 earlier checkpoint",
            ));
        }
        let header_len = u64::from_le_bytes(bytes[22..30].try_into().expect("8 bytes"));
        let rest = &body[30..];
        if header_len > rest.len() as u64 {
            return Err(bad("its header runs past the end"));
        }
        let (json, data) = rest.split_at(header_len as usize);
        let h: Header = serde_json::from_slice(json)
            .map_err(|e| bad(&format!("its header is not valid: {e}")))?;
        let total: u64 = h.sections.iter().map(|s| s.len).sum();
        if total != data.len() as u64 {
            return Err(bad(&format!(
                "its sections add up to {total} bytes but {} follow the header",
                data.len()
            )));
        }
        let section = |name: &str| -> Result<&[u8], Error> {
            let s = h
                .sections
                .iter()
                .find(|s| s.name == name)
                .ok_or_else(|| bad(&format!("it has no {name} section")))?;
            let at: u64 = h
                .sections
                .iter()
                .take_while(|x| x.name != name)
                .map(|x| x.len)
                .sum();
            Ok(&data[at as usize..(at + s.len) as usize])
        };
        let n = usize::try_from(h.spheres).map_err(|_| bad("its sphere count is too large"))?;
        let params_bytes = section("params")?;
        if h.params_bytes != std::mem::size_of::<SimParams>() as u64
            || params_bytes.len() != std::mem::size_of::<SimParams>()
        {
            return Err(bad("its parameters have another layout than this jostle's"));
        }
        let params: SimParams = bytemuck::pod_read_unaligned(params_bytes);
        params
            .validate()
            .map_err(|e| bad(&format!("its parameters are invalid: {e}")))?;
        let mut arrays = Vec::new();
        for name in ["positions", "velocities", "colours", "omegas"] {
            let b = section(name)?;
            if Some(b.len()) != n.checked_mul(16) {
                return Err(bad(&format!(
                    "section {name} holds {} bytes, not {n} spheres × 16",
                    b.len()
                )));
            }
            arrays.push(read_vec4s(b));
        }
        let omegas = arrays.pop().expect("four");
        let colours = arrays.pop().expect("four");
        let velocities = arrays.pop().expect("four");
        let positions = arrays.pop().expect("four");
        let state = ParticleState {
            positions,
            velocities,
            colours,
            omegas,
        };
        state
            .validate()
            .map_err(|e| bad(&format!("its state is invalid: {e}")))?;
        let slots = usize::try_from(h.history_slots).unwrap_or(usize::MAX);
        if slots != params.contact_slots as usize && slots != 0 {
            return Err(bad(&format!(
                "its history has {slots} slots per sphere but its parameters say {}",
                params.contact_slots
            )));
        }
        let mut history = ContactHistory {
            slots,
            ids: Vec::new(),
            hist: Vec::new(),
        };
        let hb = section("history")?;
        if hb.len() as u64 != h.history_entries.saturating_mul(ENTRY as u64) {
            return Err(bad("its history section does not hold its entry count"));
        }
        if slots > 0 {
            history.extend_empty(n);
            for e in hb.chunks_exact(ENTRY) {
                let w = |k: usize| u32::from_le_bytes(e[4 * k..4 * k + 4].try_into().expect("4"));
                let (i, s, id) = (w(0) as usize, w(1) as usize, w(2));
                if i >= n || s >= slots || id == EMPTY {
                    return Err(bad(&format!(
                        "history entry for sphere {i} slot {s} is out of range"
                    )));
                }
                let v = read_vec4s(&e[12..]);
                let k = i * slots + s;
                history.ids[k] = id;
                history.hist[2 * k] = v[0];
                history.hist[2 * k + 1] = v[1];
            }
        } else if !hb.is_empty() {
            return Err(bad("it has history entries but no slots"));
        }
        let lists = match &h.lists {
            None => None,
            Some(l) => {
                let ids: Vec<u32> = section("list_ids")?
                    .chunks_exact(4)
                    .map(|c| u32::from_le_bytes(c.try_into().expect("4")))
                    .collect();
                let anchor: Vec<Vec3> = section("list_anchor")?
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
                    stale: l.stale,
                    rebuilds: l.rebuilds,
                })
            }
        };
        let pour = match &h.pour {
            None => None,
            Some(p) => {
                let hex = p.rng_seed.as_bytes();
                if hex.len() != 64 || !hex.iter().all(u8::is_ascii_hexdigit) {
                    return Err(bad("its pour's random seed is not 64 hex digits"));
                }
                let seed: Vec<u8> = hex
                    .chunks(2)
                    .map(|d| {
                        let digit = |c: u8| (c as char).to_digit(16).expect("checked hex") as u8;
                        digit(d[0]) << 4 | digit(d[1])
                    })
                    .collect();
                let r = p.region;
                Some(PourResume {
                    spec: crate::sim::pour::PourSpec {
                        total: p.total,
                        rate: p.rate,
                        region: (Vec3::new(r[0], r[1], r[2]), Vec3::new(r[3], r[4], r[5])),
                        radius_range: (p.radius_range[0], p.radius_range[1]),
                        velocity: Vec3::from_array(p.velocity),
                    },
                    steps_done: p.steps_done,
                    rng_seed: seed
                        .try_into()
                        .map_err(|_| bad("its pour's random seed is not 32 bytes"))?,
                    rng_stream: p.rng_stream,
                    rng_word_pos: p
                        .rng_word_pos
                        .parse()
                        .map_err(|_| bad("its pour's random position is not a number"))?,
                })
            }
        };
        Ok(Checkpoint {
            engine: h.engine,
            device: h.device,
            steps: h.steps,
            time: h.time,
            origin: h.origin,
            params,
            state,
            history,
            resume: Resume { lists, pour },
        })
    }

    /// `info FILE` lines: (label, value).
    pub fn describe(&self) -> Vec<(String, String)> {
        let mut out = vec![
            (
                "format".into(),
                format!("jostle checkpoint, version {FORMAT_VERSION}"),
            ),
            ("spheres".into(), self.state.len().to_string()),
            (
                "steps".into(),
                format!("{} (t = {} s)", self.steps, self.time),
            ),
            (
                "engine".into(),
                format!("{} on {}", self.engine, self.device),
            ),
            ("started".into(), self.origin.clone()),
        ];
        let contacts = self.history.ids.iter().filter(|&&i| i != EMPTY).count();
        out.push((
            "history".into(),
            if self.history.slots == 0 {
                "none (this model keeps no contact history)".into()
            } else {
                format!(
                    "{contacts} contacts in {} slots per sphere",
                    self.history.slots
                )
            },
        ));
        if let Some(p) = &self.resume.pour {
            out.push((
                "pour".into(),
                format!(
                    "{} of {} spheres inserted, {} per second",
                    self.state.len(),
                    p.spec.total,
                    p.spec.rate
                ),
            ));
        }
        for (k, v) in self.params.settings() {
            out.push((k, v));
        }
        out
    }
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
    pub params: SimParams,
    pub spheres: u64,
    /// Contact slots per sphere (0 without history), and how many hold a
    /// contact in the whole run.
    pub history_slots: usize,
    pub history_entries: u64,
    /// `lists` adds the `list_ids` and `list_anchor` sections.
    pub resume: &'a Resume,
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
            settings: head.params.settings(),
            history_slots: head.history_slots as u64,
            history_entries: head.history_entries,
            lists: head.resume.lists.as_ref().map(|l| ListsHeader {
                stale: l.stale,
                rebuilds: l.rebuilds,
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
                rng_seed: p.rng_seed.iter().map(|b| format!("{b:02x}")).collect(),
                rng_stream: p.rng_stream,
                rng_word_pos: p.rng_word_pos.to_string(),
            }),
            sections: std::iter::once(("params", params_bytes))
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
        head_bytes.extend_from_slice(bytemuck::bytes_of(&head.params));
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
