//! The preview page as text: self-contained, its data the lip-sync's, its audio the input's.
//! (What a browser makes of it is tested in `tests/preview_browser.rs`.)

use super::*;
use crate::lipsync::{LipSyncConfig, ReferenceSet};

fn sample(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("samples")
        .join(name)
}

fn options<'a>(config: &'a LipSyncConfig) -> PreviewOptions<'a> {
    PreviewOptions {
        cues: None,
        robot: false,
        link_audio: false,
        lipsync: LipSyncSettings {
            refs: ReferenceSet::builtin(),
            config,
            analysis: config.analysis_for(ReferenceSet::builtin()),
        },
    }
}

/// Every `src="…"` and `href="…"` value in the page.
fn urls(html: &str) -> Vec<&str> {
    let mut out = Vec::new();
    for key in ["src=\"", "href=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(key) {
            rest = &rest[i + key.len()..];
            let end = rest.find('"').unwrap();
            out.push(&rest[..end]);
            rest = &rest[end..];
        }
    }
    out
}

/// The JSON of `<script type="application/json" id="lpvox-data">`.
fn data_block(html: &str) -> serde_json::Value {
    let start = html.find(r#"id="lpvox-data">"#).unwrap() + r#"id="lpvox-data">"#.len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

fn decode_data_url(url: &str, mime: &str) -> Vec<u8> {
    let b64 = url
        .strip_prefix(&format!("data:{mime};base64,"))
        .unwrap_or_else(|| panic!("not a {mime} data URL: {}", &url[..url.len().min(40)]));
    base64::engine::general_purpose::STANDARD
        .decode(b64)
        .unwrap()
}

#[test]
fn the_page_holds_everything_it_shows_and_asks_for_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let input = sample("slt-fox-16k-s16.wav");
    let cues = dir.path().join("other.tsv");
    std::fs::write(&cues, "0.00\tX\n0.50\tA\n0.90\tD\n1.40\tF\n2.00\tX\n").unwrap();
    let out = dir.path().join("page.html");
    let config = LipSyncConfig::default();
    let report = preview_file(
        &input,
        &out,
        &PreviewOptions {
            cues: Some(&cues),
            robot: true,
            ..options(&config)
        },
    )
    .unwrap();
    assert_eq!(report.written, vec![out.clone()]);
    let html = std::fs::read_to_string(&out).unwrap();
    // Every URL the page names is a data: URL or a fragment: nothing to fetch.
    let found = urls(&html);
    assert!(found.len() >= 4, "{found:?}");
    for url in &found {
        assert!(
            url.starts_with("data:") || url.starts_with("url(#"),
            "{}",
            &url[..url.len().min(60)]
        );
    }
    for fetcher in [
        "http://",
        "https://",
        "fetch(",
        "XMLHttpRequest",
        "@import",
        "<link rel=\"stylesheet\"",
    ] {
        let uses = html.matches(fetcher).count();
        // The only http:// is the SVG namespace name, which is never fetched.
        let namespaces = if fetcher == "http://" {
            html.matches("xmlns=\"http://www.w3.org/2000/svg\"").count()
        } else {
            0
        };
        assert_eq!(uses, namespaces, "{fetcher}");
    }
    // Two mouths of nine drawings each, with the ids the page's script and tests use.
    assert_eq!(html.matches(r#"id="mouth""#).count(), 1);
    assert_eq!(html.matches(r#"id="mouth2""#).count(), 1);
    assert_eq!(html.matches("<svg class=\"m-").count(), 18);
    assert!(html.contains(r#"data-time="0.000""#));

    // The data are the lip-sync's.
    let result = lipsync_file(
        &input,
        config.analysis_for(ReferenceSet::builtin()),
        ReferenceSet::builtin(),
        &config,
    )
    .unwrap();
    let data = data_block(&html);
    let page_cues = data["cues"].as_array().unwrap();
    assert_eq!(page_cues.len(), result.mouth_cues.len());
    for (c, want) in page_cues.iter().zip(&result.mouth_cues) {
        // (serde_json's parser is not exactly round-trip; a browser's JSON.parse is.)
        assert!((c[0].as_f64().unwrap() - want.start_s).abs() < 1e-12);
        assert!((c[1].as_f64().unwrap() - want.end_s).abs() < 1e-12);
        assert_eq!(c[2].as_str().unwrap(), want.value.to_string());
    }
    assert_eq!(
        data["phonemes"].as_array().unwrap().len(),
        result.phonemes.len()
    );
    assert!((data["duration"].as_f64().unwrap() - result.duration_s).abs() < 1e-12);
    assert_eq!(data["fps"].as_f64().unwrap(), 30.0);
    assert_eq!(
        data["tracks"]["jawOpen"].as_array().unwrap().len(),
        result.tracks.len()
    );
    let second: Vec<String> = data["second"]["cues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c[2].as_str().unwrap().to_string())
        .collect();
    assert_eq!(second, ["X", "A", "D", "F", "X"]);
    assert_eq!(data["shapeColours"]["A"], "#b2182b");

    // The first track is the input itself (16-bit, its rate); the second the robot voice.
    let audio: Vec<&str> = found
        .iter()
        .copied()
        .filter(|u| u.starts_with("data:audio/wav"))
        .collect();
    assert_eq!(audio.len(), 2);
    let original =
        crate::audio::read_audio_bytes(&decode_data_url(audio[0], "audio/wav"), Path::new("a.wav"))
            .unwrap();
    let input_audio = crate::read_audio(&input).unwrap();
    assert_eq!(original.sample_rate_hz, input_audio.sample_rate_hz);
    assert_eq!(original.samples.len(), input_audio.samples.len());
    let worst = original
        .samples
        .iter()
        .zip(&input_audio.samples)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(worst < 1.0 / 16_000.0, "{worst}");
    let robot =
        crate::audio::read_audio_bytes(&decode_data_url(audio[1], "audio/wav"), Path::new("r.wav"))
            .unwrap();
    assert_eq!(robot.sample_rate_hz, 20_000);
    assert!(
        (robot.duration_s() - input_audio.duration_s()).abs() < 0.5,
        "{}",
        robot.duration_s()
    );
    let robot_peak = robot.samples.iter().fold(0.0f64, |m, s| m.max(s.abs()));
    assert!(robot_peak > 0.05 && robot_peak <= 1.0, "{robot_peak}");
    assert!(html.contains(r#"name="track" value="1""#));
    // The spectrogram is a PNG of 100 columns a second.
    let png_url = found
        .iter()
        .find(|u| u.starts_with("data:image/png"))
        .unwrap();
    let png = decode_data_url(png_url, "image/png");
    let decoder = png::Decoder::new(std::io::Cursor::new(&png[..]));
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    assert_eq!(info.width as f64, (result.duration_s * 100.0).ceil());
    assert_eq!(info.height, 128);
}

#[test]
fn linked_audio_sits_beside_the_page_and_the_page_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let input = sample("ked-hello-16k-s16.wav");
    let out = dir.path().join("my take.html");
    let config = LipSyncConfig::default();
    let report = preview_file(
        &input,
        &out,
        &PreviewOptions {
            link_audio: true,
            robot: true,
            ..options(&config)
        },
    )
    .unwrap();
    let audio = dir.path().join("my take.audio.wav");
    let robot = dir.path().join("my take.robot.wav");
    assert_eq!(
        report.written,
        vec![out.clone(), audio.clone(), robot.clone()]
    );
    let html = std::fs::read_to_string(&out).unwrap();
    assert!(html.contains(r#"src="my%20take.audio.wav""#));
    assert!(html.contains(r#"src="my%20take.robot.wav""#));
    assert!(!html.contains("data:audio/wav"));
    let written = crate::read_audio(&audio).unwrap();
    assert_eq!(
        written.samples.len(),
        crate::read_audio(&input).unwrap().samples.len()
    );
    assert!(crate::read_audio(&robot).unwrap().duration_s() > 4.0);
}

#[test]
fn inputs_are_never_overwritten_and_a_bad_cue_file_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("a.wav");
    std::fs::copy(sample("slt-fox-16k-s16.wav"), &input).unwrap();
    let before = std::fs::read(&input).unwrap();
    let config = LipSyncConfig::default();
    let err = preview_file(&input, &input, &options(&config)).unwrap_err();
    assert!(matches!(err, Error::WouldOverwriteInput { .. }), "{err}");
    assert_eq!(std::fs::read(&input).unwrap(), before);
    // The linked audio would land on the input: refused too.
    let page = dir.path().join("a.html");
    let clash = dir.path().join("a.audio.wav");
    std::fs::copy(&input, &clash).unwrap();
    let err = preview_file(
        &clash,
        &page,
        &PreviewOptions {
            link_audio: true,
            ..options(&config)
        },
    )
    .unwrap_err();
    assert!(matches!(err, Error::WouldOverwriteInput { .. }), "{err}");
    assert!(!page.exists());

    let cues = dir.path().join("bad.tsv");
    std::fs::write(&cues, "0.0\tX\n0.5\tQ\n").unwrap();
    let out = dir.path().join("out.html");
    let err = preview_file(
        &input,
        &out,
        &PreviewOptions {
            cues: Some(&cues),
            ..options(&config)
        },
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("bad.tsv") && err.contains("line 2"), "{err}");
    assert!(!out.exists());
    // Nothing half-written is left behind either.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn names_cannot_break_out_of_the_page() {
    let config = LipSyncConfig::default();
    let audio = crate::read_audio(sample("slt-fox-16k-s16.wav")).unwrap();
    let result = crate::lipsync::lipsync_audio(&audio, ReferenceSet::builtin(), &config).unwrap();
    let evil = "</script><script>alert(1)</script>\"'&";
    let html = render_page(&Page {
        title: evil.into(),
        result: &result,
        tracks: vec![AudioTrack {
            label: evil.into(),
            source: AudioSource::Linked("x.wav".into()),
        }],
        second: Some(SecondMouth {
            label: evil.into(),
            cues: result.mouth_cues.clone(),
        }),
        spectrogram_png: None,
    })
    .unwrap();
    // Two script elements (data and code), each closed once.
    assert_eq!(html.matches("<script").count(), 2);
    assert_eq!(html.matches("</script>").count(), 2);
    assert!(html.contains("&lt;/script&gt;&lt;script&gt;alert(1)&lt;/script&gt;&quot;&#39;&amp;"));
    assert_eq!(data_block(&html)["second"]["label"], evil);
}

#[test]
fn wav_bytes_round_trip_and_loud_signals_are_scaled_to_fit() {
    let samples: Vec<f64> = (0..1000)
        .map(|i| (f64::from(i) * 0.05).sin() * 0.8)
        .collect();
    let back =
        crate::audio::read_audio_bytes(&wav_bytes(&samples, 8000).unwrap(), Path::new("x.wav"))
            .unwrap();
    assert_eq!(back.sample_rate_hz, 8000);
    assert_eq!(back.samples.len(), 1000);
    for (a, b) in back.samples.iter().zip(&samples) {
        // Written at 32767 to full scale, read at 32768 (the crate's WAV convention).
        assert!((a - b).abs() < 2.0 / 32767.0, "{a} {b}");
    }
    let loud: Vec<f64> = samples.iter().map(|s| s * 2.5).collect();
    let back = crate::audio::read_audio_bytes(&wav_bytes(&loud, 8000).unwrap(), Path::new("x.wav"))
        .unwrap();
    let peak = back.samples.iter().fold(0.0f64, |m, s| m.max(s.abs()));
    assert!((peak - 1.0).abs() < 1e-3, "{peak}");
    assert_eq!(url_path_escape("a b/ç.wav"), "a%20b%2F%C3%A7.wav");
    assert_eq!(
        linked_audio_path(Path::new("/x/p.html"), "robot"),
        Path::new("/x/p.robot.wav")
    );
}
