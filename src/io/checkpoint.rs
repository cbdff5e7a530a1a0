//! Checkpoints: the whole simulation in one file, from which a run continues
//! exactly (INTERFACE.md `checkpoint.<ext>`, `cellagg resume`).
//!
//! **Format** (version [`FORMAT_VERSION`], extension [`EXTENSION`]): one
//! ASCII header line, then a JSON payload of exactly the announced length:
//!
//! ```text
//! CELLAGG kind=checkpoint version=2 bytes=48213 crc32=1c291ca3\n
//! {"written_by":"0.1.0","time_bits":...,"params":{...},...}
//! ```
//!
//! `CELLAGG` marks a cellagg file, `kind` what it holds (only `checkpoint`
//! is read here), `bytes` the payload length and `crc32` its CRC-32 (IEEE,
//! lower-case hex). A file that lacks the header, has another kind, another
//! version, fewer or more payload bytes, or a checksum mismatch is refused
//! with a [`CheckpointError`] that says which. Files are written atomically
//! (a temporary file in the same folder, synced, then renamed), so a killed
//! run leaves either the previous checkpoint or the new one, never half of one.
//!
//! **Payload** ([`Checkpoint`]): the parameters, the
//! counters, the RNG state, the clusters with their orders
//! ([`ClustersParts`]: cell sites by cell id, each cluster's member list and
//! the order of the living ids, because these orders decide which cluster and
//! which cell a given random number picks), the engine and its state (for
//! `kmc`: the rate catalogue's class and member orders and the pending next
//! event), the clock, and the run's sample specification and checkpoint
//! interval. Times are stored as IEEE-754 bit patterns (`time_bits`,
//! `next_event_bits`; the pending event is `inf` when the total rate is
//! zero), so they survive exactly. The energy field and the occupancy map
//! are rebuilt from the cell sites (integer counts, so the rebuild equals the
//! incremental field). The sweep engine is saved between sweeps, where it
//! keeps nothing but its clock (in its `random` order the clock may be
//! fractional).
//!
//! **Samples.** A checkpoint at time t is written after every sample at or
//! before t (see [`crate::run::driver::run`]), so a resume takes the samples
//! after t only; `run::session` carries the rows at or before t of the
//! original files, so the continued files are byte-identical to those of an
//! uninterrupted run.
//!
//! **Restoring** ([`Checkpoint::restore`]) checks every decoded field with
//! the rules of a fresh run, and everything it rebuilds: parameter ranges,
//! the run settings (`samples` and `checkpoint_every`, with the limits of
//! [`crate::observe::schedule`]), the counters (each count within the one
//! it is part of), cluster tables, Moore-connectivity and separation of
//! clusters ([`crate::model::state::State::check_clusters`]), the catalogue
//! against the clusters, the clock. A file with a valid checksum but
//! inconsistent content is refused with the reason, never a panic or a hang.
//!
//! Cost: O(n0) numbers in the payload (about 10-20 bytes per cell); reading
//! and restoring is O(L^2 + n0).

use crate::engine::kmc::ahead::Draw;
use crate::engine::kmc::{EngineParts, Kmc, KmcAttempts, RestoreError};
use crate::engine::sweep::Sweep;
use crate::engine::{AnyEngine, Engine, EngineKind, SimRng, Simulation};
use crate::io::files::write_atomic_with;
use crate::model::clusters::{Clusters, ClustersParts, ClustersView};
use crate::model::energy::EnergyField;
use crate::model::lattice::Lattice;
use crate::model::params::Params;
use crate::model::state::{Counters, State};
use crate::observe::schedule::{SampleSpec, check_schedule};
use serde::{Deserialize, Serialize};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// First word of the header line of every cellagg data file.
pub const MAGIC: &str = "CELLAGG";
/// The `kind` of a checkpoint.
pub const KIND: &str = "checkpoint";
/// The payload format version written by this crate. Version 1 (written
/// before the validation suite's controls left the model) is still read: its
/// `variant` fields must say `faithful`.
pub const FORMAT_VERSION: u32 = 2;
/// File extension of checkpoints.
pub const EXTENSION: &str = "ckpt";
/// Longest header line accepted, in bytes.
const MAX_HEADER: usize = 256;

