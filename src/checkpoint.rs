//! Checkpoints of a compression run: the settings, the sample and the dynamic state
//! ([`CompressionState`]) in one versioned binary record, so that a run continues from it
//! with the same bits as if it had never stopped. Bytes in, bytes out: the file is the
//! command line's business.
//!
//! Layout: the magic `CRACKLE-CHECKPOINT\n`, the format version (u32, little endian), the
//! [`Checkpoint`] in postcard's serde format (floats as their little-endian bits, so that a
//! run resumes to the same bits), and a CRC-32 of everything before it (u32, little endian).
//! A file of another format version, a truncated or altered one, is refused with a message
//! that says which.

use std::io::Write;

use serde::{Deserialize, Serialize};

use crate::compression::{CompressionState, CompressionStateView};
use crate::sample::Packing;

/// The magic bytes a checkpoint starts with.
pub const MAGIC: &[u8] = b"CRACKLE-CHECKPOINT\n";
/// The format version this crackle writes (it reads [`VERSION_2`] too).
pub const VERSION: u32 = 3;

/// The format before the recording's frame count was kept: read, with no frame count.
pub const VERSION_2: u32 = 2;

/// Everything a run needs to continue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// crackle's version that wrote it.
    pub crackle_version: String,
    /// The resolved configuration, as TOML.
    pub config_toml: String,
    /// The sample.
    pub packing: Packing,
    /// The dynamic state.
    pub state: CompressionState,
    /// The particle frames the run's recording was asked for (`crackle run --frames`), so that
    /// a resumed run goes on recording at the same interval; `None` from a version-2 file.
    pub frames: Option<u64>,
}

/// A [`Checkpoint`] borrowed from a running compression: written with [`write`], it gives the
/// bytes of [`encode`] without a copy of the sample or the state, so that the checkpoint of a
/// million grains costs no memory beside the run's (a copied one cost 0.56 GB there).
#[derive(Debug, Clone, Serialize)]
pub struct CheckpointView<'a> {
    /// crackle's version that writes it.
    pub crackle_version: &'a str,
    /// The resolved configuration, as TOML.
    pub config_toml: &'a str,
    /// The sample.
    pub packing: &'a Packing,
    /// The dynamic state.
    pub state: CompressionStateView<'a>,
    /// The particle frames the run's recording was asked for.
    pub frames: Option<u64>,
}

impl Checkpoint {
    /// This checkpoint, borrowed.
    pub fn view(&self) -> CheckpointView<'_> {
        CheckpointView {
            crackle_version: &self.crackle_version,
            config_toml: &self.config_toml,
            packing: &self.packing,
            state: self.state.view(),
            frames: self.frames,
        }
    }
}

/// The layout of version 2: the same, without the frame count.
#[derive(Deserialize)]
struct CheckpointV2 {
    crackle_version: String,
    config_toml: String,
    packing: Packing,
    state: CompressionState,
}

/// Why a checkpoint cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CheckpointError {
    /// Not a checkpoint at all.
    #[error("not a crackle checkpoint")]
    NotACheckpoint,
    /// Another format version.
    #[error(
        "checkpoint format version {found}, but this crackle reads versions {VERSION_2} and {VERSION}"
    )]
    Version {
        /// The file's version.
        found: u32,
    },
    /// Cut short or altered.
    #[error("truncated or corrupt checkpoint ({0})")]
    Corrupt(String),
}

/// The checkpoint as bytes.
pub fn encode(c: &Checkpoint) -> Vec<u8> {
    // Writing plain data into a growing buffer has no failure mode.
    write(&c.view(), Vec::new()).expect("a checkpoint serializes")
}

/// Writes the checkpoint `c` to `w` as it is serialized (the layout of the module's header),
/// and hands `w` back.
pub fn write<W: std::io::Write>(c: &CheckpointView<'_>, w: W) -> std::io::Result<W> {
    let failed = std::cell::RefCell::new(None);
    // postcard writes a byte at a time: the checksum sees the buffer's blocks.
    let mut w = std::io::BufWriter::with_capacity(
        1 << 16,
        Summed {
            inner: w,
            sum: crc32fast::Hasher::new(),
            failed: &failed,
        },
    );
    w.write_all(MAGIC)?;
    w.write_all(&VERSION.to_le_bytes())?;
    let w = postcard::to_io(c, w).map_err(|e| {
        // postcard reports a failed write without its cause: the writer kept it.
        failed
            .take()
            .unwrap_or_else(|| std::io::Error::other(e.to_string()))
    })?;
    let Summed { mut inner, sum, .. } = w.into_inner().map_err(|e| e.into_error())?;
    inner.write_all(&sum.finalize().to_le_bytes())?;
    Ok(inner)
}

