//! Batch processing shared by every processing command (analyze, lipsync, resynth, stretch,
//! robot): finding the audio files in the inputs, naming the outputs, running one closure per
//! file on a thread pool, and reporting (errors, progress bar or JSON events, summary).

use std::collections::{HashMap, HashSet};
use std::fmt;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

/// Extensions (lowercase) of the files a folder walk picks up.
pub const AUDIO_EXTENSIONS: [&str; 5] = ["wav", "flac", "ogg", "oga", "mp3"];

/// The `--help` text on batch use and the `--progress json` events, shown after each
/// processing command's options (a macro, so `concat!` can extend it).
macro_rules! batch_help {
    () => {
        "\
Batch: give several files and folders with -O DIR (folders are searched recursively for .wav .flac .ogg .oga .mp3, hidden files skipped); each output keeps its path relative to its folder input, with the input's stem and the format's extension. Files run in parallel (--jobs). A failed file is reported as `lpvox: error: PATH: reason` and the rest go on; a summary line ends the batch. Exit status: 0 all done (or skipped), 1 any file failed, 2 usage error.

--progress json writes one JSON object per line on stderr instead of the bar, errors and summary:
  {\"type\":\"start\",\"files\":N}
  {\"type\":\"done\",\"file\":IN,\"output\":OUT}        (OUT is \"-\" for standard output)
  {\"type\":\"skipped\",\"file\":IN,\"output\":OUT}     (--skip-existing)
  {\"type\":\"failed\",\"file\":IN,\"error\":MESSAGE}
  {\"type\":\"note\",\"file\":IN,\"message\":TEXT}
  {\"type\":\"progress\",\"done\":K,\"files\":N,\"file\":IN}  (after each file: K files finished, any outcome)
  {\"type\":\"summary\",\"done\":D,\"failed\":F,\"skipped\":S}"
    };
}

/// [`batch_help!`] as a constant.
pub const BATCH_HELP: &str = batch_help!();

/// How progress is shown on stderr.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Default)]
pub enum ProgressMode {
    /// A progress bar when stderr is a terminal, nothing otherwise
    #[default]
    Auto,
    /// No progress bar
    None,
    /// One JSON event per line (for programs driving lpvox)
    Json,
}

/// The batch flags every processing command takes.
#[derive(Args, Debug, Clone, Default)]
#[command(next_help_heading = "Batch")]
pub struct BatchArgs {
    /// Write one output per input into DIR (created as needed), keeping folder inputs' layout
    #[arg(
        short = 'O',
        long = "output-dir",
        value_name = "DIR",
        conflicts_with = "output"
    )]
    pub output_dir: Option<PathBuf>,
    /// Files processed at once; 1 is sequential [default: all cores]
    #[arg(short = 'j', long, value_name = "N", value_parser = parse_jobs)]
    pub jobs: Option<usize>,
    /// Skip inputs whose output file already exists (resumes an interrupted batch)
    #[arg(long = "skip-existing")]
    pub skip_existing: bool,
    /// Progress on stderr: auto (a bar on a terminal), none, json (events; the schema is in --help)
    #[arg(long, value_enum, value_name = "MODE", default_value_t = ProgressMode::Auto)]
    pub progress: ProgressMode,
    /// No progress bar, notes or summary (errors still print; --progress json still reports)
    #[arg(short, long)]
    pub quiet: bool,
}

/// `--jobs`: a whole number of at least 1.
fn parse_jobs(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!(
            "expected a number of files of at least 1, got `{text}`"
        )),
    }
}

/// A mistake in how lpvox was called (exit status 2, like clap's own errors).
#[derive(Debug)]
pub struct UsageError(pub String);

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// Fails with a [`UsageError`].
pub fn usage<T>(message: String) -> Result<T> {
    Err(UsageError(message).into())
}

/// One file to process: the input and where its result goes (`None`: standard output).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Job {
    /// The input audio file.
    pub input: PathBuf,
    /// The output file, or `None` for standard output.
    pub output: Option<PathBuf>,
}

/// The files of one run.
#[derive(Debug)]
pub struct Plan {
    /// The jobs in input order (folders walked in sorted order).
    pub jobs: Vec<Job>,
    /// Whether this is a batch (`-O`): subfolders are created and a summary ends the run.
    pub batch: bool,
}

/// What a command writes, for naming outputs and for the usage messages.
#[derive(Clone, Copy, Debug)]
pub struct Outputs<'a> {
    /// The command's name, for messages.
    pub command: &'a str,
    /// The extension (no dot) of the outputs lpvox names.
    pub extension: &'a str,
    /// Whether one input may go to standard output when no output is given.
    pub stdout: bool,
}

/// Decides the jobs from the inputs and `-o`/`-O`, before any work starts: usage errors for a
/// wrong combination, an error when two inputs would write the same output.
pub fn plan(
    inputs: &[PathBuf],
    output: Option<&Path>,
    output_dir: Option<&Path>,
    outputs: Outputs<'_>,
) -> Result<Plan> {
    if let Some(dir) = output_dir {
        let jobs = batch_jobs(inputs, dir, outputs.extension)?;
        check_distinct_outputs(&jobs)?;
        return Ok(Plan { jobs, batch: true });
    }
    let single = |output: Option<PathBuf>| -> Result<Plan> {
        match inputs {
            [input] if input.is_dir() => usage(format!(
                "{}: is a directory; use -O/--output-dir DIR to process the audio files in it",
                input.display()
            )),
            [input] => Ok(Plan {
                jobs: vec![Job {
                    input: input.clone(),
                    output,
                }],
                batch: false,
            }),
            _ => usage(format!(
                "{} inputs: -o/--output{} takes one; use -O/--output-dir DIR for one output per input",
                inputs.len(),
                if outputs.stdout {
                    " (or standard output)"
                } else {
                    ""
                }
            )),
        }
    };
    match output {
        Some(path) => single(Some(path.to_path_buf())),
        None if outputs.stdout => single(None),
        None => usage(format!(
            "{} needs -o/--output FILE (one input) or -O/--output-dir DIR (several inputs or folders)",
            outputs.command
        )),
    }
}

/// The jobs of `-O DIR`: each file input goes to `DIR/STEM.EXT`, each file found in a folder
/// input to `DIR/RELATIVE/STEM.EXT`.
fn batch_jobs(inputs: &[PathBuf], dir: &Path, extension: &str) -> Result<Vec<Job>> {
    let mut jobs = Vec::new();
    for input in inputs {
        if input.is_dir() {
            for file in find_audio(input, Some(dir))? {
                let relative = file.strip_prefix(input).unwrap_or(&file).to_path_buf();
                jobs.push(Job {
                    output: Some(dir.join(relative).with_extension(extension)),
                    input: file,
                });
            }
        } else {
            // A file named on the command line is taken whatever its extension (a missing one
            // fails when its turn comes, like any unreadable file).
            let Some(name) = input.file_name() else {
                return usage(format!("{}: not a file name", input.display()));
            };
            jobs.push(Job {
                input: input.clone(),
                output: Some(dir.join(name).with_extension(extension)),
            });
        }
    }
    if jobs.is_empty() {
        anyhow::bail!(
            "no audio files (.{}) in {}",
            AUDIO_EXTENSIONS.join(" ."),
            inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    Ok(jobs)
}

/// Refuses a plan in which two inputs would write the same file.
fn check_distinct_outputs(jobs: &[Job]) -> Result<()> {
    let mut seen: HashMap<&Path, &Path> = HashMap::new();
    for job in jobs {
        let Some(output) = job.output.as_deref() else {
            continue;
        };
        if let Some(first) = seen.insert(output, &job.input) {
            return usage(format!(
                "{} and {} would both write {}; rename one or run them separately",
                first.display(),
                job.input.display(),
                output.display()
            ));
        }
    }
    Ok(())
}

/// Whether a file name is one a folder walk takes: not hidden, with an audio extension.
pub fn is_audio_name(name: &str) -> bool {
    if name.starts_with('.') {
        return false;
    }
    Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| AUDIO_EXTENSIONS.iter().any(|a| e.eq_ignore_ascii_case(a)))
}

/// The audio files under `root`, recursively, in sorted order; hidden files and folders are
/// skipped, and a folder reached twice through links is walked once. `exclude` (the output
/// folder) is not walked when it lies inside `root`, so a rerun does not take the last run's
/// outputs as inputs.
pub fn find_audio(root: &Path, exclude: Option<&Path>) -> Result<Vec<PathBuf>> {
    let mut found = Vec::new();
    let mut visited = HashSet::new();
    let real_root = root.canonicalize().ok();
    if let Some(real) = exclude.and_then(|d| d.canonicalize().ok()) {
        if Some(&real) != real_root.as_ref() {
            visited.insert(real);
        }
    }
    walk(root, &mut visited, &mut found)?;
    Ok(found)
}

/// One folder of [`find_audio`].
fn walk(dir: &Path, visited: &mut HashSet<PathBuf>, found: &mut Vec<PathBuf>) -> Result<()> {
    let real = dir
        .canonicalize()
        .with_context(|| format!("reading folder {}", dir.display()))?;
    if !visited.insert(real) {
        return Ok(());
    }
    let mut entries: Vec<(String, PathBuf)> = std::fs::read_dir(dir)
        .with_context(|| format!("reading folder {}", dir.display()))?
        .map(|entry| {
            let entry = entry.with_context(|| format!("reading folder {}", dir.display()))?;
            Ok((
                entry.file_name().to_string_lossy().into_owned(),
                entry.path(),
            ))
        })
        .collect::<Result<_>>()?;
    entries.sort();
    for (name, path) in entries {
        if name.starts_with('.') {
            continue;
        }
        // `metadata` follows links: a linked folder is walked, a linked file taken.
        match std::fs::metadata(&path) {
            Ok(meta) if meta.is_dir() => walk(&path, visited, found)?,
            // Only regular files: a pipe or device in a folder would stall or flood the batch.
            Ok(meta) if meta.is_file() && is_audio_name(&name) => found.push(path),
            // A dangling link or an unreadable entry with an audio name: its turn reports it.
            Err(_) if is_audio_name(&name) => found.push(path),
            _ => {}
        }
    }
    Ok(())
}

/// How one file ended.
#[derive(Debug)]
enum Outcome {
    /// Written; the command may add a note (e.g. the level was scaled to fit).
    Done(Option<String>),
    /// The output existed and `--skip-existing` was given.
    Skipped,
    /// The one-line reason.
    Failed(String),
}

/// The `--progress json` events (see [`batch_help!`]), one JSON object per line, `type` first.
#[derive(Debug, serde::Serialize)]
#[serde(tag = "type", rename_all = "lowercase")]
enum Event<'a> {
    /// The batch begins.
    Start { files: usize },
    /// A file's output was written.
    Done { file: &'a str, output: &'a str },
    /// A file was skipped: its output exists (`--skip-existing`).
    Skipped { file: &'a str, output: &'a str },
    /// A file failed; the others go on.
    Failed { file: &'a str, error: &'a str },
    /// Something a user should know about a file that was done.
    Note { file: &'a str, message: &'a str },
    /// After each file: `done` files of `files` have finished, whatever their outcome.
    Progress {
        done: usize,
        files: usize,
        file: &'a str,
    },
    /// The batch's end.
    Summary {
        done: usize,
        failed: usize,
        skipped: usize,
    },
}

impl Event<'_> {
    /// Writes the event on its own line on stderr.
    fn emit(&self) {
        if let Ok(text) = serde_json::to_string(self) {
            let mut err = std::io::stderr().lock();
            let _ = writeln!(err, "{text}");
        }
    }
}

