//! Checkpoints of a compression run: the settings, the sample and the dynamic state
//! ([`CompressionState`]) in one versioned binary record, so that a run continues from it
//! with the same bits as if it had never stopped. Bytes in, bytes out: the file is the
//! command line's business.
//!
//! Layout (little endian): the magic `CRACKLE-CHECKPOINT\n`, the format version (u32), then
//! length-prefixed sections, and an FNV-1a 64 checksum of everything before it. A file of
//! another format version, a truncated or altered one, is refused with a message that says
//! which.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::bonds::beam::Dominant;
use crate::compression::{CompressionState, StressPoint};
use crate::contacts::ContactList;
use crate::engine::{BeamBreak, EngineState, Motion};
use crate::sample::Packing;

/// The magic bytes a checkpoint starts with.
pub const MAGIC: &[u8] = b"CRACKLE-CHECKPOINT\n";
/// The format version this crackle writes and reads.
pub const VERSION: u32 = 1;

/// Everything a run needs to continue.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// crackle's version that wrote it.
    pub crackle_version: String,
    /// The resolved configuration, as TOML.
    pub config_toml: String,
    /// The sample.
    pub packing: Packing,
    /// The dynamic state.
    pub state: CompressionState,
}

/// Why a checkpoint cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CheckpointError {
    /// Not a checkpoint at all.
    #[error("not a crackle checkpoint")]
    NotACheckpoint,
    /// Another format version.
    #[error("checkpoint format version {found}, but this crackle reads version {VERSION}")]
    Version {
        /// The file's version.
        found: u32,
    },
    /// Cut short or altered.
    #[error("truncated or corrupt checkpoint ({0})")]
    Corrupt(String),
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

struct Writer(Vec<u8>);

impl Writer {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    fn len(&mut self, n: usize) {
        self.u64(n as u64);
    }
    fn str(&mut self, s: &str) {
        self.len(s.len());
        self.0.extend_from_slice(s.as_bytes());
    }
    fn vec3s(&mut self, v: &[Vector3<f64>]) {
        self.len(v.len());
        for x in v {
            self.f64(x.x);
            self.f64(x.y);
            self.f64(x.z);
        }
    }
    fn f64s(&mut self, v: &[f64]) {
        self.len(v.len());
        for &x in v {
            self.f64(x);
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], CheckpointError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| {
                CheckpointError::Corrupt(format!("ends at byte {}", self.bytes.len()))
            })?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self) -> Result<u8, CheckpointError> {
        Ok(self.take(1)?[0])
    }
    fn u32(&mut self) -> Result<u32, CheckpointError> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn u64(&mut self) -> Result<u64, CheckpointError> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn f64(&mut self) -> Result<f64, CheckpointError> {
        Ok(f64::from_bits(self.u64()?))
    }
    /// A count of items of `item_bytes` each, checked against what is left (so that a
    /// corrupt length cannot ask for terabytes).
    fn len(&mut self, item_bytes: usize) -> Result<usize, CheckpointError> {
        let n = self.u64()?;
        let left = (self.bytes.len() - self.at) as u64;
        if n.saturating_mul(item_bytes.max(1) as u64) > left {
            return Err(CheckpointError::Corrupt(format!(
                "a section of {n} items does not fit in the {left} bytes left"
            )));
        }
        Ok(n as usize)
    }
    fn str(&mut self) -> Result<String, CheckpointError> {
        let n = self.len(1)?;
        String::from_utf8(self.take(n)?.to_vec())
            .map_err(|_| CheckpointError::Corrupt("text that is not UTF-8".into()))
    }
    fn vec3s(&mut self) -> Result<Vec<Vector3<f64>>, CheckpointError> {
        let n = self.len(24)?;
        (0..n)
            .map(|_| Ok(Vector3::new(self.f64()?, self.f64()?, self.f64()?)))
            .collect()
    }
    fn f64s(&mut self) -> Result<Vec<f64>, CheckpointError> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
}

/// The checkpoint as bytes.
pub fn encode(c: &Checkpoint) -> Vec<u8> {
    let mut w = Writer(Vec::new());
    w.0.extend_from_slice(MAGIC);
    w.u32(VERSION);
    w.str(&c.crackle_version);
    w.str(&c.config_toml);
    let p = &c.packing;
    w.vec3s(&p.positions);
    w.f64s(&p.radii);
    w.f64(p.diameter_m);
    w.f64(p.height_m);
    w.f64(p.r_min_m);
    let s = &c.state;
    let e = &s.engine;
    w.u64(e.step);
    w.u8(e.started as u8);
    w.u64(e.contact_rebuilds);
    let m = &e.motion;
    for v in [&m.pos, &m.x1, &m.x2, &m.x3] {
        w.vec3s(v);
    }
    w.len(m.q.len());
    for q in &m.q {
        let q = q.quaternion();
        for x in [q.w, q.i, q.j, q.k] {
            w.f64(x);
        }
    }
    for v in [&m.w0, &m.w1, &m.w2, &m.w3] {
        w.vec3s(v);
    }
    w.len(e.intact.len());
    for &b in &e.intact {
        w.u8(b as u8);
    }
    let cl = &e.contacts;
    w.len(cl.pairs.len());
    for &(i, j) in &cl.pairs {
        w.u32(i);
        w.u32(j);
    }
    w.vec3s(&cl.built_at);
    w.len(cl.offsets.len());
    for &o in &cl.offsets {
        w.u64(o as u64);
    }
    w.len(cl.incidence.len());
    for &(k, first) in &cl.incidence {
        w.u32(k);
        w.u8(first as u8);
    }
    w.vec3s(&cl.history);
    w.u64(s.broken as u64);
    w.f64(s.peak.0);
    w.u64(s.peak.1);
    w.f64(s.stress);
    w.f64(s.work_in);
    w.len(s.curve.len());
    for p in &s.curve {
        w.u64(p.step);
        w.f64(p.time_s);
        w.f64(p.strain);
        w.f64(p.stress_pa);
        w.f64(p.damage);
        w.u64(p.broken_beams as u64);
        w.f64(p.kinetic_energy_j);
        w.u64(p.contact_pairs as u64);
    }
    w.len(s.breaks.len());
    for b in &s.breaks {
        w.u64(b.step);
        w.u32(b.beam);
        for x in b.midpoint {
            w.f64(x);
        }
        w.u8(match b.dominant {
            Dominant::Stretching => 0,
            Dominant::Bending => 1,
        });
        w.f64(b.energy_j);
    }
    let sum = fnv1a(&w.0);
    w.u64(sum);
    w.0
}

