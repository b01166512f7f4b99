//! Reading crackle recordings back with Rerun's own reader (its chunk store), for
//! `crackle compare` and the blueprint check: entity lists, scalar series on the `step`
//! timeline, and a canonical form of a blueprint.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use rerun::StoreKind;
use rerun::dataframe::ChunkStoreConfig;
use rerun::dataframe::external::arrow::array::{Array, Float64Array};
use rerun::dataframe::external::arrow::util::display::{ArrayFormatter, FormatOptions};
use rerun::dataframe::external::re_chunk_store::ChunkStore;

use crate::Error;

/// The length of the longest prefix of an RRD stream `bytes` that ends with a whole message:
/// its 12-byte stream header, then messages of a 16-byte header (kind, payload length, both
/// little-endian `u64`) and the payload, up to the end-of-stream message (after which the
/// footer's reads are of fixed size). Rerun's decoder reserves a message's stated length
/// before it reads it; a length cut short by a truncation, or made absurd by a flipped byte,
/// would have it reserve up to exabytes and abort the process. The decoder then sees a stream
/// that stops at a message boundary, and reads it as far as it goes. Also: whether the
/// end-of-stream message was reached.
fn whole_messages(bytes: &[u8]) -> (usize, bool) {
    const STREAM_HEADER: usize = 12;
    const MESSAGE_HEADER: usize = 16;
    const END: u64 = 0;
    let u64_at = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
    let mut at = STREAM_HEADER.min(bytes.len());
    while at + MESSAGE_HEADER <= bytes.len() {
        let (kind, len) = (u64_at(at), u64_at(at + 8));
        let left = (bytes.len() - at - MESSAGE_HEADER) as u64;
        if len > left {
            return (at, false);
        }
        at += MESSAGE_HEADER + len as usize;
        if kind == END {
            return (bytes.len(), true);
        }
    }
    (bytes.len(), false)
}

pub use super::entities::SUMMARY;

/// A recording (or blueprint) file, loaded.
pub struct Recording {
    path: PathBuf,
    /// Whether the stream ended with its end-of-stream message (written when the recording
    /// is closed): a file cut short by a full disk lacks it even when the summary got in.
    ended: bool,
    stores: Vec<(StoreKind, ChunkStore)>,
}