/// Counts of the outcomes so far.
#[derive(Debug, Default, Clone, Copy)]
struct Counts {
    done: usize,
    failed: usize,
    skipped: usize,
}

impl Counts {
    fn finished(&self) -> usize {
        self.done + self.failed + self.skipped
    }
}

/// Reports outcomes on stderr as they come: text lines (with a bar on a terminal) or JSON.
struct Reporter {
    json: bool,
    quiet: bool,
    summary: bool,
    files: usize,
    bar: Option<ProgressBar>,
    counts: Mutex<Counts>,
}

impl Reporter {
    fn new(args: &BatchArgs, plan: &Plan) -> Self {
        let json = args.progress == ProgressMode::Json;
        let show_bar = plan.batch
            && !json
            && !args.quiet
            && args.progress == ProgressMode::Auto
            && std::io::stderr().is_terminal();
        let files = plan.jobs.len();
        let bar = show_bar.then(|| {
            let bar =
                ProgressBar::with_draw_target(Some(files as u64), ProgressDrawTarget::stderr());
            if let Ok(style) = ProgressStyle::with_template(
                "{bar:30} {pos}/{len} files, {elapsed} elapsed, ETA {eta} {wide_msg}",
            ) {
                bar.set_style(style);
            }
            bar
        });
        Reporter {
            json,
            quiet: args.quiet,
            summary: plan.batch,
            files,
            bar,
            counts: Mutex::new(Counts::default()),
        }
    }

