//! Analysis windows.

use std::f64::consts::TAU;
use std::fmt;

use serde::{Deserialize, Serialize};

/// The taper applied to each analysis frame before the autocorrelation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WindowKind {
    /// Hamming, 0.54 − 0.46 cos: the classic LPC window (Rabiner & Schafer). The default.
    #[default]
    Hamming,
    /// Hann, 0.5 − 0.5 cos.
    Hann,
    /// Blackman (0.42, 0.5, 0.08).
    Blackman,
    /// No taper.
    Rectangular,
}

crate::names::named_values!(WindowKind, "window", {
    Hamming => "hamming",
    Hann => "hann",
    Blackman => "blackman",
    Rectangular => "rectangular",
});

impl WindowKind {
    /// Fills `out` with this window, sampled at the centres of `out.len()` equal cells so the
    /// window is symmetric about the frame centre and never exactly zero.
    pub fn fill(self, out: &mut [f64]) {
        let len = out.len() as f64;
        for (n, w) in out.iter_mut().enumerate() {
            let phase = TAU * (n as f64 + 0.5) / len;
            *w = match self {
                WindowKind::Hamming => 0.54 - 0.46 * phase.cos(),
                WindowKind::Hann => 0.5 - 0.5 * phase.cos(),
                WindowKind::Blackman => 0.42 - 0.5 * phase.cos() + 0.08 * (2.0 * phase).cos(),
                WindowKind::Rectangular => 1.0,
            };
        }
    }

    /// An allocated window of `len` samples.
    pub fn build(self, len: usize) -> Vec<f64> {
        let mut w = vec![0.0; len];
        self.fill(&mut w);
        w
    }
}

impl fmt::Display for WindowKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_are_symmetric_positive_and_peak_near_one() {
        for kind in WindowKind::ALL {
            for len in [1usize, 2, 7, 64, 667] {
                let w = kind.build(len);
                for i in 0..len {
                    assert!((w[i] - w[len - 1 - i]).abs() < 1e-12, "{kind} {len}");
                    assert!(w[i] > 0.0 && w[i] <= 1.0 + 1e-12, "{kind} {len} {}", w[i]);
                }
            }
            assert!(kind.build(101)[50] > 0.999);
            assert_eq!(kind.name().parse::<WindowKind>().unwrap(), kind);
        }
        assert!("kaiser".parse::<WindowKind>().is_err());
    }
}
