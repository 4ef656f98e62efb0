//! The whole-file synthesizer as it was before the stream became the one engine: kept only as
//! the reference the stream is checked against, the way RustFFT keeps a naive DFT in its tests.
//! Every configuration's streamed output must equal this, sample for sample
//! ([`super::stream`]'s tests).

use super::bands::{self, BANDS, BandVoicing, FilterKind, SHAPING_HALF_TAPS, ShapingBank};
use super::excitation::{self, PulseShape};
use super::lattice::{self, LatticeInverse, LatticeSynthesis, StageCoefficients};
use super::psola_stream::Retiming;
use super::residual::block_position;
use super::vocoder::{
    BandWindow, SHAPING_BLOCK, add_shaped_pulse_at, band_mix, block_noise_filter, median_f0,
    noise_filter, silence_gate_of,
};
use super::{COEFFICIENT_BLOCK, Excitation, Mix, ReverbKind, SYNTHETIC_HIGH_PASS_HZ, SynthConfig};
use super::{formant, psola, reverb};
use crate::analysis::filter::{de_emphasis, pre_emphasis};
use crate::analysis::{Analysis, FrameGrid, GridPoint};

/// Synthesizes audio at the analysis rate from the whole `analysis`: `cfg.output_len` samples,
/// plus the reverb's tail when there is one.
pub(crate) fn synthesize(cfg: &SynthConfig, analysis: &Analysis) -> Vec<f64> {
    if analysis.frames.is_empty() {
        return Vec::new();
    }
    // A pitch change by resampling widens every filter's bandwidths, analysis and synthesis.
    let expanded;
    let analysis = match cfg.retiming() {
        Retiming::WsolaResampled(_)
            if cfg.excitation == Excitation::Residual && !cfg.keeps_pitch() =>
        {
            expanded = expand_bandwidths(analysis, super::wsola::PITCH_BANDWIDTH_EXPANSION);
            &expanded
        }
        _ => analysis,
    };
    let table = ReferenceFilters::new(analysis);
    let mu = analysis.pre_emphasis_coefficient();
    let (excitation, positions) = match cfg.excitation {
        Excitation::Residual => {
            // Always the analysis filters' residual; a formant shift changes only synthesis.
            let residual = table.residual(&analysis.signal, mu);
            if cfg.tempo == 1.0 && cfg.keeps_pitch() {
                (residual, None)
            } else {
                stretched_residual(cfg, analysis, &residual)
            }
        }
        // The band voicing reads the analysis's own (frame-switched) residual.
        _ => (vocoder_excitation(analysis, cfg, &analysis.residual), None),
    };
    let table = if cfg.formant_shift == 1.0 {
        table
    } else {
        ReferenceFilters::shifted(analysis, cfg.formant_shift)
    };
    let mut out = table.synthesize(&excitation, cfg.tempo, positions.as_deref());
    de_emphasis(&mut out, mu);
    let rate = f64::from(analysis.config.sample_rate_hz);
    if let (Retiming::WsolaResampled(_), Some(positions)) = (cfg.retiming(), &positions) {
        // The level kept block by block, at each block's source position.
        let grid = FrameGrid::new(&analysis.config);
        let count = analysis.frames.len();
        let mut level = super::output::LevelMatch::new(COEFFICIENT_BLOCK, rate);
        let len = out.len();
        for (b, block) in out.chunks_mut(COEFFICIENT_BLOCK).enumerate() {
            let at = grid.locate(positions[super::residual::block_source(b, len)], count);
            let (x, y) = (analysis.frames[at.m0].rms, analysis.frames[at.m1].rms);
            level.apply(block, x + at.w * (y - x));
        }
    }
    if cfg.excitation != Excitation::Residual {
        bands::high_pass(&mut out, SYNTHETIC_HIGH_PASS_HZ, rate);
    }
    if cfg.reverb != ReverbKind::None {
        out = reverb::Reverb::new(cfg.reverb, rate, cfg.room_size, cfg.damping, cfg.reverb_mix)
            .process(&out);
    }
    out
}

