//! The normalized lattice (Gray & Markel, "A normalized digital filter structure", IEEE ASSP
//! 23(3), 1975) for the LPC filters, driven by reflection coefficients that change while it runs.
//!
//! Each stage is a plane rotation by the angle whose sine is the reflection coefficient k_i
//! (cosine c_i = √(1 − k_i²)); with the lpvox sign convention (predictor s[t] ≈ Σ a_k s[t−k],
//! k_i = a_i^{(i)}) the synthesis stage is
//!
//! ```text
//! f_{i−1}[n] =  c_i f_i[n] + k_i g_{i−1}[n−1]
//! g_i[n]     = −k_i f_i[n] + c_i g_{i−1}[n−1]        (f_P = input, output y = f_0 = g_0)
//! ```
//!
//! For fixed coefficients its transfer function is (Π c_i) / A(z): the all-pole filter scaled to
//! unit power gain for white input (the power gain of 1/A(z) is 1 / Π(1 − k_i²)). The state
//! update is orthogonal, so the filter is lossless whatever the coefficients do from sample to
//! sample: the plain two-multiplier lattice, or the direct form, can be pumped into instability by
//! fast coefficient changes; this structure cannot. [`LatticeInverse`] solves the same rotations
//! backwards (f_i = (f_{i−1} − k_i g′)/c_i) and is the exact inverse of [`LatticeSynthesis`] for
//! any coefficient sequence both are given.
//!
//! Coefficients between frames are interpolated as (k, c) pairs, then pulled back towards the unit
//! circle by one Newton step of 1/√(k² + c²) ([`StageCoefficients::interpolate`]). The result
//! always has k² + c² ≤ 1 and c > 0, so every stage stays a (slightly contracting) rotation with
//! an effective reflection coefficient |k / √(k² + c²)| < 1.

/// The rotation of every stage: reflection coefficients k_i, their cosines c_i and 1 / c_i.
#[derive(Clone, Debug, PartialEq)]
pub struct StageCoefficients {
    /// Sines: the reflection coefficients k_1..k_P.
    pub k: Vec<f64>,
    /// Cosines c_i, with k_i² + c_i² ≤ 1 and c_i > 0.
    pub c: Vec<f64>,
    /// 1 / c_i, for the inverse filter.
    inv_c: Vec<f64>,
}

impl StageCoefficients {
    /// An order-`order` lattice that passes its input unchanged (all k = 0).
    pub fn identity(order: usize) -> Self {
        StageCoefficients {
            k: vec![0.0; order],
            c: vec![1.0; order],
            inv_c: vec![1.0; order],
        }
    }

    /// The stages for reflection coefficients `k` (each |k_i| < 1).
    #[cfg(test)]
    pub fn from_reflection(k: &[f64]) -> Self {
        let c: Vec<f64> = k.iter().map(|k| cosine(*k)).collect();
        StageCoefficients {
            k: k.to_vec(),
            inv_c: c.iter().map(|c| 1.0 / c).collect(),
            c,
        }
    }

    /// Sets `self` between stages `(k0, c0)` (w = 0) and `(k1, c1)` (w = 1): linear
    /// interpolation of both, then one Newton step towards unit norm, (k, c) · (3 − k² − c²) / 2,
    /// which maps every norm ρ ≤ 1 to ρ (3 − ρ²) / 2 ≤ 1.
    #[inline]
    pub fn interpolate(&mut self, k0: &[f64], c0: &[f64], k1: &[f64], c1: &[f64], w: f64) {
        #[cfg(target_arch = "x86_64")]
        if crate::analysis::kernels::has_avx2_fma() {
            // SAFETY: the CPU has AVX2 (checked above).
            unsafe { self.interpolate_avx2(k0, c0, k1, c1, w) };
            return;
        }
        self.interpolate_portable(k0, c0, k1, c1, w);
    }