/// `DIR/checkpoint.ckpt`: the checkpoint every run ends with.
pub fn final_path(dir: &Path) -> PathBuf {
    dir.join(format!("checkpoint.{EXTENSION}"))
}

/// `DIR/checkpoint-<t>.ckpt`: the periodic checkpoint of sweep time `t`.
pub fn periodic_path(dir: &Path, t: u64) -> PathBuf {
    dir.join(format!("checkpoint-{t}.{EXTENSION}"))
}

/// Why a checkpoint could not be read, written or restored.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The OS error.
        source: io::Error,
    },
    /// The file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: String,
        /// The OS error.
        source: io::Error,
    },
    /// No `CELLAGG` header: not a file written by cellagg.
    #[error(
        "not a cellagg checkpoint: the file does not start with a `{MAGIC} kind=...` header line"
    )]
    NotCellagg,
    /// The header line is malformed or incomplete.
    #[error(
        "malformed header line {0:?}: expected `{MAGIC} kind={KIND} version=N bytes=N crc32=XXXXXXXX`"
    )]
    BadHeader(String),
    /// A cellagg file of another kind.
    #[error("wrong kind of file: a cellagg {found:?} file, not a {KIND:?} file")]
    WrongKind {
        /// The kind found.
        found: String,
    },
    /// A format version this crate does not read.
    #[error(
        "unsupported checkpoint format version {found} (this cellagg {} reads versions 1 and {FORMAT_VERSION})",
        crate::VERSION
    )]
    Version {
        /// The version found.
        found: u32,
    },
    /// Fewer payload bytes than announced.
    #[error("truncated: the header announces {expected} bytes of data but the file holds {found}")]
    Truncated {
        /// Announced length.
        expected: u64,
        /// Bytes present.
        found: u64,
    },
    /// More payload bytes than announced.
    #[error("corrupted: {extra} unexpected bytes after the end of the data")]
    TrailingData {
        /// Bytes beyond the announced length.
        extra: u64,
    },
    /// The payload's CRC-32 differs from the header's.
    #[error("corrupted: checksum mismatch (header crc32={expected:08x}, data crc32={found:08x})")]
    Checksum {
        /// From the header.
        expected: u32,
        /// Of the payload.
        found: u32,
    },
    /// The payload is not a valid checkpoint document.
    #[error("corrupted: the data cannot be decoded: {0}")]
    Payload(String),
    /// The payload decodes but does not describe a valid simulation.
    #[error("inconsistent checkpoint: {0}")]
    Inconsistent(String),
}

/// The engine part of a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum EngineCheckpoint {
    /// The sweep engine, between sweeps: nothing beyond the clock.
    Sweep,
    /// The event-driven engine with rejection-free rolling. Its cell weights
    /// are a function of the state, rebuilt on restore.
    Kmc {
        /// Bits of the pending next event's absolute time, if drawn.
        next_event_bits: Option<u64>,
        /// Size classes of the attempt-rolling clusters and their members,
        /// in pick order.
        catalogue: Vec<(usize, Vec<u32>)>,
        /// Size classes of the rejection-free clusters that can translate.
        movers: Vec<(usize, Vec<u32>)>,
        /// The picks drawn ahead, oldest first, each as the bits of its
        /// `u` and its position bits (`engine::kmc::ahead`); absent before
        /// the first event, and in the files of earlier builds, which drew
        /// none.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        drawn: Vec<[u64; 2]>,
    },
    /// The event-driven engine rolling every cluster by attempts (version-1
    /// files call it `kmc`).
    KmcAttempts {
        /// Bits of the pending next event's absolute time, if drawn.
        next_event_bits: Option<u64>,
        /// Size classes and their members, in pick order.
        catalogue: Vec<(usize, Vec<u32>)>,
    },
}

