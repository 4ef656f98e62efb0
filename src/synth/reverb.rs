//! Algorithmic reverb: Schroeder's parallel combs and series all-passes (Schroeder, "Natural
//! sounding artificial reverberation", JAES 10, 1962), with Moorer's low-pass in each comb's
//! feedback (Moorer, "About this reverberation business", CMJ 3(2), 1979), tuned as in Jezar's
//! public-domain Freeverb: eight combs of 1116–1617 samples and four all-passes of 225–556
//! samples at 44.1 kHz, comb feedback 0.7 + 0.28 × room size, damping 0.4 × damping.
//!
//! Each [`ReverbKind`] scales those delays (a tin can is a tiny, ringing room) and sets its own
//! room size, damping, pre-delay and mix; `--room-size`, `--damping` and `--reverb-mix` override
//! them. The wet signal is normalised to unit impulse-response energy, so the mix is a level
//! ratio, and the output grows by the reverb's tail. Everything is deterministic.

use serde::{Deserialize, Serialize};

/// Freeverb's comb delays at 44.1 kHz.
const COMB_DELAYS: [usize; 8] = [1116, 1188, 1277, 1356, 1422, 1491, 1557, 1617];
/// Freeverb's all-pass delays at 44.1 kHz.
const ALLPASS_DELAYS: [usize; 4] = [556, 441, 341, 225];
/// All-pass feedback.
const ALLPASS_FEEDBACK: f64 = 0.5;
/// The tail is cut where the response has decayed this far (dB) below its peak.
const TAIL_DB: f64 = 60.0;
/// Longest tail appended, seconds.
const MAX_TAIL_S: f64 = 6.0;

/// A reverb character.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReverbKind {
    /// No reverb.
    #[default]
    None,
    /// A small room: short, warm.
    Room,
    /// A concert hall: long, with a pre-delay.
    Hall,
    /// A plate: dense and bright.
    Plate,
    /// A tin can or a metal hull: tiny and ringing, for robots.
    Tin,
}

/// What a [`ReverbKind`] means.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReverbCharacter {
    /// Comb and all-pass delays relative to Freeverb's.
    pub size_scale: f64,
    /// Default room size, 0–1.
    pub room_size: f64,
    /// Default damping, 0–1.
    pub damping: f64,
    /// Default wet share, 0–1.
    pub mix: f64,
    /// Pre-delay before the wet signal, seconds.
    pub pre_delay_s: f64,
}

crate::names::named_values!(ReverbKind, "reverb", {
    None => "none",
    Room => "room",
    Hall => "hall",
    Plate => "plate",
    Tin => "tin",
});

impl ReverbKind {
    /// The kind's delays and defaults.
    pub fn character(self) -> ReverbCharacter {
        let c = |size_scale, room_size, damping, mix, pre_delay_s| ReverbCharacter {
            size_scale,
            room_size,
            damping,
            mix,
            pre_delay_s,
        };
        match self {
            ReverbKind::None => c(1.0, 0.0, 0.0, 0.0, 0.0),
            ReverbKind::Room => c(0.6, 0.5, 0.5, 0.2, 0.0),
            ReverbKind::Hall => c(1.4, 0.85, 0.3, 0.3, 0.02),
            ReverbKind::Plate => c(0.8, 0.75, 0.1, 0.25, 0.0),
            ReverbKind::Tin => c(0.12, 0.6, 0.05, 0.35, 0.0),
        }
    }
}

/// A feedback comb with a one-pole low-pass in the loop (Moorer's "LBCF").
#[derive(Clone, Debug)]
struct Comb {
    buffer: Vec<f64>,
    index: usize,
    store: f64,
}

impl Comb {
    #[inline]
    fn tick(&mut self, x: f64, feedback: f64, damp: f64) -> f64 {
        let y = self.buffer[self.index];
        self.store = y * (1.0 - damp) + self.store * damp;
        self.buffer[self.index] = x + self.store * feedback;
        self.index = next_index(self.index, self.buffer.len());
        y
    }
}

/// The index after `index` in a circular buffer of `len` samples: (index + 1) mod len, without
/// the division (a comb and an all-pass step once per sample each).
#[inline]
fn next_index(index: usize, len: usize) -> usize {
    let next = index + 1;
    if next == len { 0 } else { next }
}

/// Freeverb's all-pass approximation: y = −x + b, b ← x + g b.
#[derive(Clone, Debug)]
struct Allpass {
    buffer: Vec<f64>,
    index: usize,
}