    /// A text line on stderr, out of the bar's way.
    fn line(&self, text: &str) {
        match &self.bar {
            Some(bar) => bar.suspend(|| eprintln!("{text}")),
            None => eprintln!("{text}"),
        }
    }

    fn start(&self) {
        if self.json {
            Event::Start { files: self.files }.emit();
        }
    }

    fn finish(&self, job: &Job, outcome: Outcome) {
        // One file's lines together, and the counts in step with them.
        let mut counts = self.counts.lock().unwrap_or_else(|e| e.into_inner());
        let file = job.input.to_string_lossy();
        let output = job
            .output
            .as_ref()
            .map_or_else(|| "-".into(), |p| p.to_string_lossy());
        match &outcome {
            Outcome::Done(_) => counts.done += 1,
            Outcome::Skipped => counts.skipped += 1,
            Outcome::Failed(_) => counts.failed += 1,
        }
        if self.json {
            let (file, output) = (file.as_ref(), output.as_ref());
            match &outcome {
                Outcome::Done(note) => {
                    if let Some(message) = note {
                        Event::Note { file, message }.emit();
                    }
                    Event::Done { file, output }.emit();
                }
                Outcome::Skipped => Event::Skipped { file, output }.emit(),
                Outcome::Failed(error) => Event::Failed { file, error }.emit(),
            }
            Event::Progress {
                done: counts.finished(),
                files: self.files,
                file,
            }
            .emit();
        } else {
            match outcome {
                Outcome::Done(Some(note)) if !self.quiet => {
                    self.line(&format!("lpvox: note: {note}"))
                }
                Outcome::Failed(error) => self.line(&format!("lpvox: error: {error}")),
                _ => {}
            }
            if let Some(bar) = &self.bar {
                bar.set_message(file.into_owned());
                bar.inc(1);
            }
        }
    }

