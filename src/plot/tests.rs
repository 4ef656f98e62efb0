//! The figure's data (per-column summaries) and its pictures, read back pixel by pixel.

use super::draw::{self, TimeAxis};
use super::layout::{Panel, Rect};
use super::overview::{FORMANT_TRACKS, OverviewBuilder, SILENT_DB};
use super::*;
use crate::analysis::formants::{Formant, lpc_from_formants};
use crate::analysis::spectrum::lpc_spectrum_naive;
use crate::analysis::{Analyzer, Frame};

const RATE: u32 = 16_000;

/// 0.3 s of silence, 0.6 s of a vowel (pulses at `f0_hz` through resonances at 700, 1200 and
/// 2600 Hz), 0.3 s of silence.
fn vowel_in_silence(f0_hz: f64) -> Vec<f64> {
    let fs = f64::from(RATE);
    let resonances = [(700.0, 80.0), (1200.0, 90.0), (2600.0, 120.0)].map(|(f, b)| Formant {
        frequency: f,
        bandwidth: b,
    });
    let a = lpc_from_formants(&resonances, fs);
    let n = (1.2 * fs) as usize;
    let (on, off) = ((0.3 * fs) as usize, (0.9 * fs) as usize);
    let mut y = vec![0.0; n];
    let period = fs / f0_hz;
    let mut next_pulse = on as f64;
    for t in 0..n {
        let mut v = 0.0;
        if t >= on && t < off && t as f64 >= next_pulse {
            v = 1.0;
            next_pulse += period;
        }
        for (k, ak) in a.iter().enumerate() {
            if t > k {
                v += ak * y[t - k - 1];
            }
        }
        y[t] = v;
    }
    let peak = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    y.iter().map(|v| 0.5 * v / peak).collect()
}

fn analysis_of(signal: &[f64]) -> crate::analysis::Analysis {
    Analyzer::new(AnalysisConfig::for_rate(RATE))
        .unwrap()
        .analyze(signal)
}

/// The brute-force extremes of column `c` of `columns` over `signal`: the samples i with
/// ⌊i · columns / n⌋ = c.
fn column_extremes(signal: &[f64], columns: usize, c: usize) -> (f32, f32) {
    let n = signal.len();
    let mut lo = f32::INFINITY;
    let mut hi = f32::NEG_INFINITY;
    for (i, &x) in signal.iter().enumerate() {
        if i * columns / n == c {
            lo = lo.min(x as f32);
            hi = hi.max(x as f32);
        }
    }
    if lo > hi { (0.0, 0.0) } else { (lo, hi) }
}

/// The frame whose hop holds column `c`'s centre sample (c + ½) · n / columns.
fn centre_frame(frames: &[Frame], n: usize, columns: usize, c: usize) -> &Frame {
    let centre = (2 * c + 1) * n; // in units of 1 / (2 · columns) samples
    frames
        .iter()
        .find(|f| f.start_sample * 2 * columns <= centre && centre < f.end_sample * 2 * columns)
        .expect("a frame covers every sample")
}

fn check_overview_against_brute_force(signal: &[f64], columns: usize) {
    let analysis = analysis_of(signal);
    let ov = Overview::from_analysis(&analysis, columns, 8, None).unwrap();
    let n = signal.len();
    assert_eq!(ov.columns, columns);
    assert!((ov.duration_s - n as f64 / f64::from(RATE)).abs() < 1e-12);
    for c in 0..columns {
        let (lo, hi) = column_extremes(signal, columns, c);
        assert_eq!(
            (ov.wave_min[c], ov.wave_max[c]),
            (lo, hi),
            "column {c} of {columns}, n {n}"
        );
        let f = centre_frame(&analysis.frames, n, columns, c);
        assert_eq!(ov.voiced[c], f.voiced, "column {c}");
        assert_eq!(
            ov.f0_hz[c].to_bits(),
            f.f0_hz.map_or(f32::NAN, |x| x as f32).to_bits(),
            "column {c}"
        );
    }
}

#[test]
fn columns_hold_their_samples_extremes_and_the_frame_at_their_centre() {
    let signal = vowel_in_silence(150.0);
    for columns in [1, 7, 100, 1500] {
        check_overview_against_brute_force(&signal, columns);
    }
}