    /// [`Self::interpolate`] compiled for AVX2: four stages per instruction, the same IEEE
    /// operations in the same order (no FMA), so the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn interpolate_avx2(&mut self, k0: &[f64], c0: &[f64], k1: &[f64], c1: &[f64], w: f64) {
        self.interpolate_portable(k0, c0, k1, c1, w);
    }

    #[inline(always)]
    fn interpolate_portable(&mut self, k0: &[f64], c0: &[f64], k1: &[f64], c1: &[f64], w: f64) {
        let order = self.k.len();
        let (k0, c0, k1, c1) = (&k0[..order], &c0[..order], &k1[..order], &c1[..order]);
        for i in 0..order {
            let k = k0[i] + w * (k1[i] - k0[i]);
            let c = c0[i] + w * (c1[i] - c0[i]);
            let newton = 1.5 - 0.5 * (k * k + c * c);
            self.k[i] = k * newton;
            self.c[i] = c * newton;
            self.inv_c[i] = 1.0 / self.c[i];
        }
    }
}

/// c = √(1 − k²), kept positive even for |k| within rounding of 1.
#[inline]
pub fn cosine(k: f64) -> f64 {
    (1.0 - k * k).max(1e-24).sqrt()
}

/// The inverse lattice (Π c_i)⁻¹ A(z): signal in, normalized prediction residual out.
#[derive(Clone, Debug)]
pub struct LatticeInverse {
    /// g_i[n−1] for i = 0..P−1.
    backward: Vec<f64>,
}

impl LatticeInverse {
    /// A filter of order `order` with zero state.
    pub fn new(order: usize) -> Self {
        LatticeInverse {
            backward: vec![0.0; order],
        }
    }

    /// One sample through the inverse lattice.
    #[inline]
    pub fn tick(&mut self, stages: &StageCoefficients, s: f64) -> f64 {
        let p = self.backward.len();
        let (k, c, inv_c) = (&stages.k[..p], &stages.c[..p], &stages.inv_c[..p]);
        let g = &mut self.backward[..];
        // Forward from f_0 = s: f_i = (f_{i−1} − k_i g′) / c_i, g_i = −k_i f_i + c_i g′,
        // the same arithmetic as the synthesis stage so the states agree.
        let mut f = s;
        let mut carry = s; // g_0[n]
        for i in 0..p {
            let previous = g[i]; // g_i[n−1]
            g[i] = carry;
            f = (f - k[i] * previous) * inv_c[i];
            carry = -k[i] * f + c[i] * previous;
        }
        f
    }

    /// The samples of `x` through the filter in place, as [`Self::tick`] on each in turn with
    /// the same coefficients, and bit-identical to it. The inverse lattice has no feedback:
    /// stage i of sample n reads only stage i − 1 of samples n and n − 1, so the block is
    /// filtered a stage at a time across its samples (up to [`LANES`] of them, which the
    /// compiler vectorises) instead of a sample at a time through a chain of 2P dependent
    /// operations.
    pub fn block(&mut self, stages: &StageCoefficients, x: &mut [f64]) {
        for chunk in x.chunks_mut(LANES) {
            if let Ok(lanes) = <&mut [f64; LANES]>::try_from(&mut *chunk) {
                self.lanes(stages, lanes);
            } else {
                for s in chunk {
                    *s = self.tick(stages, *s);
                }
            }
        }
    }

    #[inline]
    fn lanes(&mut self, stages: &StageCoefficients, x: &mut [f64; LANES]) {
        let p = self.backward.len();
        let (k, c, inv_c) = (&stages.k[..p], &stages.c[..p], &stages.inv_c[..p]);
        let g = &mut self.backward[..];
        let mut f = *x; // f_i[n] of each sample
        let mut carry = *x; // g_i[n] of each sample (g_0[n] = s[n])
        for i in 0..p {
            // g_i[n − 1]: the block's previous sample, or the state for its first.
            let mut previous = [0.0; LANES];
            previous[0] = g[i];
            previous[1..].copy_from_slice(&carry[..LANES - 1]);
            g[i] = carry[LANES - 1];
            for n in 0..LANES {
                f[n] = (f[n] - k[i] * previous[n]) * inv_c[i];
                carry[n] = -k[i] * f[n] + c[i] * previous[n];
            }
        }
        *x = f;
    }
}

/// Samples filtered together by [`LatticeInverse::block`]: the synthesis's coefficient block.
const LANES: usize = super::COEFFICIENT_BLOCK;

/// The synthesis lattice (Π c_i) / A(z): excitation in, signal out.
#[derive(Clone, Debug)]
pub struct LatticeSynthesis {
    /// g_i[n−1] for i = 0..P−1.
    backward: Vec<f64>,
}

impl LatticeSynthesis {
    /// A filter of order `order` with zero state.
    pub fn new(order: usize) -> Self {
        LatticeSynthesis {
            backward: vec![0.0; order],
        }
    }