    /// The closing summary; returns the counts.
    fn end(&self) -> Counts {
        let counts = *self.counts.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        if self.json {
            Event::Summary {
                done: counts.done,
                failed: counts.failed,
                skipped: counts.skipped,
            }
            .emit();
        } else if self.summary && !self.quiet {
            eprintln!(
                "lpvox: {} done, {} failed, {} skipped",
                counts.done, counts.failed, counts.skipped
            );
        }
        counts
    }
}

/// The error and its causes on one line, leaving out a cause the message before already quotes
/// (the library's messages name their underlying error, e.g. `dir: Not a directory`).
pub fn one_line(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line.replace('\n', " ")
}

/// A file's failure as `PATH: reason` (the library's messages usually name the file already).
fn failure(input: &Path, err: &anyhow::Error) -> String {
    let line = one_line(err);
    let name = input.display().to_string();
    if line.contains(&name) {
        line
    } else {
        format!("{name}: {line}")
    }
}

/// What a panic carried, as text.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs `work(input, output)` for every job of the plan (`output` `None`: standard output),
/// in parallel unless `--jobs 1`, and reports as it goes. `work` returns an optional note.
/// A failing (or even panicking) file is reported and the others go on; the exit status is 0
/// when every file was done or skipped, 1 otherwise.
pub fn run<F>(plan: &Plan, args: &BatchArgs, work: F) -> ExitCode
where
    F: Fn(&Path, Option<&Path>) -> Result<Option<String>> + Sync,
{
    let reporter = Reporter::new(args, plan);
    let inputs: HashSet<PathBuf> = plan
        .jobs
        .iter()
        .filter_map(|j| j.input.canonicalize().ok())
        .collect();
    let one = |job: &Job| {
        let outcome = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            process(job, plan.batch, args.skip_existing, &inputs, &work)
        })) {
            Ok(Ok(Some(outcome))) => outcome,
            Ok(Ok(None)) => Outcome::Skipped,
            Ok(Err(err)) => Outcome::Failed(failure(&job.input, &err)),
            Err(payload) => Outcome::Failed(format!(
                "{}: internal error (a bug in lpvox, please report it): {}",
                job.input.display(),
                panic_text(payload.as_ref())
            )),
        };
        reporter.finish(job, outcome);
    };
    reporter.start();
    let threads = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from))
        .min(plan.jobs.len());
    let pool = (threads > 1)
        .then(|| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .ok()
        })
        .flatten();
    match pool {
        Some(pool) => pool.install(|| plan.jobs.par_iter().with_max_len(1).for_each(one)),
        None => plan.jobs.iter().for_each(one),
    }
    let counts = reporter.end();
    if counts.failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// One job: skip it, refuse it, or run it. `Ok(None)` is a skip.
