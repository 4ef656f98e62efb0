//! What the figure reads of one recording, summarised once per pixel column, so a figure of a
//! recording of any length is drawn from a fixed amount of data and the recording is never
//! held whole (it streams through [`crate::analysis::analyze_file`]).
//!
//! Each column covers an equal share of the signal. The waveform keeps the column's lowest and
//! highest sample; every other series takes the analysis frame whose hop holds the column's
//! centre: its LPC envelope |H(e^{jω})| = α / |A(e^{jω})| (Lewis, eq. 4) in dB, its formants
//! (the roots of A(z), [`crate::analysis::formants`]), F0 and voicing, and its level.

use std::path::Path;

use crate::analysis::{Analysis, AnalysisConfig, Analyzer, Frame, LpcSpectrum, formants};
use crate::error::{Error, Result};

/// Formant tracks kept per column (F1–F4).
pub const FORMANT_TRACKS: usize = 4;

/// Formants wider than this are not drawn: such roots of A(z) shape the spectral tilt rather
/// than a resonance (Praat's formant tracker keeps F1–F5 below a few hundred Hz of bandwidth).
pub const MAX_FORMANT_BANDWIDTH_HZ: f64 = 500.0;

/// One recording, one value per pixel column (see the [module documentation](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct Overview {
    /// Duration of the analysed signal, seconds.
    pub duration_s: f64,
    /// The analysis sample rate, Hz.
    pub sample_rate_hz: u32,
    /// Pixel columns.
    pub columns: usize,
    /// Spectrogram rows (frequencies) per column; row r is centred on (r + ½) · max / rows Hz.
    pub rows: usize,
    /// The top of the spectrogram, Hz.
    pub max_frequency_hz: f64,
    /// The lowest sample in each column.
    pub wave_min: Vec<f32>,
    /// The highest sample in each column.
    pub wave_max: Vec<f32>,
    /// 20 log10 |H| of each column's frame at each row, `[column * rows + row]`, row 0 lowest.
    pub spectrum_db: Vec<f32>,
    /// Each column's formants below `max_frequency_hz` and narrower than
    /// [`MAX_FORMANT_BANDWIDTH_HZ`], ascending, NaN where there are fewer (none in silence).
    pub formants_hz: Vec<[f32; FORMANT_TRACKS]>,
    /// Each column's F0 in Hz, NaN where unvoiced.
    pub f0_hz: Vec<f32>,
    /// Each column's voicing decision.
    pub voiced: Vec<bool>,
    /// Each column's frame RMS in dB re the file's loud level.
    pub level_db: Vec<f32>,
}

impl Overview {
    /// Streams the file at `path` through an analysis with `config` and summarises it in
    /// `columns` columns and `rows` spectrogram rows up to `max_frequency_hz` (the analysis
    /// Nyquist frequency when `None`).
    pub fn from_file(
        path: &Path,
        config: AnalysisConfig,
        columns: usize,
        rows: usize,
        max_frequency_hz: Option<f64>,
    ) -> Result<Overview> {
        let mut analyzer = Analyzer::new(config)?;
        let (_, builder) = crate::analysis::analyze_file(
            path,
            &mut analyzer,
            |info| {
                if info.samples == 0 {
                    return Err(Error::Empty { path: path.into() });
                }
                OverviewBuilder::new(
                    &config,
                    info.samples,
                    info.loud_level,
                    columns,
                    rows,
                    max_frequency_hz,
                )
            },
            |builder, hop| {
                builder.push(hop.frame, hop.signal);
                Ok(())
            },
        )?;
        Ok(builder.finish())
    }

    /// The summary of an analysis already in memory (the same as [`from_file`](Self::from_file)
    /// of the file it came from).
    pub fn from_analysis(
        analysis: &Analysis,
        columns: usize,
        rows: usize,
        max_frequency_hz: Option<f64>,
    ) -> Result<Overview> {
        let mut builder = OverviewBuilder::new(
            &analysis.config,
            analysis.signal.len(),
            analysis.loud_level,
            columns,
            rows,
            max_frequency_hz,
        )?;
        let len = analysis.signal.len();
        for frame in &analysis.frames {
            let hop = &analysis.signal[frame.start_sample.min(len)..frame.end_sample.min(len)];
            builder.push(frame, hop);
        }
        Ok(builder.finish())
    }