/// The residual re-timed for the tempo and pitch controls: by WSOLA with the pitch kept (and
/// the source position of every output sample, which the synthesis filter follows), else
/// pitch-synchronously (LP-PSOLA).
fn stretched_residual(
    cfg: &SynthConfig,
    analysis: &Analysis,
    residual: &[f64],
) -> (Vec<f64>, Option<Vec<f64>>) {
    let rate = f64::from(analysis.config.sample_rate_hz);
    let len = cfg.output_len(residual.len());
    match cfg.retiming() {
        Retiming::Wsola => {
            let (e, p) =
                super::wsola::wsola_whole(&analysis.signal, residual, rate, cfg.tempo, len);
            return (e, Some(p));
        }
        Retiming::WsolaResampled(pitch) => {
            let (e, p) = super::wsola::wsola_pitch_whole(
                &analysis.signal,
                residual,
                rate,
                cfg.tempo,
                pitch,
                len,
            );
            return (e, Some(p));
        }
        Retiming::Psola => {}
    }
    let marks = psola::pitch_marks(analysis, residual);
    let grid = FrameGrid::new(&analysis.config);
    let count = analysis.frames.len();
    let median = median_f0(analysis);
    let f0 = fill_f0_gaps(&analysis.frames.iter().map(|f| f.f0_hz).collect::<Vec<_>>());
    // Per frame, output F0 / input F0.
    let ratio: Vec<f64> = f0
        .iter()
        .map(|f| match (f, median) {
            (Some(f), Some(m)) => cfg.map_f0(*f, m) / f,
            _ => 1.0,
        })
        .collect();
    let excitation = psola::overlap_add(
        residual,
        &marks,
        rate,
        cfg.tempo,
        cfg.output_len(residual.len()),
        |pos| {
            let at = grid.locate(pos, count);
            ratio[at.m0] + at.w * (ratio[at.m1] - ratio[at.m0])
        },
    );
    (excitation, None)
}

/// `analysis` with every frame's poles moved to `gamma` times their radius (a_k → γ^k a_k; a
/// frame whose step-down fails keeps its filter).
fn expand_bandwidths(analysis: &Analysis, gamma: f64) -> Analysis {
    let mut out = analysis.clone();
    for f in &mut out.frames {
        // γ^k by repeated products, as the stream's frame queue forms them.
        let mut a = f.coefficients.clone();
        let mut g = 1.0;
        for a in &mut a {
            g *= gamma;
            *a *= g;
        }
        let mut k = vec![0.0; a.len()];
        if crate::analysis::levinson::lpc_to_reflection(&a, &mut k) {
            f.coefficients = a;
            f.reflection = k;
        }
    }
    out
}

/// The lattice residual of an analysis (for tests of the parts that read it).
pub(crate) fn lattice_residual(analysis: &Analysis) -> Vec<f64> {
    ReferenceFilters::new(analysis).residual(&analysis.signal, analysis.pre_emphasis_coefficient())
}

/// Every frame's stage coefficients, frame after frame (count × order), and the whole-signal
/// lattices over them.
#[derive(Clone, Debug)]
struct ReferenceFilters {
    grid: FrameGrid,
    count: usize,
    order: usize,
    k: Vec<f64>,
    c: Vec<f64>,
}

impl ReferenceFilters {
    fn new(analysis: &Analysis) -> Self {
        let order = analysis.config.order;
        let mut k = Vec::with_capacity(analysis.frames.len() * order);
        for f in &analysis.frames {
            debug_assert_eq!(f.reflection.len(), order);
            k.extend_from_slice(&f.reflection);
        }
        let c = k.iter().map(|&k| lattice::cosine(k)).collect();
        ReferenceFilters {
            grid: FrameGrid::new(&analysis.config),
            count: analysis.frames.len(),
            order,
            k,
            c,
        }
    }