proptest::proptest! {
    #![proptest_config(crate::test_support::proptest_config(24))]
    /// For any signal length and column count — more columns than samples too — each column's
    /// range is that of its own samples and its frame the one at its centre.
    #[test]
    fn any_length_any_columns(len in 1usize..6000, columns in 1usize..400, seed in 0u64..1000) {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
        let signal: Vec<f64> = (0..len).map(|_| rng.random::<f64>() - 0.5).collect();
        check_overview_against_brute_force(&signal, columns);
    }
}

#[test]
fn the_vowel_shows_its_f0_formants_and_level_and_the_silence_none() {
    let signal = vowel_in_silence(150.0);
    let analysis = analysis_of(&signal);
    let ov = Overview::from_analysis(&analysis, 120, 64, Some(4000.0)).unwrap();
    let (mut vowel, mut silent) = (0, 0);
    for c in 0..ov.columns {
        let t = ov.column_time_s(c);
        let f = &ov.formants_hz[c];
        if (0.4..0.8).contains(&t) {
            vowel += 1;
            assert!(ov.voiced[c], "{t:.3} s");
            assert!(
                (ov.f0_hz[c] - 150.0).abs() < 5.0,
                "{t:.3} s: F0 {}",
                ov.f0_hz[c]
            );
            assert!(ov.level_db[c] > -6.0, "{t:.3} s: {} dB", ov.level_db[c]);
            // F1 and F2 where the filter put them; nothing above the 4 kHz top.
            assert!((f[0] - 700.0).abs() < 35.0, "{t:.3} s: {f:?}");
            assert!((f[1] - 1200.0).abs() < 60.0, "{t:.3} s: {f:?}");
            assert!(f.iter().all(|x| x.is_nan() || *x < 4000.0), "{f:?}");
            // The spectrogram peaks in the row holding F1 or F2.
            let column = &ov.spectrum_db[c * ov.rows..(c + 1) * ov.rows];
            let peak_row = (0..ov.rows)
                .max_by(|&a, &b| column[a].total_cmp(&column[b]))
                .unwrap();
            let peak_hz = ov.row_frequency_hz(peak_row);
            assert!(
                (peak_hz - 700.0).abs() < 80.0 || (peak_hz - 1200.0).abs() < 80.0,
                "{t:.3} s: peak at {peak_hz} Hz"
            );
        } else if !(0.25..=1.0).contains(&t) {
            // Silence (after the vowel, the filter's ringing dies away): no voicing, no
            // formants, and every bin 60 dB or more below the vowel's peak.
            silent += 1;
            assert!(!ov.voiced[c] && ov.f0_hz[c].is_nan(), "{t:.3} s");
            assert!(f.iter().all(|x| x.is_nan()), "{t:.3} s: {f:?}");
            let top = ov.peak_db().unwrap() as f32;
            assert!(
                ov.spectrum_db[c * ov.rows..(c + 1) * ov.rows]
                    .iter()
                    .all(|&v| v < top - 60.0),
                "{t:.3} s"
            );
        }
    }
    assert!(vowel > 30 && silent > 30, "{vowel} {silent}");
    assert_eq!(ov.peak_amplitude(), 0.5);
    assert!(ov.peak_db().is_some());
}