    /// The centre time of column `c`, seconds.
    pub fn column_time_s(&self, c: usize) -> f64 {
        (c as f64 + 0.5) * self.duration_s / self.columns as f64
    }

    /// The centre frequency of spectrogram row `r`, Hz.
    pub fn row_frequency_hz(&self, r: usize) -> f64 {
        (r as f64 + 0.5) * self.max_frequency_hz / self.rows as f64
    }

    /// The loudest spectrogram value, dB (`None` when every frame is silent).
    pub fn peak_db(&self) -> Option<f64> {
        self.spectrum_db
            .iter()
            .copied()
            .filter(|v| v.is_finite() && *v > SILENT_DB)
            .fold(None, |m: Option<f32>, v| Some(m.map_or(v, |m| m.max(v))))
            .map(f64::from)
    }

    /// The largest |sample|.
    pub fn peak_amplitude(&self) -> f64 {
        self.wave_min
            .iter()
            .chain(&self.wave_max)
            .fold(0.0f64, |m, v| m.max(f64::from(v.abs())))
    }
}

/// The dB value stored for a frame of zero gain (|H| = 0).
pub const SILENT_DB: f32 = -300.0;

/// Builds an [`Overview`] from frames in time order and their hops of the signal.
#[derive(Debug)]
pub struct OverviewBuilder {
    overview: Overview,
    total_samples: usize,
    /// The first column no frame has filled yet.
    next_column: usize,
    spectrum: LpcSpectrum,
    magnitude: Vec<f64>,
    /// The spectrum bin each row reads.
    row_bins: Vec<usize>,
    loud_level: f64,
    silence_db: f64,
}

impl OverviewBuilder {
    /// A builder for a signal of `total_samples` samples analysed with `config`, whose loud
    /// level (the silence gate's reference) is `loud_level`.
    pub fn new(
        config: &AnalysisConfig,
        total_samples: usize,
        loud_level: f64,
        columns: usize,
        rows: usize,
        max_frequency_hz: Option<f64>,
    ) -> Result<Self> {
        let nyquist = f64::from(config.sample_rate_hz) / 2.0;
        let max_frequency_hz = max_frequency_hz.unwrap_or(nyquist);
        if !(max_frequency_hz.is_finite() && max_frequency_hz > 0.0 && max_frequency_hz <= nyquist)
        {
            return Err(Error::invalid(
                "maximum frequency",
                max_frequency_hz,
                format!(
                    "expected 0-{nyquist} Hz (half the {} Hz analysis rate)",
                    config.sample_rate_hz
                ),
            ));
        }
        if columns == 0 || total_samples == 0 {
            return Err(Error::Internal(format!(
                "an overview of {columns} columns of {total_samples} samples"
            )));
        }
        // Enough points that neighbouring rows read different bins.
        let points = ((rows.max(1) as f64 * nyquist / max_frequency_hz).ceil() as usize)
            .next_power_of_two()
            .max(64);
        let row_bins = (0..rows)
            .map(|r| {
                let f = (r as f64 + 0.5) * max_frequency_hz / rows as f64;
                ((f / nyquist * points as f64) as usize).min(points - 1)
            })
            .collect();
        Ok(OverviewBuilder {
            overview: Overview {
                duration_s: total_samples as f64 / f64::from(config.sample_rate_hz),
                sample_rate_hz: config.sample_rate_hz,
                columns,
                rows,
                max_frequency_hz,
                wave_min: vec![f32::INFINITY; columns],
                wave_max: vec![f32::NEG_INFINITY; columns],
                spectrum_db: vec![SILENT_DB; columns * rows],
                formants_hz: vec![[f32::NAN; FORMANT_TRACKS]; columns],
                f0_hz: vec![f32::NAN; columns],
                voiced: vec![false; columns],
                level_db: vec![SILENT_DB; columns],
            },
            total_samples,
            next_column: 0,
            spectrum: LpcSpectrum::new(points),
            magnitude: vec![0.0; points],
            row_bins,
            loud_level,
            silence_db: config.silence_db,
        })
    }

