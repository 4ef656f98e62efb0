//! `lpvox lipsync --text / --text-file / -d / --text-dir`: the transcript mode's flags (issue 11).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use lpvox::AnalysisConfig;
use lpvox::lipsync::training::PreparedUtterance;
use lpvox::lipsync::training::{self as text_eval, WordBoundaries};
use lpvox::lipsync::{
    LipSyncConfig, LipSyncResult, ReferenceSet, lipsync_file, lipsync_file_with_text,
    lipsync_frames_with_text,
};

use crate::batch::{Plan, usage};

/// The words spoken: the lip-sync places them (word and phone timing) and follows them.
#[derive(Args, Debug, Clone, Default)]
#[command(next_help_heading = "Transcript")]
pub struct TextArgs {
    /// The words spoken (one input): words and phones are timed, and the script and mouth shapes follow them
    #[arg(long, value_name = "TEXT", conflicts_with_all = ["text_file", "text_dir"])]
    pub text: Option<String>,
    /// The words spoken, from a UTF-8 text file (one input); -d/--dialog-file as in Rhubarb
    #[arg(
        long = "text-file",
        short = 'd',
        visible_alias = "dialog-file",
        alias = "dialogFile",
        value_name = "FILE",
        conflicts_with = "text_dir"
    )]
    pub text_file: Option<PathBuf>,
    /// Each input's words from DIR/<the input's path relative to its folder input, with .txt> (an input without one is lip-synced without text, with a note)
    #[arg(long = "text-dir", value_name = "DIR")]
    pub text_dir: Option<PathBuf>,
}

/// Where each input's text comes from, decided before any file runs.
pub enum TextSource {
    /// No text: the lip-sync as without the transcript mode.
    None,
    /// One text for the one input.
    One(String),
    /// `DIR/<relative path>.txt` per input; the folder inputs give the relative paths.
    Dir { dir: PathBuf, folders: Vec<PathBuf> },
}

/// A text file's contents: UTF-8 (a byte-order mark dropped), or a one-line error naming the
/// file and the first bad byte.
pub fn read_text(path: &Path) -> Result<String> {
    let bytes =
        std::fs::read(path).with_context(|| format!("reading text file {}", path.display()))?;
    match String::from_utf8(bytes) {
        Ok(mut s) => {
            if s.starts_with('\u{feff}') {
                s.drain(..3);
            }
            Ok(s)
        }
        Err(e) => anyhow::bail!(
            "{}: not UTF-8 text (invalid byte at offset {}); save it as UTF-8",
            path.display(),
            e.utf8_error().valid_up_to()
        ),
    }
}

impl TextArgs {
    /// The text source for `plan`, made from the `inputs` named on the command line.
    pub fn source(&self, inputs: &[PathBuf], plan: &Plan) -> Result<TextSource> {
        let one = |text: String| {
            if plan.jobs.len() > 1 {
                return usage(format!(
                    "--text and --text-file/-d give the words of one input, not {}; use --text-dir DIR for a batch",
                    plan.jobs.len()
                ));
            }
            Ok(TextSource::One(text))
        };
        if let Some(text) = &self.text {
            return one(text.clone());
        }
        if let Some(path) = &self.text_file {
            return one(read_text(path)?);
        }
        if let Some(dir) = &self.text_dir {
            if !dir.is_dir() {
                anyhow::bail!("--text-dir {}: not a folder", dir.display());
            }
            return Ok(TextSource::Dir {
                dir: dir.clone(),
                folders: inputs.iter().filter(|p| p.is_dir()).cloned().collect(),
            });
        }
        Ok(TextSource::None)
    }
}

impl TextSource {
    /// The text file of `input` under `dir`: its path relative to the folder input it was
    /// found in (else its file name), with `.txt`.
    fn file_for(dir: &Path, folders: &[PathBuf], input: &Path) -> PathBuf {
        let relative = folders
            .iter()
            .find_map(|f| input.strip_prefix(f).ok())
            .map(Path::to_path_buf)
            .unwrap_or_else(|| input.file_name().map(PathBuf::from).unwrap_or_default());
        dir.join(relative).with_extension("txt")
    }

    /// The lip-sync of `input` with its text, if any, and a note (the transcript's and
    /// aligner's notes, or that no text file was found).
    pub fn lipsync(
        &self,
        input: &Path,
        analysis: AnalysisConfig,
        refs: &ReferenceSet,
        config: &LipSyncConfig,
    ) -> Result<(LipSyncResult, Option<String>)> {
        let text = match self {
            TextSource::None => return Ok((lipsync_file(input, analysis, refs, config)?, None)),
            TextSource::One(text) => text.clone(),
            TextSource::Dir { dir, folders } => {
                let path = Self::file_for(dir, folders, input);
                if !path.is_file() {
                    let result = lipsync_file(input, analysis, refs, config)?;
                    let note = format!(
                        "{}: no text file {}; lip-synced without text",
                        input.display(),
                        path.display()
                    );
                    return Ok((result, Some(note)));
                }
                read_text(&path)?
            }
        };
        let r = lipsync_file_with_text(input, analysis, refs, config, &text)?;
        let note =
            (!r.notes.is_empty()).then(|| format!("{}: {}", input.display(), r.notes.join("; ")));
        Ok((r.result, note))
    }
}