impl Recording {
    /// Loads `path`; a missing, truncated-at-the-header or foreign file is a format error
    /// naming the file.
    pub fn open(path: &Path) -> Result<Self, Error> {
        let bytes = std::fs::read(path).map_err(|e| Error::Io {
            path: path.to_path_buf(),
            message: format!("cannot open the recording: {e}"),
        })?;
        let (whole, ended) = whole_messages(&bytes);
        let mut file = std::io::Cursor::new(&bytes[..whole]);
        // Rerun's decoder can panic on a damaged file (a flipped byte in an Arrow buffer): that
        // is a corrupt input, not a crash, and the panic's own report is kept off stderr.
        let hook = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {}));
        let decoded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            ChunkStore::from_rrd_reader(&ChunkStoreConfig::DEFAULT, &mut file)
        }));
        std::panic::set_hook(hook);
        let stores = match decoded {
            Ok(Ok(stores)) => stores,
            Ok(Err(e)) => {
                return Err(Error::Format {
                    path: path.to_path_buf(),
                    message: format!("not a readable Rerun recording: {}", e.root_cause()),
                });
            }
            Err(_) => {
                return Err(Error::Format {
                    path: path.to_path_buf(),
                    message: "not a readable Rerun recording: its data is corrupt".into(),
                });
            }
        };
        if stores.is_empty() {
            return Err(Error::Format {
                path: path.to_path_buf(),
                message: "not a Rerun recording (no store in it)".into(),
            });
        }
        Ok(Recording {
            path: path.to_path_buf(),
            ended,
            stores: stores
                .into_iter()
                .map(|(id, store)| (id.kind(), store))
                .collect(),
        })
    }

    /// Loads `path` and checks that the recording is whole: it holds the run's summary (the
    /// last thing a run logs) and ends with the end-of-stream message, so that one cut short — by a full disk, or a process
    /// killed outright — is an error naming the file rather than a shorter run.
    pub fn open_complete(path: &Path) -> Result<Self, Error> {
        let rec = Self::open(path)?;
        if !rec.ended || !rec.entities().contains(SUMMARY) {
            return Err(Error::Format {
                path: path.to_path_buf(),
                message: format!(
                    "the recording is incomplete: it ends before the run's summary ({SUMMARY}) \
                     or its end-of-stream mark; it was cut short (a full disk, or a run killed \
                     outright)"
                ),
            });
        }
        Ok(rec)
    }

    /// The file it was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn of_kind(&self, kind: StoreKind) -> impl Iterator<Item = &ChunkStore> {
        self.stores
            .iter()
            .filter(move |(k, _)| *k == kind)
            .map(|(_, s)| s)
    }

    /// The entity paths of the recording's data (not of its blueprint).
    pub fn entities(&self) -> BTreeSet<String> {
        self.of_kind(StoreKind::Recording)
            .flat_map(|s| s.iter_physical_chunks())
            .map(|c| c.entity_path().to_string())
            .collect()
    }

    /// The scalar series logged at `entity` (e.g. `/curves/stress_mpa`), as `(step, value)`
    /// sorted by step (the last value wins when a step was logged twice).
    pub fn scalars(&self, entity: &str) -> Vec<(i64, f64)> {
        let step = rerun::dataframe::TimelineName::from_static_str("step");
        let mut series = BTreeMap::new();
        for chunk in self
            .of_kind(StoreKind::Recording)
            .flat_map(|s| s.iter_physical_chunks())
            .filter(|c| c.entity_path().to_string() == entity)
        {
            let Some(times) = chunk.timelines().get(&step) else {
                continue;
            };
            let times = times.times_raw();
            for column in chunk.components().0.values() {
                if column.descriptor.component.as_str() != "Scalars:scalars" {
                    continue;
                }
                let list = &column.list_array;
                for (row, &t) in times.iter().enumerate().take(list.len()) {
                    if list.is_null(row) {
                        continue;
                    }
                    let values = list.value(row);
                    if let Some(v) = values.as_any().downcast_ref::<Float64Array>()
                        && !v.is_empty()
                    {
                        series.insert(t, v.value(0));
                    }
                }
            }
        }
        series.into_iter().collect()
    }

    /// The blueprint stored in the file, one `(entity, component, value)` per component value
    /// (values as Arrow's formatter writes them, a list's items joined by `, `), in the order
    /// of its chunks.
    pub fn blueprint_values(&self) -> Vec<(String, String, String)> {
        self.values(StoreKind::Blueprint)
    }

    /// The same for the recording's static data and its data at every time, in the order of
    /// its chunks (a test reads a transform or a colour back with it).
    pub fn recording_values(&self) -> Vec<(String, String, String)> {
        self.values(StoreKind::Recording)
    }

    fn values(&self, kind: StoreKind) -> Vec<(String, String, String)> {
        let mut values_out = Vec::new();
        let options = FormatOptions::default();
        for chunk in self.of_kind(kind).flat_map(|s| s.iter_physical_chunks()) {
            let entity = chunk.entity_path().to_string();
            for column in chunk.components().0.values() {
                let name = column.descriptor.component.as_str().to_string();
                let list = &column.list_array;
                for row in 0..list.len() {
                    let value = if list.is_null(row) {
                        "null".to_string()
                    } else {
                        let values = list.value(row);
                        match ArrayFormatter::try_new(values.as_ref(), &options) {
                            Ok(f) => (0..values.len())
                                .map(|i| f.value(i).to_string())
                                .collect::<Vec<_>>()
                                .join(", "),
                            Err(e) => format!("<unformattable: {e}>"),
                        }
                    };
                    values_out.push((entity.clone(), name.clone(), value));
                }
            }
        }
        values_out
    }

    /// A canonical form of the blueprint stored in the file: one line per component value,
    /// `entity | component | value`, with the random ids of containers and views replaced by
    /// `<id>` (the root container's id bytes too), sorted. Two blueprints with the same layout
    /// give the same lines.
    pub fn blueprint_signature(&self) -> Vec<String> {
        let mut lines: Vec<String> = self
            .blueprint_values()
            .into_iter()
            .map(|(entity, name, value)| {
                // The root container is referred to by its raw id bytes.
                let value = if name.ends_with(":root_container") {
                    "<id>".to_string()
                } else {
                    mask_ids(&value)
                };
                format!("{} | {name} | {value}", mask_ids(&entity))
            })
            .collect();
        lines.sort();
        lines
    }
}

/// Replaces every UUID (8-4-4-4-12 hexadecimal digits) in `text` by `<id>`.
fn mask_ids(text: &str) -> String {
    let bytes = text.as_bytes();
    let groups = [8, 4, 4, 4, 12];
    let len = 36;
    let is_uuid = |s: &[u8]| {
        let mut i = 0;
        for (g, &n) in groups.iter().enumerate() {
            if !s[i..i + n].iter().all(u8::is_ascii_hexdigit) {
                return false;
            }
            i += n;
            if g < 4 {
                if s[i] != b'-' {
                    return false;
                }
                i += 1;
            }
        }
        true
    };
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < bytes.len() {
        if i + len <= bytes.len() && is_uuid(&bytes[i..i + len]) {
            out.push_str("<id>");
            i += len;
        } else {
            let c = text[i..].chars().next().expect("inside the string");
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::mask_ids;

    #[test]
    fn ids_are_masked_and_nothing_else() {
        assert_eq!(
            mask_ids("/container/67e55044-10b1-426f-9247-bb680e5fe0c8 | ξ 2.5"),
            "/container/<id> | ξ 2.5"
        );
        assert_eq!(
            mask_ids("67e55044-10b1-426f-9247"),
            "67e55044-10b1-426f-9247"
        );
    }
}