impl Allpass {
    #[inline]
    fn tick(&mut self, x: f64) -> f64 {
        let b = self.buffer[self.index];
        self.buffer[self.index] = x + b * ALLPASS_FEEDBACK;
        self.index = next_index(self.index, self.buffer.len());
        b - x
    }
}

/// A configured reverb network.
#[derive(Clone, Debug)]
pub struct Reverb {
    combs: Vec<Comb>,
    allpasses: Vec<Allpass>,
    feedback: f64,
    damp: f64,
    mix: f64,
    pre_delay: usize,
    /// Normalises the wet path to unit impulse-response energy.
    wet_gain: f64,
    tail: usize,
}

impl Reverb {
    /// The network for `kind` at `sample_rate_hz`, with optional overrides (each 0–1).
    pub fn new(
        kind: ReverbKind,
        sample_rate_hz: f64,
        room_size: Option<f64>,
        damping: Option<f64>,
        mix: Option<f64>,
    ) -> Self {
        let ch = kind.character();
        let scale = ch.size_scale * sample_rate_hz / 44_100.0;
        let delay = |d: usize| ((d as f64 * scale).round() as usize).max(1);
        let mut reverb = Reverb {
            combs: COMB_DELAYS
                .iter()
                .map(|&d| Comb {
                    buffer: vec![0.0; delay(d)],
                    index: 0,
                    store: 0.0,
                })
                .collect(),
            allpasses: ALLPASS_DELAYS
                .iter()
                .map(|&d| Allpass {
                    buffer: vec![0.0; delay(d)],
                    index: 0,
                })
                .collect(),
            feedback: 0.7 + 0.28 * room_size.unwrap_or(ch.room_size),
            damp: 0.4 * damping.unwrap_or(ch.damping),
            mix: mix.unwrap_or(ch.mix),
            pre_delay: (ch.pre_delay_s * sample_rate_hz).round() as usize,
            wet_gain: 1.0,
            tail: 0,
        };
        // Measure the impulse response once: its energy (for the wet gain) and where it has
        // decayed TAIL_DB below its peak (the tail appended to the output).
        let max_len = (MAX_TAIL_S * sample_rate_hz) as usize;
        let mut probe = reverb.clone();
        let block = (0.01 * sample_rate_hz).max(1.0) as usize;
        let (mut energy, mut peak_block, mut last_loud) = (0.0, 0.0f64, 0usize);
        let mut block_energy = 0.0;
        for n in 0..max_len {
            let y = probe.wet(if n == 0 { 1.0 } else { 0.0 });
            energy += y * y;
            block_energy += y * y;
            if (n + 1) % block == 0 {
                peak_block = peak_block.max(block_energy);
                if block_energy > peak_block * 10f64.powf(-TAIL_DB / 10.0) {
                    last_loud = n + 1;
                }
                block_energy = 0.0;
            }
        }
        reverb.wet_gain = if energy > 0.0 {
            1.0 / energy.sqrt()
        } else {
            0.0
        };
        reverb.tail = last_loud + reverb.pre_delay;
        reverb
    }

    /// Samples the output grows by: the tail until it has decayed 60 dB (at most 6 s).
    pub fn tail_samples(&self) -> usize {
        if self.mix > 0.0 { self.tail } else { 0 }
    }

    /// One sample through the comb bank and the all-passes (unnormalised wet signal).
    #[inline]
    fn wet(&mut self, x: f64) -> f64 {
        let mut sum = 0.0;
        for c in &mut self.combs {
            sum += c.tick(x, self.feedback, self.damp);
        }
        for a in &mut self.allpasses {
            sum = a.tick(sum);
        }
        sum
    }

    /// `dry` with the reverb mixed in: (1 − mix) dry + mix wet, `tail_samples()` longer.
    #[cfg(test)]
    pub fn process(&mut self, dry: &[f64]) -> Vec<f64> {
        if self.mix <= 0.0 {
            return dry.to_vec();
        }
        let mut out = Vec::with_capacity(dry.len() + self.tail_samples());
        let mut stream = self.clone().into_stream();
        stream.push(dry, &mut out);
        stream.finish(&mut out);
        out
    }

    /// The reverb a block at a time (same samples as [`process`](Self::process)).
    pub fn into_stream(self) -> ReverbStream {
        ReverbStream {
            delay: std::collections::VecDeque::with_capacity(self.pre_delay + 1),
            reverb: self,
        }
    }
}