/// Reads a checkpoint back.
pub fn decode(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
    if !bytes.starts_with(MAGIC) {
        return Err(CheckpointError::NotACheckpoint);
    }
    let mut r = Reader {
        bytes,
        at: MAGIC.len(),
    };
    let found = r.u32()?;
    if found != VERSION {
        return Err(CheckpointError::Version { found });
    }
    if bytes.len() < MAGIC.len() + 12 {
        return Err(CheckpointError::Corrupt("too short".into()));
    }
    let body = &bytes[..bytes.len() - 8];
    let stored = u64::from_le_bytes(bytes[bytes.len() - 8..].try_into().expect("8 bytes"));
    if fnv1a(body) != stored {
        return Err(CheckpointError::Corrupt("checksum mismatch".into()));
    }
    let mut r = Reader {
        bytes: body,
        at: MAGIC.len() + 4,
    };
    let crackle_version = r.str()?;
    let config_toml = r.str()?;
    let packing = Packing {
        positions: r.vec3s()?,
        radii: r.f64s()?,
        diameter_m: r.f64()?,
        height_m: r.f64()?,
        r_min_m: r.f64()?,
    };
    let step = r.u64()?;
    let started = r.u8()? != 0;
    let contact_rebuilds = r.u64()?;
    let (pos, x1, x2, x3) = (r.vec3s()?, r.vec3s()?, r.vec3s()?, r.vec3s()?);
    let nq = r.len(32)?;
    let q = (0..nq)
        .map(|_| {
            let (w, i, j, k) = (r.f64()?, r.f64()?, r.f64()?, r.f64()?);
            // The stored quaternion is already unit: keep its bits.
            Ok(UnitQuaternion::new_unchecked(Quaternion::new(w, i, j, k)))
        })
        .collect::<Result<Vec<_>, CheckpointError>>()?;
    let (w0, w1, w2, w3) = (r.vec3s()?, r.vec3s()?, r.vec3s()?, r.vec3s()?);
    let nb = r.len(1)?;
    let intact = (0..nb)
        .map(|_| r.u8().map(|b| b != 0))
        .collect::<Result<Vec<_>, _>>()?;
    let np = r.len(8)?;
    let pairs = (0..np)
        .map(|_| Ok((r.u32()?, r.u32()?)))
        .collect::<Result<Vec<_>, CheckpointError>>()?;
    let built_at = r.vec3s()?;
    let no = r.len(8)?;
    let offsets = (0..no)
        .map(|_| r.u64().map(|o| o as usize))
        .collect::<Result<Vec<_>, _>>()?;
    let ni = r.len(5)?;
    let incidence = (0..ni)
        .map(|_| Ok((r.u32()?, r.u8()? != 0)))
        .collect::<Result<Vec<_>, CheckpointError>>()?;
    let history = r.vec3s()?;
    let broken = r.u64()? as usize;
    let peak = (r.f64()?, r.u64()?);
    let stress = r.f64()?;
    let work_in = r.f64()?;
    let nc = r.len(64)?;
    let curve = (0..nc)
        .map(|_| {
            Ok(StressPoint {
                step: r.u64()?,
                time_s: r.f64()?,
                strain: r.f64()?,
                stress_pa: r.f64()?,
                damage: r.f64()?,
                broken_beams: r.u64()? as usize,
                kinetic_energy_j: r.f64()?,
                contact_pairs: r.u64()? as usize,
            })
        })
        .collect::<Result<Vec<_>, CheckpointError>>()?;
    let nbr = r.len(45)?;
    let breaks = (0..nbr)
        .map(|_| {
            Ok(BeamBreak {
                step: r.u64()?,
                beam: r.u32()?,
                midpoint: [r.f64()?, r.f64()?, r.f64()?],
                dominant: match r.u8()? {
                    0 => Dominant::Stretching,
                    1 => Dominant::Bending,
                    d => return Err(CheckpointError::Corrupt(format!("break term {d}"))),
                },
                energy_j: r.f64()?,
            })
        })
        .collect::<Result<Vec<_>, CheckpointError>>()?;
    if r.at != body.len() {
        return Err(CheckpointError::Corrupt(format!(
            "{} bytes left over",
            body.len() - r.at
        )));
    }
    Ok(Checkpoint {
        crackle_version,
        config_toml,
        packing,
        state: CompressionState {
            engine: EngineState {
                step,
                started,
                contact_rebuilds,
                motion: Motion {
                    pos,
                    x1,
                    x2,
                    x3,
                    q,
                    w0,
                    w1,
                    w2,
                    w3,
                },
                intact,
                contacts: ContactList {
                    pairs,
                    built_at,
                    offsets,
                    incidence,
                    history,
                },
            },
            broken,
            peak,
            stress,
            work_in,
            curve,
            breaks,
        },
    })
}