/// Everything needed to continue a run exactly (see the module docs).
/// `C` is how the clusters are held: owned parts (read from a file, or
/// [`Checkpoint::capture`]d), or a borrowed view of a running simulation
/// ([`Checkpoint::view`], written without copying them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint<C = ClustersParts> {
    /// Crate version that wrote the file (information only).
    pub written_by: String,
    /// Bits of the simulated time in sweeps (`f64::to_bits`).
    pub time_bits: u64,
    /// Every parameter; `t_max` is the run's current end.
    pub params: Params,
    /// Action counters.
    pub counters: Counters,
    /// The random stream.
    pub rng: SimRng,
    /// Cells and clusters, orders included.
    pub clusters: C,
    /// Engine and its state.
    pub engine: EngineCheckpoint,
    /// The run's sample times.
    pub samples: SampleSpec,
    /// The run's `--checkpoint-every`, if any.
    pub checkpoint_every: Option<u64>,
}

impl<'a> Checkpoint<ClustersView<'a>> {
    /// A view of `sim` (at a safe point: between sweeps or events) with the
    /// run settings a resume continues with, for writing: the clusters are
    /// borrowed, not copied.
    pub fn view(
        sim: &'a Simulation,
        samples: SampleSpec,
        checkpoint_every: Option<u64>,
    ) -> Checkpoint<ClustersView<'a>> {
        let engine = match &sim.engine {
            AnyEngine::Sweep(_) => EngineCheckpoint::Sweep,
            AnyEngine::Kmc(k) => {
                let parts = k.to_parts();
                EngineCheckpoint::Kmc {
                    next_event_bits: k.next_event().map(f64::to_bits),
                    catalogue: parts.attempts,
                    movers: parts.movers,
                    drawn: parts.drawn.iter().map(|d| d.to_bits()).collect(),
                }
            }
            AnyEngine::KmcAttempts(k) => EngineCheckpoint::KmcAttempts {
                next_event_bits: k.next_event().map(f64::to_bits),
                catalogue: k.to_parts().attempts,
            },
        };
        Checkpoint {
            written_by: crate::VERSION.to_string(),
            time_bits: sim.time().to_bits(),
            params: sim.state.params.clone(),
            counters: sim.state.counters,
            rng: sim.rng.clone(),
            clusters: sim.state.clusters.view(),
            engine,
            samples,
            checkpoint_every,
        }
    }
}

impl<C: Serialize> Checkpoint<C> {
    /// The file's bytes: header line and payload.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::new();
        self.encode_to(&mut out)
            .expect("writing to memory does not fail");
        out
    }

    /// Writes the file's bytes to `out` with O(1) memory beyond `self`: a
    /// first pass serialises the payload into a digest (length and CRC, for
    /// the header), a second streams it after the header. Both passes give
    /// the same bytes (serialisation is a pure function of `self`).
    pub fn encode_to(&self, out: &mut dyn Write) -> io::Result<()> {
        // Buffered, so that the CRC is updated a chunk at a time rather than
        // once per token (the same CRC: it does not depend on the chunks).
        let mut digest = io::BufWriter::with_capacity(DIGEST_CHUNK, Digest::default());
        serde_json::to_writer(&mut digest, self).map_err(io::Error::other)?;
        let digest = digest
            .into_inner()
            .map_err(io::IntoInnerError::into_error)?;
        let crc = digest.crc.finalize();
        writeln!(
            out,
            "{MAGIC} kind={KIND} version={FORMAT_VERSION} bytes={} crc32={crc:08x}",
            digest.bytes
        )?;
        serde_json::to_writer(out, self).map_err(io::Error::other)
    }

    /// Writes the checkpoint file at `path` atomically (streamed).
    pub fn write(&self, path: &Path) -> Result<(), CheckpointError> {
        write_atomic_with(path, |out| self.encode_to(out)).map_err(|source| {
            CheckpointError::Write {
                path: path.display().to_string(),
                source,
            }
        })
    }
}

impl Checkpoint {
    /// [`Checkpoint::view`] with the clusters copied into owned parts (to
    /// inspect, edit or compare a checkpoint).
    pub fn capture(
        sim: &Simulation,
        samples: SampleSpec,
        checkpoint_every: Option<u64>,
    ) -> Checkpoint {
        let Checkpoint {
            written_by,
            time_bits,
            params,
            counters,
            rng,
            clusters,
            engine,
            samples,
            checkpoint_every,
        } = Checkpoint::view(sim, samples, checkpoint_every);
        Checkpoint {
            written_by,
            time_bits,
            params,
            counters,
            rng,
            clusters: clusters.to_parts(),
            engine,
            samples,
            checkpoint_every,
        }
    }