    /// The frames' filters with their formants scaled by `factor` ([`formant`]).
    fn shifted(analysis: &Analysis, factor: f64) -> Self {
        let order = analysis.config.order;
        let mut shifter = formant::FormantShifter::new();
        let mut k = vec![0.0; analysis.frames.len() * order];
        for (f, out) in analysis.frames.iter().zip(k.chunks_mut(order.max(1))) {
            shifter.shift(&f.coefficients, factor, out);
        }
        let c = k.iter().map(|&k| lattice::cosine(k)).collect();
        ReferenceFilters {
            grid: FrameGrid::new(&analysis.config),
            count: analysis.frames.len(),
            order,
            k,
            c,
        }
    }

    #[inline]
    fn frame(&self, m: usize) -> (&[f64], &[f64]) {
        let span = m * self.order..(m + 1) * self.order;
        (&self.k[span.clone()], &self.c[span])
    }

    /// The stages at source position `pos` (samples at the analysis rate).
    #[inline]
    fn stages_at(&self, pos: f64, out: &mut StageCoefficients) {
        let at = self.grid.locate(pos, self.count);
        let (k0, c0) = self.frame(at.m0);
        let (k1, c1) = self.frame(at.m1);
        out.interpolate(k0, c0, k1, c1, at.w);
    }

    /// The residual of the pre-emphasised `signal` through the inverse lattice with the frames'
    /// coefficients interpolated between frame centres: the excitation [`Self::synthesize`]
    /// (tempo 1) turns back into the pre-emphasised signal.
    fn residual(&self, signal: &[f64], mu: f64) -> Vec<f64> {
        let mut out = vec![0.0; signal.len()];
        pre_emphasis(signal, mu, &mut out);
        let mut stages = StageCoefficients::identity(self.order);
        let mut filter = LatticeInverse::new(self.order);
        for (b, block) in out.chunks_mut(COEFFICIENT_BLOCK).enumerate() {
            self.stages_at(block_position(b, 1.0), &mut stages);
            for s in block {
                *s = filter.tick(&stages, *s);
            }
        }
        out
    }

    /// `excitation` through the synthesis lattice, output sample n reading the coefficients at
    /// source position n · `tempo`, or, given the `positions` the excitation's samples came
    /// from, at the position of each block's middle sample ([`block_source`]).
    fn synthesize(&self, excitation: &[f64], tempo: f64, positions: Option<&[f64]>) -> Vec<f64> {
        let mut out = excitation.to_vec();
        let mut stages = StageCoefficients::identity(self.order);
        let mut filter = LatticeSynthesis::new(self.order);
        let len = out.len();
        for (b, block) in out.chunks_mut(COEFFICIENT_BLOCK).enumerate() {
            let pos = match positions {
                Some(p) => p[super::residual::block_source(b, len)],
                None => block_position(b, tempo),
            };
            self.stages_at(pos, &mut stages);
            filter.block(&stages, block);
        }
        out
    }
}

/// Per-frame controls of the synthetic excitation.
#[derive(Clone, Debug)]
struct Controls {
    /// RMS of the pre-emphasised frame (gain / Π c_i).
    level: Vec<f64>,
    /// Output F0 in Hz; 0 where there is none.
    f0_hz: Vec<f64>,
    /// Per frame, per band: amplitude of the pulses, √v_b.
    pulse: Vec<[f64; BANDS]>,
    /// Per frame, per band: amplitude of the noise, √(1 − v_b).
    noise: Vec<[f64; BANDS]>,
    /// Whether any frame mixes within a frame (needs the shaping filters).
    mixed: bool,
}

/// The loud level below which frames are silence, as the analysis gates voicing: the file's
/// 99th-percentile frame RMS, `silence_db` down.
fn silence_gate(analysis: &Analysis) -> f64 {
    silence_gate_of(analysis.loud_level, analysis.config.silence_db)
}