/// [`Reverb::process`] fed a block at a time: the network's state and the pre-delay line carry
/// over, and [`finish`](Self::finish) appends the tail.
#[derive(Clone, Debug)]
pub struct ReverbStream {
    reverb: Reverb,
    /// The last `pre_delay` dry samples (oldest first).
    delay: std::collections::VecDeque<f64>,
}

impl ReverbStream {
    #[inline]
    fn tick(&mut self, x: f64, delayed: f64) -> f64 {
        let r = &mut self.reverb;
        let wet = r.wet(delayed) * r.wet_gain;
        (1.0 - r.mix) * x + r.mix * wet
    }

    /// Appends the output for the next dry samples to `out`.
    pub fn push(&mut self, dry: &[f64], out: &mut Vec<f64>) {
        if self.reverb.mix <= 0.0 {
            out.extend_from_slice(dry);
            return;
        }
        let pre = self.reverb.pre_delay;
        for &x in dry {
            self.delay.push_back(x);
            let delayed = if self.delay.len() > pre {
                self.delay.pop_front().unwrap_or(0.0)
            } else {
                0.0
            };
            let y = self.tick(x, delayed);
            out.push(y);
        }
    }

    /// Appends the tail (`tail_samples()` samples; none without a wet share).
    pub fn finish(mut self, out: &mut Vec<f64>) {
        if self.reverb.mix <= 0.0 {
            return;
        }
        let pre = self.reverb.pre_delay;
        for _ in 0..self.reverb.tail_samples() {
            self.delay.push_back(0.0);
            // Zeros pushed past the end stand for "no sample": the dry signal read is 0 there.
            let delayed = if self.delay.len() > pre {
                self.delay.pop_front().unwrap_or(0.0)
            } else {
                0.0
            };
            let y = self.tick(0.0, delayed);
            out.push(y);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn energy_db(x: &[f64]) -> f64 {
        10.0 * (x.iter().map(|v| v * v).sum::<f64>() + 1e-300).log10()
    }

    #[test]
    fn every_tail_decays_and_is_cut_sixty_db_down() {
        let rate = 20_000.0;
        for kind in ReverbKind::ALL.into_iter().skip(1) {
            let mut reverb = Reverb::new(kind, rate, None, None, Some(1.0));
            let tail = reverb.tail_samples();
            assert!(
                tail > 0 && tail < (MAX_TAIL_S * rate) as usize,
                "{kind:?}: tail {tail}"
            );
            let mut impulse = vec![0.0; 10];
            impulse[0] = 1.0;
            let out = reverb.process(&impulse);
            assert_eq!(out.len(), 10 + tail);
            assert!(out.iter().all(|v| v.is_finite()));
            // Energy in successive tenths of the tail keeps falling once the echoes have built up.
            let tenth = (out.len() / 10).max(1);
            let e: Vec<f64> = out.chunks(tenth).map(energy_db).collect();
            for w in e[2..].windows(2) {
                assert!(w[1] < w[0] + 1.0, "{kind:?}: energy rises {e:?}");
            }
            let peak = e.iter().copied().fold(f64::MIN, f64::max);
            assert!(e[e.len() - 1] < peak - 30.0, "{kind:?}: {e:?}");
            // Unit energy in the wet path.
            let total: f64 = out.iter().map(|v| v * v).sum();
            assert!((total - 1.0).abs() < 0.05, "{kind:?}: wet energy {total}");
        }
    }

    #[test]
    fn halls_ring_longer_than_rooms_and_a_dry_mix_is_a_copy() {
        let rate = 20_000.0;
        let t = |kind| Reverb::new(kind, rate, None, None, None).tail_samples();
        assert!(
            t(ReverbKind::Hall) > 2 * t(ReverbKind::Room),
            "{} {}",
            t(ReverbKind::Hall),
            t(ReverbKind::Room)
        );
        assert!(t(ReverbKind::Tin) < t(ReverbKind::Room));
        let bigger = Reverb::new(ReverbKind::Room, rate, Some(0.95), None, None).tail_samples();
        assert!(bigger > t(ReverbKind::Room));
        let x: Vec<f64> = (0..1000).map(|i| (i as f64 * 0.1).sin()).collect();
        assert_eq!(
            Reverb::new(ReverbKind::Hall, rate, None, None, Some(0.0)).process(&x),
            x
        );
        let a = Reverb::new(ReverbKind::Plate, rate, None, None, None).process(&x);
        let b = Reverb::new(ReverbKind::Plate, rate, None, None, None).process(&x);
        assert_eq!(a, b);
    }
}