/// A writer that keeps the CRC-32 of what went through it, and the first error of `inner`.
struct Summed<'e, W> {
    inner: W,
    sum: crc32fast::Hasher,
    failed: &'e std::cell::RefCell<Option<std::io::Error>>,
}

impl<W: std::io::Write> std::io::Write for Summed<'_, W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self.inner.write(buf) {
            Ok(n) => {
                self.sum.update(&buf[..n]);
                Ok(n)
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Err(e),
            Err(e) => {
                let again = std::io::Error::new(e.kind(), e.to_string());
                self.failed.borrow_mut().get_or_insert(e);
                Err(again)
            }
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Reads a checkpoint back.
pub fn decode(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
    if !bytes.starts_with(MAGIC) {
        return Err(CheckpointError::NotACheckpoint);
    }
    let header = MAGIC.len() + 4;
    let found = bytes
        .get(MAGIC.len()..header)
        .map(|v| u32::from_le_bytes(v.try_into().expect("4 bytes")))
        .ok_or_else(|| CheckpointError::Corrupt("too short".into()))?;
    if found != VERSION && found != VERSION_2 {
        return Err(CheckpointError::Version { found });
    }
    if bytes.len() < header + 4 {
        return Err(CheckpointError::Corrupt("too short".into()));
    }
    let (body, sum) = bytes.split_at(bytes.len() - 4);
    if crc32fast::hash(body) != u32::from_le_bytes(sum.try_into().expect("4 bytes")) {
        return Err(CheckpointError::Corrupt("checksum mismatch".into()));
    }
    let corrupt = |e: postcard::Error| CheckpointError::Corrupt(e.to_string());
    let (c, rest) = if found == VERSION_2 {
        let (v2, rest) =
            postcard::take_from_bytes::<CheckpointV2>(&body[header..]).map_err(corrupt)?;
        let c = Checkpoint {
            crackle_version: v2.crackle_version,
            config_toml: v2.config_toml,
            packing: v2.packing,
            state: v2.state,
            frames: None,
        };
        (c, rest)
    } else {
        postcard::take_from_bytes::<Checkpoint>(&body[header..]).map_err(corrupt)?
    };
    if !rest.is_empty() {
        return Err(CheckpointError::Corrupt(format!(
            "{} bytes left over",
            rest.len()
        )));
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};

    use super::*;
    use crate::bonds::beam::Dominant;
    use crate::compression::StressPoint;
    use crate::contacts::ContactList;
    use crate::engine::{BeamBreak, EngineState, Motion};

    /// Values whose bits a careless float format would not keep: a negative zero, a
    /// subnormal, the largest float, a quaternion a hair off unit norm.
    fn awkward() -> Checkpoint {
        let odd = [-0.0, f64::MIN_POSITIVE / 3.0, f64::MAX, 1.0 / 3.0];
        let v = |k: usize| Vector3::new(odd[k % 4], odd[(k + 1) % 4], odd[(k + 2) % 4]);
        let q = UnitQuaternion::new_unchecked(Quaternion::new(1.0 + 1e-16, 0.0, -0.0, 1e-300));
        let mut motion = Motion::at_rest(&[v(0), v(1)]);
        motion.x3 = vec![v(2), v(3)];
        motion.q = vec![q, UnitQuaternion::identity()];
        motion.w2 = vec![v(1), v(2)];
        Checkpoint {
            crackle_version: "0.1.0".into(),
            config_toml: "[sample]\nseed = 7\n".into(),
            packing: Packing {
                positions: vec![v(0), v(1)],
                radii: vec![odd[1], odd[3]],
                diameter_m: 1e-3,
                height_m: 2.3e-3,
                r_min_m: 1e-5,
            },
            state: CompressionState {
                engine: EngineState {
                    step: u64::MAX - 1,
                    started: true,
                    contact_rebuilds: 3,
                    motion,
                    intact: vec![true, false, true],
                    contacts: ContactList {
                        pairs: vec![(0, 1)],
                        built_at: vec![v(3), v(0)],
                        offsets: vec![0, 1, 1],
                        incidence: vec![(0, true)],
                        history: vec![v(2)],
                    },
                },
                broken: 1,
                peak: (odd[3], 17),
                stress: -0.0,
                work_in: odd[1],
                curve: vec![StressPoint {
                    step: 10,
                    time_s: 1e-7,
                    strain: odd[3],
                    stress_pa: 3.5e7,
                    damage: 0.5,
                    broken_beams: 1,
                    kinetic_energy_j: odd[1],
                    contact_pairs: 1,
                }],
                breaks: vec![BeamBreak {
                    step: 9,
                    beam: 1,
                    midpoint: [odd[0], odd[1], odd[2]],
                    dominant: Dominant::Bending,
                    energy_j: odd[3],
                }],
            },
            frames: Some(40),
        }
    }

    #[test]
    fn a_version_2_checkpoint_reads_without_its_frame_count() {
        // Version 2 is version 3 without the last field: the same fields, in order.
        let c = awkward();
        let fields =
            postcard::to_allocvec(&(&c.crackle_version, &c.config_toml, &c.packing, &c.state))
                .unwrap();
        let mut bytes = [MAGIC, &VERSION_2.to_le_bytes(), &fields].concat();
        bytes.extend_from_slice(&crc32fast::hash(&bytes).to_le_bytes());
        let back = decode(&bytes).unwrap();
        assert_eq!(back.frames, None);
        assert_eq!(
            Checkpoint {
                frames: c.frames,
                ..back
            },
            c
        );
    }

    #[test]
    fn a_checkpoint_reads_back_to_the_same_bits() {
        let c = awkward();
        let bytes = encode(&c);
        let back = decode(&bytes).unwrap();
        // PartialEq would let -0.0 equal 0.0: compare the encodings, then the bits.
        assert_eq!(encode(&back), bytes);
        assert_eq!(back, c);
        assert_eq!(back.state.stress.to_bits(), (-0.0f64).to_bits());
        let q = back.state.engine.motion.q[0].quaternion().coords;
        let q0 = c.state.engine.motion.q[0].quaternion().coords;
        for k in 0..4 {
            assert_eq!(q[k].to_bits(), q0[k].to_bits());
        }
    }

    /// A writer that takes `room` bytes, then fails as a full disk does.
    #[derive(Debug)]
    struct Full {
        room: usize,
    }

    impl std::io::Write for Full {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.room == 0 {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::StorageFull,
                    "no space left on device",
                ));
            }
            let n = buf.len().min(self.room);
            self.room -= n;
            Ok(n)
        }

        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_failed_write_says_why_wherever_it_fails() {
        let c = awkward();
        let len = encode(&c).len();
        // In the header, in the body, and at the checksum.
        for room in [3, MAGIC.len() + 10, len - 2] {
            let e = write(&c.view(), Full { room }).unwrap_err();
            assert_eq!(e.kind(), std::io::ErrorKind::StorageFull, "room {room}");
            assert!(e.to_string().contains("no space left"), "room {room}: {e}");
        }
        assert!(write(&c.view(), Full { room: len }).is_ok());
    }

    #[test]
    fn every_cut_and_every_flipped_byte_is_refused() {
        let bytes = encode(&awkward());
        for n in 0..bytes.len() {
            assert!(
                decode(&bytes[..n]).is_err(),
                "cut at {n} of {}",
                bytes.len()
            );
        }
        for at in 0..bytes.len() {
            let mut b = bytes.clone();
            b[at] ^= 0x10;
            assert!(decode(&b).is_err(), "byte {at} flipped");
        }
        let mut other = bytes.clone();
        other[MAGIC.len()..MAGIC.len() + 4].copy_from_slice(&(VERSION + 1).to_le_bytes());
        assert_eq!(
            decode(&other),
            Err(CheckpointError::Version { found: VERSION + 1 })
        );
    }
}