    /// One sample through the synthesis lattice (the tests' spelling of a block of one).
    #[cfg(test)]
    pub fn tick(&mut self, stages: &StageCoefficients, x: f64) -> f64 {
        let mut y = [x];
        self.block(stages, &mut y);
        y[0]
    }

    /// The samples of `x` through the filter in place, one after another with the same
    /// coefficients. (Each stage's `c·f + k·g′` as one fused
    /// multiply-add would halve the chain a sample goes through and cut `resynth` and `stretch`
    /// by about a tenth, but it changes the synthesizer's bits, and with them the augmented
    /// copies the built-in lip-sync set is trained on, which `lpvox train` must reproduce.)
    pub fn block(&mut self, stages: &StageCoefficients, x: &mut [f64]) {
        let p = self.backward.len();
        let (k, c) = (&stages.k[..p], &stages.c[..p]);
        let g = &mut self.backward[..];
        for s in x.iter_mut() {
            let mut f = *s;
            for i in (0..p).rev() {
                let previous = g[i];
                let next = c[i] * f + k[i] * previous; // f_i[n]
                if i + 1 < p {
                    g[i + 1] = -k[i] * f + c[i] * previous; // g_{i+1}[n]
                }
                f = next;
            }
            if p > 0 {
                g[0] = f;
            }
            *s = f;
        }
    }

    /// The energy held in the filter state, Σ g_i².
    #[cfg(test)]
    pub fn state_energy(&self) -> f64 {
        self.backward.iter().map(|g| g * g).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::filter::synthesis_filter;
    use crate::analysis::levinson::reflection_to_lpc;
    use proptest::prelude::*;
    use rand::{RngExt, SeedableRng};

    fn random_reflection(rng: &mut rand::rngs::ChaCha8Rng, order: usize, bound: f64) -> Vec<f64> {
        (0..order)
            .map(|_| bound * (2.0 * rng.random::<f64>() - 1.0))
            .collect()
    }

    #[test]
    fn the_inverse_lattice_by_blocks_is_bit_identical_to_one_sample_at_a_time() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(11);
        for order in [0usize, 1, 7, 20, 24] {
            let (mut by_tick, mut by_block) =
                (LatticeInverse::new(order), LatticeInverse::new(order));
            // Blocks of every length up to three of the vector width, each with new stages.
            for len in (0..=3 * LANES).chain([LANES; 5]) {
                let stages =
                    StageCoefficients::from_reflection(&random_reflection(&mut rng, order, 0.99));
                let x: Vec<f64> = (0..len).map(|_| 2.0 * rng.random::<f64>() - 1.0).collect();
                let want: Vec<f64> = x.iter().map(|&s| by_tick.tick(&stages, s)).collect();
                let mut got = x.clone();
                by_block.block(&stages, &mut got);
                for (n, (w, g)) in want.iter().zip(&got).enumerate() {
                    assert_eq!(
                        w.to_bits(),
                        g.to_bits(),
                        "order {order}, block of {len}, sample {n}"
                    );
                }
                assert_eq!(by_tick.backward, by_block.backward);
            }
        }
    }