/// Row r of a spectrogram whose rows fall on the evaluator's bins shows
/// 20 log10 |H(e^{jω})| = 20 log10 (α / |A(e^{jω})|) of the column's frame at bin r.
#[test]
fn each_row_is_the_frames_lpc_envelope_in_db() {
    let config = AnalysisConfig::for_rate(RATE);
    // 64 rows up to 8 kHz: row r reads bin r of 64 (ω = π r / 64).
    let (rows, hop) = (64, 100);
    let filters = [
        (
            vec![Formant {
                frequency: 500.0,
                bandwidth: 60.0,
            }],
            0.02,
        ),
        (
            vec![
                Formant {
                    frequency: 1500.0,
                    bandwidth: 100.0,
                },
                Formant {
                    frequency: 3100.0,
                    bandwidth: 200.0,
                },
            ],
            0.5,
        ),
        (vec![], 0.0), // a silent frame: gain 0
    ];
    let total = hop * filters.len();
    let mut builder = OverviewBuilder::new(&config, total, 0.1, filters.len(), rows, None).unwrap();
    for (i, (resonances, gain)) in filters.iter().enumerate() {
        let coefficients = lpc_from_formants(resonances, f64::from(RATE));
        let frame = Frame {
            time_s: 0.0,
            start_sample: i * hop,
            end_sample: (i + 1) * hop,
            gain: *gain,
            error: 0.1,
            voicing_error: 1.0,
            rms: 0.1,
            voiced: false,
            f0_hz: None,
            reflection: vec![0.0; coefficients.len()],
            coefficients,
        };
        builder.push(&frame, &vec![0.0; hop]);
    }
    let ov = builder.finish();
    for (c, (resonances, gain)) in filters.iter().enumerate() {
        let a = lpc_from_formants(resonances, f64::from(RATE));
        let want = lpc_spectrum_naive(&a, *gain, rows);
        for (r, want) in want.iter().enumerate() {
            let got = ov.spectrum_db[c * rows + r];
            if *gain == 0.0 {
                assert_eq!(got, SILENT_DB);
            } else {
                let db = 20.0 * want.log10();
                assert!(
                    (f64::from(got) - db).abs() < 1e-3,
                    "column {c} row {r}: {got} vs {db}"
                );
            }
        }
        // The formants of the frame, F1 first.
        for (k, f) in resonances.iter().enumerate() {
            assert!((f64::from(ov.formants_hz[c][k]) - f.frequency).abs() < 0.01);
        }
        assert!(
            ov.formants_hz[c][resonances.len()..FORMANT_TRACKS]
                .iter()
                .all(|f| f.is_nan())
        );
    }
}

#[test]
fn a_streamed_file_gives_the_overview_of_its_whole_analysis() {
    let signal = vowel_in_silence(120.0);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v.wav");
    crate::audio::write_wav(&path, &signal, RATE, crate::audio::WavFormat::Float32).unwrap();
    let audio = crate::read_audio(&path).unwrap();
    let whole = Overview::from_analysis(&analysis_of(&audio.samples), 333, 40, None).unwrap();
    let streamed =
        Overview::from_file(&path, AnalysisConfig::for_rate(RATE), 333, 40, None).unwrap();
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&streamed.wave_min), bits(&whole.wave_min));
    assert_eq!(bits(&streamed.wave_max), bits(&whole.wave_max));
    assert_eq!(bits(&streamed.spectrum_db), bits(&whole.spectrum_db));
    assert_eq!(bits(&streamed.f0_hz), bits(&whole.f0_hz));
    assert_eq!(streamed.voiced, whole.voiced);
    let formants = |o: &Overview| {
        o.formants_hz
            .iter()
            .flatten()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(formants(&streamed), formants(&whole));
    // Silence and a bad top frequency are refused with what was wrong.
    let err = Overview::from_file(&path, AnalysisConfig::for_rate(RATE), 10, 10, Some(9000.0))
        .unwrap_err()
        .to_string();
    assert!(err.contains("maximum frequency 9000"), "{err}");
}

fn sample(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("samples")
        .join(name)
}

/// The recordings and layout of a figure of the bundled fox sample.
fn fox_figure(size: Size, panels: Panels) -> (Vec<Recording>, Layout, PlotConfig) {
    let config = PlotConfig {
        size,
        panels,
        analysis: AnalysisConfig::for_rate(RATE),
        ..PlotConfig::default()
    };
    config.validate().unwrap();
    let layout = layout(&config, 1).unwrap();
    let recording = read_recording(
        &sample("slt-fox-16k-s16.wav"),
        &config,
        &layout.columns[0],
        None,
    )
    .unwrap();
    (vec![recording], layout, config)
}

fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

struct Image {
    width: u32,
    pixels: Vec<u8>,
}

impl Image {
    fn at(&self, x: u32, y: u32) -> [u8; 3] {
        let i = ((y * self.width + x) * 3) as usize;
        [self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]]
    }
}

const WHITE: [u8; 3] = [255, 255, 255];