    /// Simulated time in sweeps.
    pub fn time(&self) -> f64 {
        f64::from_bits(self.time_bits)
    }

    /// The engine that wrote it.
    pub fn engine_kind(&self) -> EngineKind {
        match self.engine {
            EngineCheckpoint::Sweep => EngineKind::Sweep,
            EngineCheckpoint::Kmc { .. } => EngineKind::Kmc,
            EngineCheckpoint::KmcAttempts { .. } => EngineKind::KmcAttempts,
        }
    }

    /// Rebuilds the simulation, checking that the content is consistent.
    pub fn restore(&self) -> Result<Simulation, CheckpointError> {
        let bad = |m: String| CheckpointError::Inconsistent(m);
        let params = self.params.clone();
        params
            .validate()
            .map_err(|e| bad(format!("parameters: {e}")))?;
        self.check_fields()?;
        if self.clusters.cell_site.len() != params.n0 {
            return Err(bad(format!(
                "{} cells saved, but n0 = {}",
                self.clusters.cell_site.len(),
                params.n0
            )));
        }
        let time = self.time();
        // time < t_max + 1, written so that it also holds at t_max = 2^53.
        if !(time.is_finite() && time >= 0.0 && time - (params.t_max as f64) < 1.0) {
            return Err(bad(format!(
                "time {time} sweeps is outside [0, t_max + 1) with t_max = {}",
                params.t_max
            )));
        }
        let zero_rng: SimRng =
            serde_json::from_str(r#"{"s":[0,0,0,0]}"#).expect("a literal xoshiro state");
        if self.rng == zero_rng {
            return Err(bad("the random generator state is all zero".into()));
        }
        let lattice = Lattice::new(params.l, params.boundary);
        let clusters = Clusters::from_parts(&lattice, self.clusters.clone())
            .map_err(|e| bad(e.to_string()))?;
        let energy = EnergyField::from_occupied(
            &lattice,
            params.neighbourhood,
            params.eps,
            clusters.occupied_sites(),
        );
        let state = State {
            params,
            lattice,
            clusters,
            energy,
            counters: self.counters,
        };
        // The field was just rebuilt from the cells: the clusters are what
        // the file could have wrong.
        state.check_clusters().map_err(|e| bad(e.to_string()))?;
        let pending = |bits: &Option<u64>| {
            let next_event = bits.map(f64::from_bits);
            match next_event {
                Some(t) if t.is_nan() || t < time => Err(bad(format!(
                    "pending event at t = {t} lies before the clock ({time})"
                ))),
                _ => Ok(next_event),
            }
        };
        let catalogue_error = |e: RestoreError| match e {
            RestoreError::Drawn(_) => bad(e.to_string()),
            _ => bad(format!("rate catalogue: {e}")),
        };
        let engine = match &self.engine {
            EngineCheckpoint::Sweep => AnyEngine::Sweep(Sweep::new(&state, time)),
            EngineCheckpoint::Kmc {
                next_event_bits,
                catalogue,
                movers,
                drawn,
            } => {
                let parts = EngineParts {
                    attempts: catalogue.clone(),
                    movers: movers.clone(),
                    drawn: drawn.iter().map(|&d| Draw::from_bits(d)).collect(),
                };
                let kmc = Kmc::restore(&state, time, pending(next_event_bits)?, parts)
                    .map_err(catalogue_error)?;
                AnyEngine::Kmc(kmc)
            }
            EngineCheckpoint::KmcAttempts {
                next_event_bits,
                catalogue,
            } => {
                let parts = EngineParts {
                    attempts: catalogue.clone(),
                    movers: Vec::new(),
                    drawn: Vec::new(),
                };
                let kmc = KmcAttempts::restore(&state, time, pending(next_event_bits)?, parts)
                    .map_err(catalogue_error)?;
                AnyEngine::KmcAttempts(kmc)
            }
        };
        debug_assert_eq!(engine.time().to_bits(), self.time_bits);
        Ok(Simulation {
            state,
            rng: self.rng.clone(),
            engine,
        })
    }

    /// The checks of the decoded fields that a fresh run makes of its
    /// request (run settings) or that hold from its start (counters); the
    /// parameters are checked by [`Params::validate`].
    fn check_fields(&self) -> Result<(), CheckpointError> {
        check_schedule(self.samples, self.params.t_max, self.checkpoint_every)
            .map_err(|e| CheckpointError::Inconsistent(format!("its run settings: {e}")))?;
        check_counters(&self.counters, self.params.n0).map_err(CheckpointError::Inconsistent)
    }

    /// Reads a whole file: header checks, checksum, payload.
    pub fn decode(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
        let (version, payload) = check_envelope(bytes)?;
        if version == 1 {
            return Checkpoint::decode_version_1(payload);
        }
        Checkpoint::decode_payload(payload)
    }

    /// A version-1 payload: the version-2 fields plus a physics `variant`
    /// and a kmc `variant`, both `faithful` except in the validation suite's
    /// positive controls, whose checkpoints are refused.
    fn decode_version_1(payload: &[u8]) -> Result<Checkpoint, CheckpointError> {
        let payload_error = |e: serde_json::Error| CheckpointError::Payload(e.to_string());
        let mut doc: serde_json::Value = serde_json::from_slice(payload).map_err(payload_error)?;
        let take_variant = |value: Option<&mut serde_json::Value>, what: &str| {
            let removed = value
                .and_then(|v| v.as_object_mut())
                .and_then(|o| o.remove("variant"));
            match removed.as_ref().and_then(|v| v.as_str()) {
                Some("faithful") => Ok(()),
                Some(other) => Err(CheckpointError::Inconsistent(format!(
                    "a version-1 checkpoint of a deliberately wrong {what} ({other:?}, a \
                     validation control), not of the model"
                ))),
                None => Err(CheckpointError::Payload(format!(
                    "version-1 checkpoint without its {what} `variant` field"
                ))),
            }
        };
        take_variant(Some(&mut doc), "physics")?;
        let kmc = doc
            .get("engine")
            .and_then(|e| e.get("kind"))
            .is_some_and(|k| k == "kmc");
        if kmc {
            take_variant(doc.get_mut("engine"), "event selection or clock")?;
            // Version 1 knew one event-driven engine, the attempt-based one.
            doc["engine"]["kind"] = "kmc-attempts".into();
        }
        serde_json::from_value(doc).map_err(payload_error)
    }

    /// Decodes the JSON payload alone (no header, no checksum).
    pub fn decode_payload(payload: &[u8]) -> Result<Checkpoint, CheckpointError> {
        serde_json::from_slice(payload).map_err(|e| CheckpointError::Payload(e.to_string()))
    }

    /// Reads and decodes the checkpoint at `path` (not yet restored).
    pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Checkpoint::decode(&bytes)
    }
}