    #[test]
    fn the_synthesis_lattice_by_blocks_is_the_lattice_sample_by_sample() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(12);
        for order in [0usize, 1, 7, 20, 24] {
            let mut reference = LatticeSynthesis::new(order);
            let mut by_block = LatticeSynthesis::new(order);
            for len in (0..=3 * LANES).chain([LANES; 5]) {
                let stages =
                    StageCoefficients::from_reflection(&random_reflection(&mut rng, order, 0.99));
                let x: Vec<f64> = (0..len).map(|_| 2.0 * rng.random::<f64>() - 1.0).collect();
                let want: Vec<f64> = x.iter().map(|&s| reference.tick(&stages, s)).collect();
                let mut got = x.clone();
                by_block.block(&stages, &mut got);
                for (n, (w, g)) in want.iter().zip(&got).enumerate() {
                    assert_eq!(w.to_bits(), g.to_bits(), "order {order}, {len}, sample {n}");
                }
            }
            assert_eq!(reference.backward, by_block.backward);
        }
    }

    #[test]
    fn interpolation_by_the_vector_kernel_gives_the_same_bits() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(13);
        for order in [1usize, 3, 8, 20, 24, 25] {
            let a = StageCoefficients::from_reflection(&random_reflection(&mut rng, order, 0.99));
            let b = StageCoefficients::from_reflection(&random_reflection(&mut rng, order, 0.99));
            for w in [0.0, 0.125, 0.37, 0.999, 1.0] {
                let mut chosen = StageCoefficients::identity(order);
                let mut portable = StageCoefficients::identity(order);
                chosen.interpolate(&a.k, &a.c, &b.k, &b.c, w);
                portable.interpolate_portable(&a.k, &a.c, &b.k, &b.c, w);
                assert_eq!(chosen, portable, "order {order}, w {w}");
            }
        }
    }

    #[test]
    fn fixed_coefficients_give_the_all_pole_filter_scaled_to_unit_power_gain() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(1);
        for order in [1usize, 2, 7, 24] {
            let k = random_reflection(&mut rng, order, 0.9);
            let stages = StageCoefficients::from_reflection(&k);
            let scale: f64 = stages.c.iter().product();
            let mut a = vec![0.0; order];
            reflection_to_lpc(&k, &mut a);
            let x: Vec<f64> = (0..2000).map(|_| rng.random::<f64>() - 0.5).collect();
            let mut direct = vec![0.0; x.len()];
            synthesis_filter(&x, &a, 0, x.len(), &mut direct);
            let mut syn = LatticeSynthesis::new(order);
            for (i, &s) in x.iter().enumerate() {
                let y = syn.tick(&stages, s);
                let want = scale * direct[i];
                assert!(
                    (y - want).abs() < 1e-9 * (1.0 + want.abs()),
                    "order {order} at {i}: {y} vs {want}"
                );
            }
        }
    }

    #[test]
    fn coefficients_changing_every_sample_still_invert_exactly() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(2);
        let order = 24;
        let a = StageCoefficients::from_reflection(&random_reflection(&mut rng, order, 0.95));
        let b = StageCoefficients::from_reflection(&random_reflection(&mut rng, order, 0.95));
        let mut stages = StageCoefficients::identity(order);
        let mut inv = LatticeInverse::new(order);
        let mut syn = LatticeSynthesis::new(order);
        let mut worst = 0.0f64;
        for i in 0..4000 {
            let s = rng.random::<f64>() - 0.5;
            let w = 0.5 - 0.5 * (i as f64 * 0.01).cos();
            stages.interpolate(&a.k, &a.c, &b.k, &b.c, w);
            let e = inv.tick(&stages, s);
            worst = worst.max((syn.tick(&stages, e) - s).abs());
        }
        assert!(worst < 1e-10, "worst error {worst}");
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(256))]
        #[test]
        fn interpolated_stages_stay_rotations_with_reflection_inside_the_unit_interval(
            k0 in proptest::collection::vec(-0.99999f64..0.99999, 24),
            k1 in proptest::collection::vec(-0.99999f64..0.99999, 24),
            w in 0.0f64..=1.0,
        ) {
            let a = StageCoefficients::from_reflection(&k0);
            let b = StageCoefficients::from_reflection(&k1);
            let mut s = StageCoefficients::identity(24);
            s.interpolate(&a.k, &a.c, &b.k, &b.c, w);
            for (k, c) in s.k.iter().zip(&s.c) {
                prop_assert!(*c > 0.0);
                prop_assert!(k * k + c * c <= 1.0 + 1e-12);
                prop_assert!((k / (k * k + c * c).sqrt()).abs() < 1.0);
            }
        }

        #[test]
        fn no_coefficient_sequence_can_pump_energy_into_the_filter(seed in 0u64..500) {
            // An impulse, then every sample a fresh random and very resonant filter: the energy
            // held in the state (the output is one of its components) never exceeds the energy
            // put in, so the output stays bounded. The plain lattice or the direct form grow
            // without bound under the same treatment.
            let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
            let mut syn = LatticeSynthesis::new(24);
            for i in 0..3000 {
                let k = random_reflection(&mut rng, 24, 0.999);
                let stages = StageCoefficients::from_reflection(&k);
                let y = syn.tick(&stages, if i == 0 { 1.0 } else { 0.0 });
                prop_assert!(syn.state_energy() <= 1.0 + 1e-9);
                prop_assert!(y * y <= 1.0 + 1e-9);
            }
        }
    }
}