/// F0 at every frame: voiced frames keep theirs; gaps between voiced frames are bridged by
/// interpolation in log F0, and the ends hold the nearest voiced value (so the pulse phase runs
/// on smoothly through a short unvoiced consonant). `None` everywhere if nothing is voiced.
pub(crate) fn fill_f0_gaps(f0: &[Option<f64>]) -> Vec<Option<f64>> {
    let voiced: Vec<usize> = (0..f0.len()).filter(|&i| f0[i].is_some()).collect();
    let (Some(&first), Some(&last)) = (voiced.first(), voiced.last()) else {
        return vec![None; f0.len()];
    };
    let mut out = f0.to_vec();
    for slot in out.iter_mut().take(first) {
        *slot = f0[first];
    }
    for slot in out.iter_mut().skip(last + 1) {
        *slot = f0[last];
    }
    for pair in voiced.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let (la, lb) = (f0[a].unwrap_or(1.0).ln(), f0[b].unwrap_or(1.0).ln());
        for (i, slot) in out.iter_mut().enumerate().take(b).skip(a + 1) {
            let w = (i - a) as f64 / (b - a) as f64;
            *slot = Some((la + w * (lb - la)).exp());
        }
    }
    out
}

impl Controls {
    fn new(analysis: &Analysis, cfg: &SynthConfig, residual: &[f64]) -> Self {
        let frames = &analysis.frames;
        let rate = f64::from(analysis.config.sample_rate_hz);
        let level = frames
            .iter()
            .map(|f| {
                let c: f64 = f.reflection.iter().map(|&k| lattice::cosine(k)).product();
                f.gain / c
            })
            .collect();
        let mut f0: Vec<Option<f64>> =
            fill_f0_gaps(&frames.iter().map(|f| f.f0_hz).collect::<Vec<_>>());
        let (on, off) = ([1.0; BANDS], [0.0; BANDS]);
        let mut pulse = vec![off; frames.len()];
        let mut noise = vec![on; frames.len()];
        let mut mixed = false;
        match (cfg.excitation, cfg.mix) {
            (Excitation::Noise | Excitation::Residual, _) => {}
            (Excitation::Pulse, _) => {
                pulse.fill(on);
                noise.fill(off);
            }
            (Excitation::Vocoder, Mix::None) => {
                for (m, f) in frames.iter().enumerate() {
                    if f.voiced && f.f0_hz.is_some() {
                        (pulse[m], noise[m]) = (on, off);
                    }
                }
            }
            (Excitation::Vocoder, Mix::Bands) => {
                mixed = true;
                let gate = silence_gate(analysis);
                let bv = BandVoicing::new(residual, rate);
                let hop = analysis.config.hop_samples();
                let window = analysis.config.window_samples();
                for (m, f) in frames.iter().enumerate() {
                    let voiced = f.voiced && f.f0_hz.is_some();
                    let Some(at) = BandWindow::of(m, f0[m], voiced, f.rms, gate, rate, hop, window)
                    else {
                        continue;
                    };
                    let found = bv.frame(at.centre, at.len, at.period);
                    let Some((p, n, partly_f0)) = band_mix(&found, voiced, rate) else {
                        continue;
                    };
                    if partly_f0.is_some() {
                        f0[m] = partly_f0;
                    }
                    (pulse[m], noise[m]) = (p, n);
                }
            }
        }
        let median = median_f0(analysis);
        let f0_hz = f0
            .iter()
            .map(|f0| match (f0, median) {
                (Some(f0), Some(median)) => cfg.map_f0(*f0, median),
                _ => cfg.pitch_hz.map_or(0.0, |hz| hz * cfg.pitch_scale),
            })
            .collect();
        Controls {
            level,
            f0_hz,
            pulse,
            noise,
            mixed,
        }
    }
}

#[inline]
pub(crate) fn lerp(values: &[f64], at: GridPoint) -> f64 {
    values[at.m0] + at.w * (values[at.m1] - values[at.m0])
}