#[test]
fn the_png_has_its_size_its_strips_at_the_cue_times_and_a_varied_spectrogram() {
    for size in [Size::default(), "1000x700".parse().unwrap()] {
        let (recordings, layout, config) = fox_figure(size, Panels::ALL);
        let figure = render(&recordings, &layout, config.range_db, ImageFormat::Png).unwrap();
        let (w, h, pixels) = decode_png(&figure.bytes);
        assert_eq!((w, h), (size.width_px, size.height_px));
        let image = Image { width: w, pixels };
        // Not blank: many colours, and not mostly one.
        let mut colours: Vec<[u8; 3]> =
            image.pixels.chunks(3).map(|p| [p[0], p[1], p[2]]).collect();
        let white = colours.iter().filter(|&&c| c == WHITE).count();
        assert!(
            white < colours.len() * 3 / 4,
            "{white} white of {}",
            colours.len()
        );
        colours.sort();
        colours.dedup();
        assert!(colours.len() > 500, "{} colours", colours.len());

        let column = &layout.columns[0];
        let rec = &recordings[0];
        let lipsync = rec.lipsync.as_ref().unwrap();
        // Strips: each segment's colour at its own times (the top row, and the left edge's
        // middle row, where no label reaches).
        let mut checked = 0;
        for (panel, colours) in [
            (
                Panel::Cues,
                lipsync
                    .mouth_cues
                    .iter()
                    .map(|s| (s.start_s, s.end_s, colour::shape_colour(s.value)))
                    .collect::<Vec<_>>(),
            ),
            (
                Panel::Script,
                lipsync
                    .phonemes
                    .iter()
                    .map(|s| (s.start_s, s.end_s, colour::class_colour(s.value)))
                    .collect(),
            ),
        ] {
            let rect = column.rect(panel).unwrap();
            let axis = TimeAxis::new(rect, rec.overview.duration_s);
            for (start, end, want) in colours {
                let (x0, x1) = axis.span(start, end);
                if x1 - x0 < 6 {
                    continue;
                }
                let mid = ((x0 + x1) / 2) as u32;
                assert_eq!(image.at(mid, rect.y + 1), want, "{panel:?} {start}-{end} s");
                assert_eq!(image.at(x0 as u32 + 1, rect.y + rect.height / 2), want);
                assert_eq!(image.at(x1 as u32 - 1, rect.bottom() - 1), want);
                checked += 1;
            }
            // Above and below the strip (outside every panel): white.
            assert_eq!(
                image.at(rect.x + rect.width / 2, rect.y - 1),
                WHITE,
                "{panel:?}"
            );
        }
        assert!(checked > 40, "{checked} segments checked");

        // The spectrogram panel is its raster (the colour scale at each bin), but where the
        // formant tracks are drawn over it.
        let rect = column.rect(Panel::Spectrogram).unwrap();
        let scale = SpectrogramScale::of(&recordings, config.range_db);
        let raster = draw::spectrogram_raster(rec, &scale, rect);
        let (mut same, mut formant, mut other) = (0, 0, 0);
        for y in 0..rect.height {
            for x in 0..rect.width {
                let i = ((y * rect.width + x) * 3) as usize;
                let want = [raster.pixels[i], raster.pixels[i + 1], raster.pixels[i + 2]];
                let got = image.at(rect.x + x, rect.y + y);
                if got == want {
                    same += 1;
                } else if got == colour::FORMANT {
                    formant += 1;
                } else {
                    other += 1;
                }
            }
        }
        let area = rect.width * rect.height;
        assert!(
            same > area * 9 / 10,
            "{same} of {area} pixels are the raster's"
        );
        assert!(formant > area / 200, "{formant} formant pixels");
        assert!(other < area / 500, "{other} other pixels");
        let mut raster_colours: Vec<&[u8]> = raster.pixels.chunks(3).collect();
        raster_colours.sort();
        raster_colours.dedup();
        assert!(
            raster_colours.len() > 200,
            "{} colours",
            raster_colours.len()
        );
        // Speech is brighter than the silence before it.
        let brightness = |c: usize| -> u32 {
            (0..rect.height)
                .map(|y| {
                    image
                        .at(rect.x + c as u32, rect.y + y)
                        .iter()
                        .map(|&v| u32::from(v))
                        .sum::<u32>()
                })
                .sum()
        };
        let ov = &rec.overview;
        let loudest = (0..ov.columns)
            .max_by(|&a, &b| ov.level_db[a].total_cmp(&ov.level_db[b]))
            .unwrap();
        assert!(
            brightness(loudest) > 4 * brightness(0).max(1),
            "{} vs {}",
            brightness(loudest),
            brightness(0)
        );

        // The waveform: each column filled exactly over its samples' range.
        let rect = column.rect(Panel::Waveform).unwrap();
        let peak = ov.peak_amplitude() * 1.05;
        let mut filled_rows = 0;
        for c in 0..ov.columns {
            let (y0, y1) = draw::wave_rows(rect, peak, ov.wave_min[c], ov.wave_max[c]);
            for y in rect.y..rect.bottom() {
                let inside = (y0..y1).contains(&(y as i32));
                let is_wave = image.at(rect.x + c as u32, y) == draw::WAVE;
                assert_eq!(is_wave, inside, "column {c} row {y}: range {y0}..{y1}");
            }
            filled_rows += y1 - y0;
        }
        // Speech fills a good part of the panel; silence a row.
        assert!(
            filled_rows as u32 > rect.height * ov.columns as u32 / 10,
            "{filled_rows}"
        );
        assert_eq!(
            draw::wave_rows(rect, peak, 0.0, 0.0).1 - draw::wave_rows(rect, peak, 0.0, 0.0).0,
            1
        );

        // F0: the voicing band under voiced columns only.
        let rect = column.rect(Panel::F0).unwrap();
        let mut voiced_seen = 0;
        for c in 0..ov.columns {
            let band = image.at(rect.x + c as u32, rect.bottom() - 2) == draw::VOICED;
            assert_eq!(band, ov.voiced[c], "column {c}");
            // An F0 stroke in exactly the columns with an F0, higher for a higher F0.
            let strokes: Vec<u32> = (rect.y..rect.bottom())
                .filter(|&y| image.at(rect.x + c as u32, y) == draw::F0)
                .collect();
            assert_eq!(!strokes.is_empty(), ov.f0_hz[c].is_finite(), "column {c}");
            if let (Some(&y), true) = (strokes.first(), c > 0) {
                let before: Vec<u32> = (rect.y..rect.bottom())
                    .filter(|&y| image.at(rect.x + c as u32 - 1, y) == draw::F0)
                    .collect();
                if let Some(&y_before) = before.first() {
                    let (f, f_before) = (ov.f0_hz[c], ov.f0_hz[c - 1]);
                    if (f - f_before).abs() > 5.0 {
                        assert_eq!(
                            y < y_before,
                            f > f_before,
                            "columns {c}: {f} Hz, {f_before} Hz"
                        );
                    }
                }
            }
            voiced_seen += usize::from(band);
        }
        assert!(voiced_seen > ov.columns / 4, "{voiced_seen}");
    }
}

