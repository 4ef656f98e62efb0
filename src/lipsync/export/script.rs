//! The paper's Fig. 5 phonetic script: one line per analysis frame,
//! `(3.43 gain 0.216 err 0.545 hit 5.985 hit 6.837)` — time, gain, normalised error, the best
//! class and its distance, the second-best and its distance.

use std::fmt::Write as _;
use std::io;

use crate::lipsync::FrameResult;

/// One script line (without the newline).
pub fn line(f: &FrameResult) -> String {
    let c = &f.candidates;
    format!(
        "({:.2} gain {:.3} err {:.3} {} {:.3} {} {:.3})",
        f.time_s, f.gain, f.error, c.best, c.best_distance, c.second, c.second_distance
    )
}

/// The whole script.
pub fn write(frames: &[FrameResult]) -> String {
    let mut out = Vec::with_capacity(frames.len() * 48);
    write_to(frames, &mut out).expect("writing to memory");
    String::from_utf8(out).expect("the writer writes UTF-8")
}

/// Writes the script to `out` a piece at a time.
pub fn write_to(frames: &[FrameResult], out: &mut dyn io::Write) -> io::Result<()> {
    let mut s = String::new();
    for f in frames {
        let _ = writeln!(s, "{}", line(f));
        super::flush_if_full(&mut s, out)?;
    }
    out.write_all(s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lipsync::PhonemeClass;
    use crate::lipsync::classify::Candidates;

    #[test]
    fn layout_matches_the_papers_figure() {
        let f = FrameResult {
            time_s: 3.43,
            gain: 0.2164,
            error: 0.5449,
            voiced: true,
            candidates: Candidates {
                best: PhonemeClass::Hit,
                best_distance: 5.98549,
                second: PhonemeClass::Hit,
                second_distance: 6.8371,
            },
        };
        assert_eq!(line(&f), "(3.43 gain 0.216 err 0.545 hit 5.985 hit 6.837)");
        assert_eq!(write(&[f, f]).lines().count(), 2);
    }
}