/// Bytes handed to the digest at a time by [`Checkpoint::encode_to`].
const DIGEST_CHUNK: usize = 1 << 14;

/// A writer that keeps only the length and CRC-32 of what passes through.
#[derive(Default)]
struct Digest {
    crc: crc32fast::Hasher,
    bytes: u64,
}

impl Write for Digest {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.crc.update(buf);
        self.bytes += buf.len() as u64;
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// Most actions a checkpoint may count: far beyond any run (2^53 sweeps of
/// a few thousand clusters), low enough that no counter can overflow.
const MAX_ACTIONS: u64 = 1 << 62;

/// The relations every run's counters keep from their start at zero: each
/// action is a stay, a translation (accepted or blocked) or a rolling
/// attempt; each attempt ends in at most one of no site, rejection, veto or
/// roll; every merge absorbs one of the n0 initial cells' clusters.
fn check_counters(c: &Counters, n0: usize) -> Result<(), String> {
    let sum = |parts: &[u64]| parts.iter().map(|&p| u128::from(p)).sum::<u128>();
    if c.actions > MAX_ACTIONS {
        return Err(format!(
            "counters: {} actions, more than the {MAX_ACTIONS} a run can take",
            c.actions
        ));
    }
    let kinds = sum(&[c.stays, c.moves, c.moves_blocked, c.roll_attempts]);
    if kinds > u128::from(c.actions) {
        return Err(format!(
            "counters: stays + moves + blocked moves + rolling attempts = {kinds} exceeds \
             the {} actions",
            c.actions
        ));
    }
    let ends = sum(&[c.roll_no_site, c.roll_rejected, c.roll_vetoed, c.rolls]);
    if ends > u128::from(c.roll_attempts) {
        return Err(format!(
            "counters: rolls without site, rejected, vetoed and accepted = {ends} exceed the \
             {} rolling attempts",
            c.roll_attempts
        ));
    }
    if c.merges >= n0 as u64 && c.merges > 0 {
        return Err(format!(
            "counters: {} merges, but n0 = {n0} cells can merge at most {} times",
            c.merges,
            n0.saturating_sub(1)
        ));
    }
    Ok(())
}

/// Checks the header line, the length and the checksum; returns the format
/// version (1 or [`FORMAT_VERSION`]) and the payload.
fn check_envelope(bytes: &[u8]) -> Result<(u32, &[u8]), CheckpointError> {
    let magic = format!("{MAGIC} ");
    let prefix = &bytes[..bytes.len().min(magic.len())];
    if !magic.as_bytes().starts_with(prefix) || bytes.is_empty() {
        return Err(CheckpointError::NotCellagg);
    }
    let head = &bytes[..bytes.len().min(MAX_HEADER)];
    let Some(end) = head.iter().position(|&b| b == b'\n') else {
        return Err(CheckpointError::BadHeader(
            String::from_utf8_lossy(head).into_owned(),
        ));
    };
    let line = std::str::from_utf8(&head[..end]).map_err(|_| {
        CheckpointError::BadHeader(String::from_utf8_lossy(&head[..end]).into_owned())
    })?;
    let payload = &bytes[end + 1..];
    let malformed = || CheckpointError::BadHeader(line.to_string());
    let mut words = line.split(' ');
    if words.next() != Some(MAGIC) {
        return Err(CheckpointError::NotCellagg);
    }
    let mut field = |key: &str| -> Result<&str, CheckpointError> {
        words
            .next()
            .and_then(|w| w.strip_prefix(key))
            .and_then(|w| w.strip_prefix('='))
            .ok_or_else(malformed)
    };
    let kind = field("kind")?;
    if kind != KIND {
        return Err(CheckpointError::WrongKind {
            found: kind.to_string(),
        });
    }
    let version: u32 = field("version")?.parse().map_err(|_| malformed())?;
    if version != FORMAT_VERSION && version != 1 {
        return Err(CheckpointError::Version { found: version });
    }
    let len: u64 = field("bytes")?.parse().map_err(|_| malformed())?;
    let crc_text = field("crc32")?;
    if crc_text.len() != 8 {
        return Err(malformed());
    }
    let crc = u32::from_str_radix(crc_text, 16).map_err(|_| malformed())?;
    if words.next().is_some() {
        return Err(malformed());
    }
    let found = payload.len() as u64;
    if found < len {
        return Err(CheckpointError::Truncated {
            expected: len,
            found,
        });
    }
    if found > len {
        return Err(CheckpointError::TrailingData { extra: found - len });
    }
    let actual = crc32fast::hash(payload);
    if actual != crc {
        return Err(CheckpointError::Checksum {
            expected: crc,
            found: actual,
        });
    }
    Ok((version, payload))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::EngineKind;

    fn small(kind: EngineKind) -> Simulation {
        let params = Params {
            l: 16,
            n0: 40,
            t_max: 50,
            ..Params::default()
        };
        let mut sim = Simulation::new(&params, kind).unwrap();
        sim.advance(7.0);
        sim
    }

    #[test]
    fn round_trip_is_exact_for_both_engines() {
        for kind in [EngineKind::Kmc, EngineKind::Sweep] {
            let sim = small(kind);
            let ck = Checkpoint::capture(&sim, SampleSpec::Lin(5), Some(10));
            let bytes = ck.encode();
            let back = Checkpoint::decode(&bytes).unwrap();
            assert_eq!(back, ck);
            let mut restored = back.restore().unwrap();
            let mut original = sim.clone();
            original.advance(30.0);
            restored.advance(30.0);
            assert_eq!(
                Checkpoint::capture(&original, SampleSpec::Lin(5), None),
                Checkpoint::capture(&restored, SampleSpec::Lin(5), None),
                "{kind}"
            );
        }
    }

    #[test]
    fn a_view_writes_the_bytes_of_a_capture() {
        for kind in [EngineKind::Kmc, EngineKind::KmcAttempts, EngineKind::Sweep] {
            let sim = small(kind);
            let (spec, every) = (SampleSpec::Lin(5), Some(10));
            let viewed = Checkpoint::view(&sim, spec, every).encode();
            assert_eq!(
                viewed,
                Checkpoint::capture(&sim, spec, every).encode(),
                "{kind}"
            );
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("c.ckpt");
            Checkpoint::view(&sim, spec, every).write(&path).unwrap();
            assert_eq!(
                std::fs::read(&path).unwrap(),
                viewed,
                "{kind}: streamed file"
            );
        }
    }

    #[test]
    fn damaged_files_are_refused_with_the_reason() {
        let bytes =
            Checkpoint::capture(&small(EngineKind::Kmc), SampleSpec::Log(20), None).encode();
        let err = |b: &[u8]| Checkpoint::decode(b).unwrap_err().to_string();
        assert!(err(&bytes[..bytes.len() - 10]).contains("truncated"));
        assert!(err(&bytes[..20]).contains("malformed header"));
        assert!(err(b"").contains("not a cellagg checkpoint"));
        assert!(err(b"{\"version\": 1}").contains("not a cellagg checkpoint"));
        let mut flipped = bytes.clone();
        let n = flipped.len();
        flipped[n - 5] ^= 0x01;
        assert!(err(&flipped).contains("checksum mismatch"));
        let text = String::from_utf8(bytes.clone()).unwrap();
        let other = text.replacen("version=2", "version=7", 1);
        assert!(err(other.as_bytes()).contains("unsupported checkpoint format version 7"));
        let other = text.replacen("kind=checkpoint", "kind=snapshot", 1);
        assert!(err(other.as_bytes()).contains("wrong kind of file"));
        let mut longer = bytes.clone();
        longer.push(b'\n');
        assert!(err(&longer).contains("unexpected bytes"));
    }

    #[test]
    fn inconsistent_content_is_refused() {
        let sim = small(EngineKind::Kmc);
        let ck = Checkpoint::capture(&sim, SampleSpec::Log(20), None);
        let mut moved = ck.clone();
        // Move a cell onto another cell's site.
        moved.clusters.cell_site[0] = moved.clusters.cell_site[1];
        let e = moved.restore().unwrap_err().to_string();
        assert!(e.contains("share site"), "{e}");
        let mut wrong_n0 = ck.clone();
        wrong_n0.params.n0 += 1;
        assert!(wrong_n0.restore().is_err());
        let mut late = ck.clone();
        late.time_bits = 1000.0f64.to_bits();
        assert!(late.restore().unwrap_err().to_string().contains("outside"));
        let mut cat = ck.clone();
        if let EngineCheckpoint::Kmc { catalogue, .. } = &mut cat.engine {
            catalogue.clear();
        }
        let e = cat.restore().unwrap_err().to_string();
        assert!(e.contains("not filed"), "{e}");
    }

    /// A `kmc` checkpoint holds the picks drawn ahead; damaged ones are
    /// refused, and a file without them (an earlier build's, which drew
    /// none) is read and continues by drawing them then.
    #[test]
    fn the_picks_drawn_ahead_are_saved_and_checked() {
        let sim = small(EngineKind::Kmc);
        let ck = Checkpoint::capture(&sim, SampleSpec::Log(20), None);
        let EngineCheckpoint::Kmc { drawn, .. } = &ck.engine else {
            panic!("a kmc checkpoint");
        };
        assert_eq!(drawn.len(), crate::engine::kmc::ahead::AHEAD);
        let edited = |edit: &dyn Fn(&mut Vec<[u64; 2]>)| {
            let mut c = ck.clone();
            if let EngineCheckpoint::Kmc { drawn, .. } = &mut c.engine {
                edit(drawn);
            }
            c
        };
        let e = edited(&|d| d.truncate(2))
            .restore()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("picks drawn ahead: 2 pending picks saved"),
            "{e}"
        );
        let e = edited(&|d| d[1][0] = 2.0f64.to_bits())
            .restore()
            .unwrap_err();
        assert!(e.to_string().contains("outside [0, 1)"), "{e}");
        let none = edited(&|d| d.clear());
        let text = String::from_utf8(none.encode()).unwrap();
        assert!(!text.contains("drawn"), "an empty ring is not written");
        let mut restored = Checkpoint::decode(text.as_bytes())
            .unwrap()
            .restore()
            .unwrap();
        restored.advance(30.0);
        restored.state.check_clusters().unwrap();
    }