#[test]
fn the_svg_parses_holds_its_labels_and_its_spectrogram_under_the_drawing() {
    let (recordings, layout, config) = fox_figure(Size::default(), Panels::ALL);
    let figure = render(&recordings, &layout, config.range_db, ImageFormat::Svg).unwrap();
    let text = String::from_utf8(figure.bytes).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let svg = doc.root_element();
    assert_eq!(svg.tag_name().name(), "svg");
    assert_eq!(svg.attribute("width"), Some("1600"));
    assert_eq!(svg.attribute("height"), Some("900"));
    let texts: Vec<String> = svg
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| n.text().unwrap_or("").trim().to_string())
        .collect();
    let lipsync = recordings[0].lipsync.as_ref().unwrap();
    for label in [
        "time (s)",
        "kHz",
        "F0 (Hz)",
        "amplitude",
        "distance",
        "script",
        "cues",
        "0 dB",
        "-70 dB",
    ] {
        assert!(
            texts.iter().any(|t| t == label),
            "no {label:?} in {texts:?}"
        );
    }
    assert!(
        texts[0].starts_with("slt-fox-16k-s16.wav: 4.29 s"),
        "{}",
        texts[0]
    );
    // Every labelled cue letter and script class is there as text.
    for letter in ["B", "C", "D", "X"] {
        assert!(
            lipsync
                .mouth_cues
                .iter()
                .any(|c| c.value.to_string() == letter)
        );
        assert!(texts.iter().any(|t| t == letter), "no cue label {letter}");
    }
    for class in ["sil", "hat", "s"] {
        assert!(texts.iter().any(|t| t == class), "no script label {class}");
    }
    // The spectrogram and its colour bar are PNG images of the panel's size, drawn first.
    let images: Vec<roxmltree::Node> = svg
        .descendants()
        .filter(|n| n.has_tag_name("image"))
        .collect();
    assert_eq!(images.len(), 2);
    let rect = layout.columns[0].rect(Panel::Spectrogram).unwrap();
    let image = images[0];
    let attr = |n: roxmltree::Node, a: &str| n.attribute(a).unwrap().parse::<u32>().unwrap();
    assert_eq!(
        Rect {
            x: attr(image, "x"),
            y: attr(image, "y"),
            width: attr(image, "width"),
            height: attr(image, "height")
        },
        rect
    );
    let href = image.attribute("href").unwrap();
    let png = base64::engine::general_purpose::STANDARD
        .decode(href.strip_prefix("data:image/png;base64,").unwrap())
        .unwrap();
    let (w, h, _) = decode_png(&png);
    assert_eq!((w, h), (rect.width, rect.height));
    let first_elements: Vec<&str> = svg
        .children()
        .filter(|n| n.is_element())
        .take(3)
        .map(|n| n.tag_name().name())
        .collect();
    assert_eq!(first_elements, ["rect", "image", "image"]);
}

