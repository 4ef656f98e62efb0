//! Labelled speech folders in the shared layout: `metadata.tsv` (columns `utt speaker ...`),
//! `wav/<utt>.wav`, `align/<utt>.tsv` (header `start_s end_s phone`, ARPAbet + `sil`). A folder
//! may also be a parent of such folders, which are then read together.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A phone span of an alignment.
#[derive(Clone, Debug, PartialEq)]
pub struct PhoneSpan {
    /// Start, seconds.
    pub start_s: f64,
    /// End, seconds.
    pub end_s: f64,
    /// The phone as written.
    pub phone: String,
}

/// One labelled recording.
#[derive(Clone, Debug, PartialEq)]
pub struct Utterance {
    /// Utterance id (file stem).
    pub id: String,
    /// Speaker id from the metadata (the folder's name when absent).
    pub speaker: String,
    /// Name of the labelled folder it came from.
    pub set: String,
    /// The speaker's sex from the metadata (`M`, `F`; empty when not given).
    pub sex: String,
    /// The audio file.
    pub wav: PathBuf,
    /// The phone alignment.
    pub phones: Vec<PhoneSpan>,
}

impl Utterance {
    /// The phone whose span covers time `t` (the last one ending after `t`), or `sil`.
    pub fn phone_at(&self, t: f64) -> &str {
        // Spans are contiguous and sorted: binary search on the end times.
        let i = self.phones.partition_point(|p| p.end_s <= t);
        match self.phones.get(i) {
            Some(p) if p.start_s <= t => &p.phone,
            _ => "sil",
        }
    }
}

/// The labelled folders under `dir`: itself if it has `metadata.tsv`, else its sub-folders
/// that do (sorted by name).
pub fn find_sets(dir: &Path) -> Result<Vec<PathBuf>> {
    if dir.join("metadata.tsv").is_file() {
        return Ok(vec![dir.to_path_buf()]);
    }
    let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut subs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("metadata.tsv").is_file())
        .collect();
    subs.sort();
    if subs.is_empty() {
        return Err(Error::Parse {
            path: dir.to_path_buf(),
            reason: "no metadata.tsv here or in its sub-folders (expected the shared layout: metadata.tsv, wav/, align/)".into(),
        });
    }
    Ok(subs)
}

/// Reads an alignment file (`start end phone` per line, tab or space separated; a header line
/// is skipped).
pub fn read_alignment(path: &Path) -> Result<Vec<PhoneSpan>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut spans = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let parts: Vec<&str> = if line.contains('\t') {
            line.split('\t').collect()
        } else {
            line.split_whitespace().collect()
        };
        if parts.len() < 3 {
            continue;
        }
        let (Ok(start_s), Ok(end_s)) = (
            parts[0].trim().parse::<f64>(),
            parts[1].trim().parse::<f64>(),
        ) else {
            if n == 0 {
                continue; // header
            }
            return Err(Error::Parse {
                path: path.to_path_buf(),
                reason: format!("line {}: expected `start end phone`", n + 1),
            });
        };
        if !(start_s.is_finite() && end_s.is_finite()) {
            return Err(Error::Parse {
                path: path.to_path_buf(),
                reason: format!("line {}: times must be finite", n + 1),
            });
        }
        spans.push(PhoneSpan {
            start_s,
            end_s,
            phone: parts[2].trim().to_owned(),
        });
    }
    spans.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    Ok(spans)
}

/// Every utterance of the labelled folders under each of `dirs`, in order.
pub fn read_labelled(dirs: &[PathBuf]) -> Result<Vec<Utterance>> {
    let mut out = Vec::new();
    for dir in dirs {
        for set in find_sets(dir)? {
            let name = set
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let meta_path = set.join("metadata.tsv");
            let meta = std::fs::read_to_string(&meta_path).map_err(|e| Error::io(&meta_path, e))?;
            let mut lines = meta.lines();
            let header: Vec<&str> = lines.next().unwrap_or("").split('\t').collect();
            let col = |name: &str| header.iter().position(|h| h.trim() == name);
            let Some(utt_col) = col("utt") else {
                return Err(Error::Parse {
                    path: meta_path,
                    reason: "no `utt` column in the header".into(),
                });
            };
            let speaker_col = col("speaker");
            let sex_col = col("sex");
            for line in lines.filter(|l| !l.trim().is_empty()) {
                let cols: Vec<&str> = line.split('\t').collect();
                let Some(id) = cols.get(utt_col).map(|s| s.trim().to_owned()) else {
                    continue;
                };
                let speaker = speaker_col
                    .and_then(|c| cols.get(c))
                    .map(|s| s.trim().to_owned())
                    .unwrap_or_else(|| name.clone());
                let sex = sex_col
                    .and_then(|c| cols.get(c))
                    .map(|s| s.trim().to_owned())
                    .unwrap_or_default();
                let phones = read_alignment(&set.join("align").join(format!("{id}.tsv")))?;
                out.push(Utterance {
                    wav: set.join("wav").join(format!("{id}.wav")),
                    id,
                    speaker,
                    sex,
                    set: name.clone(),
                    phones,
                });
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_folder_and_finds_phones_by_time() {
        let dir = tempfile::tempdir().unwrap();
        let set = dir.path().join("tiny");
        std::fs::create_dir_all(set.join("align")).unwrap();
        std::fs::write(set.join("metadata.tsv"), "utt\tspeaker\tsex\nu1\tbob\tM\n").unwrap();
        std::fs::write(
            set.join("align/u1.tsv"),
            "start_s\tend_s\tphone\n0.000\t0.100\tsil\n0.100\t0.250\tHH\n0.250\t0.400\tAY1\n",
        )
        .unwrap();
        let utts = read_labelled(&[dir.path().to_path_buf()]).unwrap();
        assert_eq!(utts.len(), 1);
        let u = &utts[0];
        assert_eq!(
            (
                u.id.as_str(),
                u.speaker.as_str(),
                u.set.as_str(),
                u.sex.as_str()
            ),
            ("u1", "bob", "tiny", "M")
        );
        assert_eq!(u.phone_at(0.05), "sil");
        assert_eq!(u.phone_at(0.1), "HH");
        assert_eq!(u.phone_at(0.3), "AY1");
        assert_eq!(u.phone_at(0.5), "sil");
        let err = read_labelled(&[set.join("align")]).unwrap_err().to_string();
        assert!(err.contains("no metadata.tsv"), "{err}");
    }
}