    /// The next frame and its hop of the signal (samples `frame.start_sample..` at the
    /// analysis rate; the last hop may be cut short at the end of the signal).
    pub fn push(&mut self, frame: &Frame, hop: &[f64]) {
        let ov = &mut self.overview;
        // Waveform: every sample widens its column's range. Column c holds the samples i with
        // floor(i · columns / total) = c, so it starts at ceil(c · total / columns).
        let (columns, total) = (ov.columns as u128, self.total_samples as u128);
        let first_sample = frame.start_sample.min(self.total_samples);
        let mut column = (first_sample as u128 * columns / total) as usize;
        let mut next_start = ((column as u128 + 1) * total).div_ceil(columns);
        let end = (frame.start_sample + hop.len()).min(self.total_samples);
        for (i, &x) in (first_sample..end).zip(hop) {
            while i as u128 >= next_start {
                column += 1;
                next_start = ((column as u128 + 1) * total).div_ceil(columns);
            }
            let x = x as f32;
            ov.wave_min[column] = ov.wave_min[column].min(x);
            ov.wave_max[column] = ov.wave_max[column].max(x);
        }
        // Every column whose centre sample lies in this frame's hop reads this frame.
        let first = self.next_column;
        // Column c's centre is sample (c + ½) · total / columns.
        let centre_before_end = |c: usize| {
            let centre = (2 * c as u128 + 1) * self.total_samples as u128;
            centre < 2 * (frame.end_sample as u128) * (ov.columns as u128)
        };
        while self.next_column < ov.columns && centre_before_end(self.next_column) {
            self.next_column += 1;
        }
        if first == self.next_column {
            return;
        }
        let level_db = if self.loud_level > 0.0 && frame.rms > 0.0 {
            (20.0 * (frame.rms / self.loud_level).log10()) as f32
        } else {
            SILENT_DB
        };
        let rows = ov.rows;
        if rows > 0 {
            self.spectrum
                .magnitude(&frame.coefficients, frame.gain, &mut self.magnitude);
        }
        let mut tracks = [f32::NAN; FORMANT_TRACKS];
        if f64::from(level_db) > -self.silence_db {
            let rate = f64::from(ov.sample_rate_hz);
            let found = formants(&frame.coefficients, rate)
                .into_iter()
                .filter(|f| {
                    f.bandwidth < MAX_FORMANT_BANDWIDTH_HZ && f.frequency < ov.max_frequency_hz
                })
                .take(FORMANT_TRACKS);
            for (slot, f) in tracks.iter_mut().zip(found) {
                *slot = f.frequency as f32;
            }
        }
        for c in first..self.next_column {
            for (r, &bin) in self.row_bins.iter().enumerate() {
                let m = self.magnitude[bin];
                ov.spectrum_db[c * rows + r] = if m > 0.0 {
                    ((20.0 * m.log10()) as f32).max(SILENT_DB)
                } else {
                    SILENT_DB
                };
            }
            ov.formants_hz[c] = tracks;
            ov.f0_hz[c] = frame.f0_hz.map_or(f32::NAN, |f| f as f32);
            ov.voiced[c] = frame.voiced;
            ov.level_db[c] = level_db;
        }
    }

    /// The overview (columns no frame reached, which a complete analysis never leaves, stay
    /// silent).
    pub fn finish(mut self) -> Overview {
        let ov = &mut self.overview;
        for (lo, hi) in ov.wave_min.iter_mut().zip(&mut ov.wave_max) {
            if lo > hi {
                // A column narrower than a sample (more columns than samples) holds none.
                (*lo, *hi) = (0.0, 0.0);
            }
        }
        self.overview
    }
}
