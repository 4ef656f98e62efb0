//! A growing buffer of samples that forgets its front: what the streaming stages keep.

/// Samples a buffer may hold unused at its front before it is compacted.
pub(crate) const COMPACT_SAMPLES: usize = 1 << 15;

/// Samples `base..base + data.len()` of a signal; the ones below `base` are forgotten.
#[derive(Clone, Debug, Default)]
pub(crate) struct Tail {
    pub(crate) data: Vec<f64>,
    pub(crate) base: usize,
}

impl Tail {
    /// One past the last sample held.
    pub(crate) fn end(&self) -> usize {
        self.base + self.data.len()
    }

    /// Forgets the samples below `keep_from`, in large steps so the copying stays cheap (each
    /// sample is moved at most about once).
    pub(crate) fn forget_below(&mut self, keep_from: usize) {
        let drop = keep_from.saturating_sub(self.base).min(self.data.len());
        if drop >= COMPACT_SAMPLES && drop * 2 >= self.data.len() {
            self.data.drain(..drop);
            self.base += drop;
        }
    }

    /// Samples `from..to` (all held).
    pub(crate) fn slice(&self, from: usize, to: usize) -> &[f64] {
        &self.data[from - self.base..to - self.base]
    }

    /// Extends with zeros to hold the samples below `end`.
    pub(crate) fn cover(&mut self, end: usize) {
        if end > self.end() {
            let len = end - self.base;
            self.data.resize(len, 0.0);
        }
    }

    /// Sample `n` (held), to write.
    pub(crate) fn at(&mut self, n: usize) -> &mut f64 {
        &mut self.data[n - self.base]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forgetting_keeps_every_sample_still_asked_for() {
        let mut t = Tail::default();
        for i in 0..200_000usize {
            t.data.push(i as f64);
            if i % 1000 == 0 {
                t.forget_below(i.saturating_sub(500));
                assert!(t.base <= i.saturating_sub(500), "base {} at {i}", t.base);
            }
        }
        assert!(t.base > 0, "never compacted");
        assert_eq!(t.slice(199_000, 199_002), &[199_000.0, 199_001.0]);
        t.cover(200_010);
        *t.at(200_005) = 1.5;
        assert_eq!(t.end(), 200_010);
        assert_eq!(t.slice(200_004, 200_006), &[0.0, 1.5]);
    }
}