#[inline]
pub(crate) fn lerp_bands(values: &[[f64; BANDS]], at: GridPoint) -> [f64; BANDS] {
    let (a, b) = (&values[at.m0], &values[at.m1]);
    std::array::from_fn(|i| a[i] + at.w * (b[i] - a[i]))
}

/// The excitation for `cfg.excitation` (any but residual), `cfg.output_len` samples long:
/// pulses and noise weighted per band, times each frame's level, read at source position
/// n · tempo. `residual` is a prediction residual of the analysed signal (for the band voicing).
fn vocoder_excitation(analysis: &Analysis, cfg: &SynthConfig, residual: &[f64]) -> Vec<f64> {
    let grid = FrameGrid::new(&analysis.config);
    let count = analysis.frames.len();
    let len = cfg.output_len(analysis.signal.len());
    if count == 0 {
        return vec![0.0; len];
    }
    let rate = f64::from(analysis.config.sample_rate_hz);
    let controls = Controls::new(analysis, cfg, residual);
    let at = |n: usize| grid.locate(n.min(len - 1) as f64 * cfg.tempo, count);
    let mut out = vec![0.0; len];
    // Per-sample F0 (for the pulse phase) and level, from one grid lookup per sample.
    let (mut f0, mut level) = (vec![0.0; len], vec![0.0; len]);
    for (n, (f, l)) in f0.iter_mut().zip(level.iter_mut()).enumerate() {
        let p = at(n);
        *f = lerp(&controls.f0_hz, p);
        *l = lerp(&controls.level, p);
    }

    // Pulses: phase-continuous at the per-sample F0, each shaped by the band weights at its time.
    if cfg.excitation != Excitation::Noise {
        let bank = controls.mixed.then(|| ShapingBank::new(rate));
        let mut h = vec![0.0; 2 * SHAPING_HALF_TAPS + 1];
        let mut scratch = Vec::new();
        for (start, period) in excitation::pulse_times(&f0, rate) {
            let weights = lerp_bands(&controls.pulse, at(start.max(0.0) as usize));
            if weights.iter().all(|&w| w == 0.0) {
                continue;
            }
            match &bank {
                None => excitation::add_pulse(cfg.pulse, start, period, weights[0], &mut out),
                Some(bank) => {
                    bank.shape(&weights, &mut h);
                    add_shaped_pulse(cfg.pulse, start, period, &h, &mut scratch, &mut out);
                }
            }
        }
    }

    // Noise: seeded, weighted per band through the frame-interpolated shaping filter.
    if cfg.excitation != Excitation::Pulse {
        let mut noise = vec![0.0; len];
        excitation::white_noise(cfg.seed, &mut noise);
        if controls.mixed {
            let bank = ShapingBank::new(rate);
            let filters: Vec<(Vec<f64>, FilterKind)> = controls
                .noise
                .iter()
                .map(|w| noise_filter(&bank, w))
                .collect();
            bands::shaped(
                &noise,
                SHAPING_BLOCK,
                |n, h| {
                    let at = at(n);
                    let (a, b) = (&filters[at.m0], &filters[at.m1]);
                    block_noise_filter((&a.0, a.1), (&b.0, b.1), at.w, h)
                },
                &mut out,
            );
        } else {
            for (n, (o, x)) in out.iter_mut().zip(&noise).enumerate() {
                *o += lerp_bands(&controls.noise, at(n))[0] * x;
            }
        }
    }

    for (o, l) in out.iter_mut().zip(&level) {
        *o *= l;
    }
    out
}

/// Adds one pulse convolved with the zero-phase shaping filter `h`.
fn add_shaped_pulse(
    shape: PulseShape,
    start: f64,
    period: f64,
    h: &[f64],
    scratch: &mut Vec<f64>,
    out: &mut [f64],
) {
    add_shaped_pulse_at(shape, start, period, h, scratch, out, 0);
}