/// `lpvox eval --text`: word-boundary counts by speaker, over every file scored.
#[derive(Default)]
pub struct WordTallies {
    by_speaker: std::sync::Mutex<std::collections::BTreeMap<String, WordBoundaries>>,
}

impl WordTallies {
    fn add(&self, speaker: &str, t: WordBoundaries) {
        let mut m = self.by_speaker.lock().unwrap_or_else(|e| e.into_inner());
        m.entry(speaker.to_owned()).or_default().add(t);
    }

    fn snapshot(&self) -> std::collections::BTreeMap<String, WordBoundaries> {
        self.by_speaker
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    fn pooled(m: &std::collections::BTreeMap<String, WordBoundaries>) -> WordBoundaries {
        let mut all = WordBoundaries::default();
        for t in m.values() {
            all.add(*t);
        }
        all
    }

    fn macro_mean(
        m: &std::collections::BTreeMap<String, WordBoundaries>,
        f: impl Fn(&WordBoundaries) -> Option<f64>,
    ) -> Option<f64> {
        let v: Vec<f64> = m.values().filter_map(f).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// The per-speaker, pooled and macro table.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let m = self.snapshot();
        let f = |x: Option<f64>| x.map_or_else(|| "-".to_owned(), |v| format!("{v:.3}"));
        let mut s = String::from(
            "word boundaries (share of labelled starts and ends within 20 / 50 ms; precision: of the placed words' within 50 ms)\n",
        );
        let _ = writeln!(
            s,
            "{:<14} {:>9} {:>9} {:>9} {:>10} {:>9}",
            "speaker", "labelled", "<=20ms", "<=50ms", "prec<=50", "placed"
        );
        let row = |s: &mut String, name: &str, t: &WordBoundaries| {
            let _ = writeln!(
                s,
                "{:<14} {:>9} {:>9} {:>9} {:>10} {:>9}",
                name,
                t.labelled,
                f(t.recall_20ms()),
                f(t.recall_50ms()),
                f(t.precision_50ms()),
                t.predicted
            );
        };
        for (speaker, t) in &m {
            row(&mut s, speaker, t);
        }
        row(&mut s, "pooled", &Self::pooled(&m));
        let _ = writeln!(
            s,
            "{:<14} {:>9} {:>9} {:>9} {:>10}",
            "macro",
            "",
            f(Self::macro_mean(&m, WordBoundaries::recall_20ms)),
            f(Self::macro_mean(&m, WordBoundaries::recall_50ms)),
            f(Self::macro_mean(&m, WordBoundaries::precision_50ms)),
        );
        s
    }

    /// The same as JSON: per speaker, pooled, macro.
    pub fn to_json(&self) -> serde_json::Value {
        let m = self.snapshot();
        let one = |t: &WordBoundaries| {
            serde_json::json!({
                "labelled": t.labelled,
                "placed": t.predicted,
                "within_20ms": t.recall_20ms(),
                "within_50ms": t.recall_50ms(),
                "precision_50ms": t.precision_50ms(),
            })
        };
        let per: serde_json::Map<String, serde_json::Value> =
            m.iter().map(|(k, t)| (k.clone(), one(t))).collect();
        serde_json::json!({
            "per_speaker": per,
            "pooled": one(&Self::pooled(&m)),
            "macro": {
                "within_20ms": Self::macro_mean(&m, WordBoundaries::recall_20ms),
                "within_50ms": Self::macro_mean(&m, WordBoundaries::recall_50ms),
                "precision_50ms": Self::macro_mean(&m, WordBoundaries::precision_50ms),
            },
        })
    }
}

/// One labelled file's transcript-mode lip-sync for `lpvox eval --text`: its words from the
/// folder's metadata.tsv, its word boundaries scored against align/<utt>.words.tsv.
pub fn eval_with_text(
    u: &PreparedUtterance,
    refs: &ReferenceSet,
    config: &LipSyncConfig,
    tallies: &WordTallies,
) -> Result<LipSyncResult> {
    let utt = &u.utterance;
    let folder = utt
        .wav
        .parent()
        .and_then(Path::parent)
        .context("a labelled file outside its folder")?;
    let text = text_eval::utterance_text(folder, &utt.id)?
        .with_context(|| format!("{}: no text in metadata.tsv for --text", utt.id))?;
    let r = lipsync_frames_with_text(&u.frames, &u.analysis, u.duration_s, refs, config, &text)?;
    let words_path = folder.join("align").join(format!("{}.words.tsv", utt.id));
    if words_path.is_file() {
        let labelled = text_eval::read_words_tsv(&words_path)?;
        let predicted = r.result.text.as_ref().map_or(&[][..], |t| &t.words[..]);
        tallies.add(
            &utt.speaker,
            text_eval::score_word_boundaries(&labelled, predicted),
        );
    }
    Ok(r.result)
}