    #[test]
    fn run_settings_and_counters_are_checked_like_a_fresh_run() {
        let ck = Checkpoint::capture(&small(EngineKind::Sweep), SampleSpec::Log(20), Some(10));
        ck.restore().unwrap();
        let refused = |edit: &dyn Fn(&mut Checkpoint), want: &str| {
            let mut c = ck.clone();
            edit(&mut c);
            let e = c.restore().unwrap_err().to_string();
            assert!(e.contains(want), "expected {want:?} in {e}");
        };
        refused(&|c| c.samples = SampleSpec::Lin(0), "lin:0");
        refused(&|c| c.samples = SampleSpec::Log(u32::MAX), "log:4294967295");
        refused(&|c| c.checkpoint_every = Some(0), "--checkpoint-every 0");
        refused(
            &|c| {
                c.params.t_max = 1 << 53;
                c.samples = SampleSpec::Lin(1);
            },
            "sample rows",
        );
        refused(&|c| c.counters.actions = u64::MAX, "actions");
        refused(&|c| c.counters.moves = c.counters.actions + 1, "exceeds");
        refused(
            &|c| c.counters.rolls = c.counters.roll_attempts + 1,
            "exceed",
        );
        refused(&|c| c.counters.merges = 40, "merges");
    }

    /// Re-signs a payload under a header of format `version`.
    fn signed(version: u32, payload: &[u8]) -> Vec<u8> {
        let crc = crc32fast::hash(payload);
        let mut out = format!(
            "{MAGIC} kind={KIND} version={version} bytes={} crc32={crc:08x}\n",
            payload.len()
        )
        .into_bytes();
        out.extend_from_slice(payload);
        out
    }