fn process<F>(
    job: &Job,
    batch: bool,
    skip_existing: bool,
    inputs: &HashSet<PathBuf>,
    work: &F,
) -> Result<Option<Outcome>>
where
    F: Fn(&Path, Option<&Path>) -> Result<Option<String>>,
{
    if let Some(output) = &job.output {
        if skip_existing && output.exists() {
            return Ok(None);
        }
        if output.canonicalize().is_ok_and(|o| inputs.contains(&o)) {
            return Err(lpvox::Error::WouldOverwriteInput {
                path: output.clone(),
            }
            .into());
        }
        if batch {
            if let Some(parent) = output.parent().filter(|p| !p.as_os_str().is_empty()) {
                std::fs::create_dir_all(parent)
                    .with_context(|| format!("creating folder {}", parent.display()))?;
            }
        }
    }
    let note = work(&job.input, job.output.as_deref())?;
    Ok(Some(Outcome::Done(note)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outputs(stdout: bool) -> Outputs<'static> {
        Outputs {
            command: "test",
            extension: "tsv",
            stdout,
        }
    }

    #[test]
    fn audio_names_by_extension_any_case_never_hidden() {
        for name in ["a.wav", "b.FLAC", "c.Ogg", "d.oga", "e.mp3", "take.01.WAV"] {
            assert!(is_audio_name(name), "{name}");
        }
        for name in [".a.wav", "notes.txt", "wav", "a.wav.tmp", ".x.wav.1-2.tmp"] {
            assert!(!is_audio_name(name), "{name}");
        }
    }

    #[test]
    fn folders_keep_their_layout_and_files_go_to_the_top() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("dialogue");
        std::fs::create_dir_all(root.join("b/deep")).unwrap();
        std::fs::create_dir_all(root.join(".hidden")).unwrap();
        for f in [
            "b/deep/z.mp3",
            "a.WAV",
            "b/line1.wav",
            ".hidden/x.wav",
            "notes.txt",
        ] {
            std::fs::write(root.join(f), b"").unwrap();
        }
        let loose = dir.path().join("loose.flac");
        let out = dir.path().join("out");
        let plan = plan(
            &[root.clone(), loose.clone()],
            None,
            Some(&out),
            outputs(false),
        )
        .unwrap();
        assert!(plan.batch);
        let pairs: Vec<(PathBuf, PathBuf)> = plan
            .jobs
            .into_iter()
            .map(|j| (j.input, j.output.unwrap()))
            .collect();
        assert_eq!(
            pairs,
            vec![
                (root.join("a.WAV"), out.join("a.tsv")),
                (root.join("b/deep/z.mp3"), out.join("b/deep/z.tsv")),
                (root.join("b/line1.wav"), out.join("b/line1.tsv")),
                (loose, out.join("loose.tsv")),
            ]
        );
    }

    #[test]
    fn the_output_folder_inside_an_input_folder_is_not_walked() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("takes");
        std::fs::create_dir_all(root.join("robots")).unwrap();
        std::fs::write(root.join("a.wav"), b"").unwrap();
        std::fs::write(root.join("robots/a.wav"), b"").unwrap();
        let out = root.join("robots");
        let plan = plan(
            std::slice::from_ref(&root),
            None,
            Some(&out),
            outputs(false),
        )
        .unwrap();
        let inputs: Vec<PathBuf> = plan.jobs.into_iter().map(|j| j.input).collect();
        assert_eq!(inputs, vec![root.join("a.wav")]);
        // Without -O there, both are inputs.
        assert_eq!(find_audio(&root, None).unwrap().len(), 2);
    }

    #[test]
    fn wrong_combinations_are_usage_errors() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.wav");
        let b = dir.path().join("b.wav");
        let is_usage = |r: Result<Plan>| r.unwrap_err().downcast_ref::<UsageError>().is_some();
        let two = [a.clone(), b.clone()];
        assert!(is_usage(plan(&two, Some(&a), None, outputs(true))));
        assert!(is_usage(plan(&two, None, None, outputs(true))));
        assert!(is_usage(plan(
            std::slice::from_ref(&a),
            None,
            None,
            outputs(false)
        )));
        assert!(is_usage(plan(
            &[dir.path().to_path_buf()],
            None,
            None,
            outputs(true)
        )));
        // Two inputs, one output name: refused before any work.
        let elsewhere = dir.path().join("x").join("a.mp3");
        assert!(is_usage(plan(
            &[a.clone(), elsewhere],
            None,
            Some(dir.path()),
            outputs(true)
        )));
        let single = plan(std::slice::from_ref(&a), None, None, outputs(true)).unwrap();
        assert_eq!(
            single.jobs,
            vec![Job {
                input: a,
                output: None
            }]
        );
        assert!(!single.batch);
    }

    #[test]
    fn an_empty_folder_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let err = plan(
            &[dir.path().to_path_buf()],
            None,
            Some(&dir.path().join("out")),
            outputs(false),
        )
        .unwrap_err();
        assert!(err.to_string().contains("no audio files"), "{err}");
    }

    #[test]
    fn failures_name_the_file_once() {
        let err = anyhow::anyhow!("invalid order 0: expected 1-64");
        assert_eq!(
            failure(Path::new("a.wav"), &err),
            "a.wav: invalid order 0: expected 1-64"
        );
        let named = anyhow::anyhow!("a.wav: contains no audio samples");
        assert_eq!(
            failure(Path::new("a.wav"), &named),
            "a.wav: contains no audio samples"
        );
    }
}