#[test]
fn compare_draws_two_recordings_on_one_db_scale() {
    let config = PlotConfig {
        panels: Panels::COMPARE,
        analysis: AnalysisConfig::for_rate(RATE),
        ..PlotConfig::default()
    };
    let a = sample("slt-fox-16k-s16.wav");
    let b = sample("ked-hello-16k-s16.wav");
    let figure = plot_file(&a, Some(&b), &config, ImageFormat::Png).unwrap();
    assert_eq!(figure.layout.columns.len(), 2);
    let (w, h, pixels) = decode_png(&figure.bytes);
    assert_eq!((w, h), (1600, 900));
    let image = Image { width: w, pixels };
    for column in &figure.layout.columns {
        let rect = column.rect(Panel::Spectrogram).unwrap();
        let mut seen: Vec<[u8; 3]> = (0..rect.width)
            .step_by(3)
            .flat_map(|x| (0..rect.height).step_by(3).map(move |y| (x, y)))
            .map(|(x, y)| image.at(rect.x + x, rect.y + y))
            .collect();
        seen.sort();
        seen.dedup();
        assert!(seen.len() > 100, "{} colours", seen.len());
        assert!(column.rect(Panel::Script).is_none());
    }
    // The scale's top is the louder recording's peak, shared by both.
    let layout = layout(&config, 2).unwrap();
    let recs: Vec<Recording> = [&a, &b]
        .iter()
        .zip(&layout.columns)
        .map(|(p, c)| read_recording(p, &config, c, None).unwrap())
        .collect();
    let scale = SpectrogramScale::of(&recs, 70.0);
    let peaks: Vec<f64> = recs.iter().map(|r| r.overview.peak_db().unwrap()).collect();
    assert_eq!(scale.top_db, peaks[0].max(peaks[1]));
    assert!(recs.iter().all(|r| r.lipsync.is_none()));
}

#[test]
fn bad_settings_are_refused_with_what_is_expected() {
    let bad = |c: PlotConfig| c.validate().unwrap_err().to_string();
    let d = PlotConfig::default();
    assert!(bad(PlotConfig { range_db: 5.0, ..d }).contains("dB range 5"));
    assert!(
        bad(PlotConfig {
            max_frequency_hz: Some(12_000.0),
            ..d
        })
        .contains("maximum frequency 12000")
    );
    let tiny = PlotConfig {
        size: "300x200".parse().unwrap(),
        ..d
    };
    assert!(bad(tiny).contains("at least"));
    let missing = std::path::Path::new("/nonexistent/x.wav");
    let err = plot_file(missing, None, &d, ImageFormat::Png)
        .unwrap_err()
        .to_string();
    assert!(err.contains("/nonexistent/x.wav"), "{err}");
}
