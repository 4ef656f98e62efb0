//! Running level statistics for real time: percentiles of the frame levels seen so far, in
//! fixed memory, with a fixed start-up value.
//!
//! The offline analysis sets its silence gate from the file's loud level (the 99th-percentile
//! frame RMS) and the lip-sync reads its level features against the 99th,
//! 80th and 10th percentiles of the file's frame levels. A stream cannot wait for the file, so
//! [`RunningLevels`] keeps a histogram of every frame level so far (quarter-decibel bins from
//! −200 to +40 dBFS: 960 counters, whatever the length of the stream) and answers the same
//! percentiles over the frames up to now. Before any frame it answers the start-up level: the
//! histogram starts with [`STARTUP_FRAMES`] frames at [`STARTUP_LEVEL_DB`], a level below the
//! loud level of nearly any speech recording, so the first loud frames take over at once (one
//! frame above it of 51 is already past the 99th percentile) while the lower percentiles settle
//! over the first second or two.

/// Level of the start-up frames, dBFS (frame RMS re a full-scale sample of 1).
pub const STARTUP_LEVEL_DB: f64 = -50.0;
/// How many frames at [`STARTUP_LEVEL_DB`] the histogram starts with.
pub const STARTUP_FRAMES: u64 = 50;

/// Width of a histogram bin, dB.
const BIN_DB: f64 = 0.25;
/// Lowest level counted (digital silence lands here), dBFS.
const FLOOR_DB: f64 = -200.0;
/// Bins from [`FLOOR_DB`] to +40 dBFS.
const BINS: usize = 960;

/// Percentiles of the frame levels seen so far (see the module docs).
#[derive(Clone, Debug)]
pub struct RunningLevels {
    counts: Box<[u64; BINS]>,
    total: u64,
}

impl Default for RunningLevels {
    fn default() -> Self {
        Self::new()
    }
}

impl RunningLevels {
    /// The start-up state: [`STARTUP_FRAMES`] frames at [`STARTUP_LEVEL_DB`].
    pub fn new() -> Self {
        let mut counts = Box::new([0u64; BINS]);
        counts[Self::bin(STARTUP_LEVEL_DB)] = STARTUP_FRAMES;
        RunningLevels {
            counts,
            total: STARTUP_FRAMES,
        }
    }

    fn bin(db: f64) -> usize {
        if db.is_nan() {
            return 0;
        }
        (((db - FLOOR_DB) / BIN_DB).floor().max(0.0) as usize).min(BINS - 1)
    }

    /// A frame's level in dBFS from its RMS (−200 dBFS for digital silence).
    pub fn db_of_rms(rms: f64) -> f64 {
        if rms > 1e-10 {
            20.0 * rms.log10()
        } else {
            FLOOR_DB
        }
    }

    /// Counts a frame of RMS `rms`.
    pub fn push_rms(&mut self, rms: f64) {
        self.counts[Self::bin(Self::db_of_rms(rms))] += 1;
        self.total += 1;
    }

    /// The level at percentile `q` (0–1) of the frames so far (the start-up frames included),
    /// as the offline percentiles take it (the value of rank round((n − 1) q)), at the centre
    /// of its quarter-decibel bin, dBFS.
    pub fn percentile_db(&self, q: f64) -> f64 {
        let n = self.total;
        let rank = ((n - 1) as f64 * q.clamp(0.0, 1.0)).round() as u64;
        let centre = |b: usize| FLOOR_DB + (b as f64 + 0.5) * BIN_DB;
        if q > 0.5 {
            // From the top: the rank-k value is where the count from the top reaches n − k.
            let mut acc = 0;
            for b in (0..BINS).rev() {
                acc += self.counts[b];
                if acc >= n - rank {
                    return centre(b);
                }
            }
        } else {
            let mut acc = 0;
            for b in 0..BINS {
                acc += self.counts[b];
                if acc > rank {
                    return centre(b);
                }
            }
        }
        centre(0)
    }

    /// The loud level so far in dB: the 99th-percentile frame level
    /// (`LOUD_PERCENTILE`, as the offline analysis takes it).
    pub fn loud_db(&self) -> f64 {
        self.percentile_db(super::LOUD_PERCENTILE)
    }

    /// The loud level so far: the 99th-percentile frame RMS (as the offline analysis takes it).
    pub fn loud_rms(&self) -> f64 {
        10f64.powf(self.loud_db() / 20.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_follow_the_frames_and_start_at_the_startup_level() {
        let mut l = RunningLevels::new();
        assert!((l.percentile_db(0.99) - STARTUP_LEVEL_DB).abs() <= BIN_DB);
        assert!((l.percentile_db(0.1) - STARTUP_LEVEL_DB).abs() <= BIN_DB);
        // One loud frame (−20 dBFS) among the 50 start-up frames is past the 99th percentile.
        l.push_rms(0.1);
        assert!(
            (l.percentile_db(0.99) + 20.0).abs() <= BIN_DB,
            "{}",
            l.percentile_db(0.99)
        );
        // 1000 frames spread evenly over −60..−10 dBFS: percentiles within a bin of the sorted
        // list's (the start-up frames count as 50 more at −50).
        let mut all: Vec<f64> = vec![STARTUP_LEVEL_DB; STARTUP_FRAMES as usize];
        all.push(-20.0);
        for i in 0..1000 {
            let db = -60.0 + 50.0 * i as f64 / 999.0;
            l.push_rms(10f64.powf(db / 20.0));
            all.push(db);
        }
        all.sort_by(f64::total_cmp);
        for q in [0.99, 0.8, 0.5, 0.1, 0.0, 1.0] {
            let want = all[((all.len() - 1) as f64 * q).round() as usize];
            let got = l.percentile_db(q);
            assert!((got - want).abs() <= BIN_DB, "q {q}: {got} vs {want}");
        }
        assert!((20.0 * l.loud_rms().log10() - l.percentile_db(0.99)).abs() < 1e-9);
        // Digital silence and garbage land in the lowest bin, never out of range.
        l.push_rms(0.0);
        l.push_rms(f64::NAN);
        l.push_rms(1e30);
        assert!(l.percentile_db(0.0) < -199.0);
        assert!(l.percentile_db(1.0) > 39.0);
    }
}