    #[test]
    fn version_1_files_are_read_and_control_ones_refused() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/checkpoints");
        // Version 1's event-driven engine is today's kmc-attempts.
        for (engine, kind) in [
            ("kmc", EngineKind::KmcAttempts),
            ("sweep", EngineKind::Sweep),
        ] {
            let bytes = std::fs::read(dir.join(format!("v1-{engine}.ckpt"))).unwrap();
            let ck = Checkpoint::decode(&bytes).unwrap();
            assert_eq!(ck.engine_kind(), kind);
            let mut sim = ck.restore().unwrap();
            sim.advance(40.0);
            sim.check_invariants().unwrap();
            // The same payload as a control's: refused, naming the variant.
            let (_, payload) = check_envelope(&bytes).unwrap();
            let text = String::from_utf8(payload.to_vec()).unwrap();
            let control =
                text.replacen("\"variant\":\"faithful\"", "\"variant\":\"ignore-veto\"", 1);
            assert_ne!(control, text);
            let e = Checkpoint::decode(&signed(1, control.as_bytes()))
                .unwrap_err()
                .to_string();
            assert!(e.contains("ignore-veto") && e.contains("control"), "{e}");
            // Version 2 has no variant fields at all.
            let e = Checkpoint::decode(&signed(2, payload))
                .unwrap_err()
                .to_string();
            assert!(e.contains("variant"), "{e}");
        }
    }
}
