//! `lpvox preview` pages in a real browser: Debian's headless Chromium, driven over the
//! DevTools protocol (tests/support/browser.rs). Without a browser these skip with one line
//! (`LPVOX_REQUIRE_BROWSER=1`, as `.ci/run` sets, makes that a failure).
#![cfg(feature = "plot")]

#[path = "support/browser.rs"]
mod browser;
#[path = "support/cli.rs"]
mod cli;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

use browser::Browser;
use cli::{lpvox, sample};
use serde_json::Value;

/// The second mouth's cues (a Rhubarb TSV written by hand).
const OTHER_TSV: &str = "0.00\tX\n0.50\tA\n0.90\tD\n1.40\tF\n2.00\tX\n";

/// A cue: start, end, shape letter.
type Cue = (f64, f64, String);

/// The pages the tests open, made once: the fox sample with a second mouth and the robot
/// track (embedded), and with its audio linked beside it; plus lpvox's own cues for it.
struct Pages {
    _dir: tempfile::TempDir,
    embedded: PathBuf,
    linked: PathBuf,
    cues: Vec<Cue>,
    other: Vec<Cue>,
}

fn pages() -> &'static Pages {
    static PAGES: OnceLock<Pages> = OnceLock::new();
    PAGES.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let input = sample("slt-fox-16k-s16.wav");
        let other = dir.path().join("other.tsv");
        std::fs::write(&other, OTHER_TSV).unwrap();
        let embedded = dir.path().join("fox.html");
        let linked = dir.path().join("linked.html");
        let run = |args: &[&str]| {
            let out = lpvox(args);
            assert!(
                out.status.success(),
                "{args:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            out
        };
        let (i, o, e, l) = (
            input.to_str().unwrap(),
            other.to_str().unwrap(),
            embedded.to_str().unwrap(),
            linked.to_str().unwrap(),
        );
        run(&["preview", i, "-o", e, "--cues", o, "--robot"]);
        run(&["preview", i, "-o", l, "--link-audio"]);
        let json = run(&["lipsync", i, "-f", "json"]);
        let value: Value = serde_json::from_slice(&json.stdout).unwrap();
        let read = |v: &Value| -> Vec<Cue> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|c| {
                    (
                        c["start"].as_f64().unwrap(),
                        c["end"].as_f64().unwrap(),
                        c["value"].as_str().unwrap().to_string(),
                    )
                })
                .collect()
        };
        let cues = read(&value["mouthCues"]);
        let other = OTHER_TSV
            .lines()
            .map(|l| l.split_once('\t').unwrap())
            .map(|(t, s)| (t.parse::<f64>().unwrap(), s.to_string()))
            .collect::<Vec<_>>();
        let other = other
            .iter()
            .enumerate()
            .map(|(k, (t, s))| {
                (
                    *t,
                    other.get(k + 1).map_or(f64::INFINITY, |n| n.0),
                    s.clone(),
                )
            })
            .collect();
        Pages {
            _dir: dir,
            embedded,
            linked,
            cues,
            other,
        }
    })
}

/// The shape of the cue covering `t` (start ≤ t < end), rest outside every cue.
fn shape_at(cues: &[Cue], t: f64) -> &str {
    cues.iter()
        .rev()
        .find(|c| c.0 <= t)
        .filter(|c| t < c.1)
        .map_or("X", |c| c.2.as_str())
}

/// Whether `shape` is the cue at `t` as the page reports it: `data-time` has three decimals
/// (and lpvox's JSON six), so within half a millisecond of a boundary either side's shape is.
fn shows(cues: &[Cue], t: f64, shape: &str) -> bool {
    shape == shape_at(cues, t)
        || shape == shape_at(cues, t - 5e-4)
        || shape == shape_at(cues, t + 5e-4)
}

fn url(path: &Path, fragment: &str) -> String {
    format!("file://{}{fragment}", path.display())
}

/// One browser at a time (a page playing for a second should not share two cores with four
/// other browsers starting): the guard is held for the test's run.
fn open(test: &str) -> Option<(std::sync::MutexGuard<'static, ()>, Browser)> {
    static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let path = browser::find(test)?;
    let guard = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    Some((guard, Browser::launch(&path, 1280, 900)))
}

/// What the page's mouths show: (shape, time) of #mouth and of #mouth2.
fn shown(b: &mut Browser) -> Vec<(String, String)> {
    let v = b.eval(
        "['mouth', 'mouth2'].filter(id => document.getElementById(id)).map(id => { \
           const m = document.getElementById(id); return [m.dataset.shape, m.dataset.time]; })",
    );
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p[0].as_str().unwrap().to_string(),
                p[1].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn assert_clean(b: &mut Browser, what: &str) {
    let errors = b.errors();
    assert!(errors.is_empty(), "{what}: {errors:?}");
    let requests = b.requests();
    assert!(
        !requests.is_empty(),
        "{what}: the document itself is a request"
    );
    for r in &requests {
        let scheme = r.split(':').next().unwrap_or("");
        assert!(
            matches!(scheme, "file" | "data" | "blob" | "about"),
            "{what}: a network request: {r}"
        );
    }
}

#[test]
fn pages_load_with_no_console_error_and_no_network_request() {
    let Some((_one, mut b)) = open("pages_load_with_no_console_error_and_no_network_request")
    else {
        return;
    };
    let p = pages();
    for (page, files) in [(&p.embedded, 1), (&p.linked, 2)] {
        b.events.clear();
        b.navigate(&url(page, ""));
        // Let the audio and the image load, and the page draw.
        b.pump(Duration::from_millis(800));
        assert_clean(&mut b, &page.display().to_string());
        // The page and (linked) its audio beside it; nothing else.
        let requests = b.requests();
        let files_read = requests.iter().filter(|r| r.starts_with("file:")).count();
        assert_eq!(files_read, files, "{requests:?}");
        let ready = b.eval(
            "Array.from(document.querySelectorAll('audio')).map(a => [a.readyState, a.duration])",
        );
        for audio in ready.as_array().unwrap() {
            assert!(audio[0].as_u64().unwrap() >= 1, "{ready}");
            assert!((audio[1].as_f64().unwrap() - 4.29).abs() < 0.3, "{ready}");
        }
        let image = b.eval("(() => { const i = document.getElementById('spectrogram'); return [i.complete, i.naturalWidth, i.naturalHeight]; })()");
        assert_eq!(image[0], true);
        assert_eq!(image[1].as_u64(), Some(430));
        assert_eq!(image[2].as_u64(), Some(128));
    }
}

#[test]
fn the_time_in_the_address_shows_the_cue_covering_it_on_both_mouths() {
    let Some((_one, mut b)) =
        open("the_time_in_the_address_shows_the_cue_covering_it_on_both_mouths")
    else {
        return;
    };
    let p = pages();
    // Times inside cues, spread over the file, and 1.00 s itself.
    let mut times: Vec<f64> = vec![1.0];
    for c in p.cues.iter().step_by(3) {
        if c.1 - c.0 >= 0.1 {
            times.push(((c.0 + c.1) / 2.0 * 100.0).round() / 100.0);
        }
    }
    times.extend([0.2, 0.6, 1.5, 2.5]);
    assert!(times.len() >= 8, "{times:?}");
    let mut distinct = std::collections::BTreeSet::new();
    for (k, &t) in times.iter().enumerate() {
        let fragment = format!("#t={t:.2}");
        if k % 3 == 0 {
            // A fresh load with the time in the address (from another document: a new
            // fragment alone would only change the hash).
            b.navigate("about:blank");
            b.navigate(&url(&p.embedded, &fragment));
        } else {
            // The same page told a new time (hashchange).
            b.eval(&format!("location.hash = '{fragment}'"));
            b.pump(Duration::from_millis(60));
        }
        let seen = shown(&mut b);
        assert_eq!(seen.len(), 2);
        let want = format!("{t:.3}");
        assert_eq!(
            (seen[0].1.as_str(), seen[1].1.as_str()),
            (want.as_str(), want.as_str())
        );
        assert!(shows(&p.cues, t, &seen[0].0), "#mouth at {t}: {seen:?}");
        assert_eq!(seen[1].0, shape_at(&p.other, t), "#mouth2 at {t}");
        distinct.insert(seen[0].0.clone());
        // The visible drawing is the one named.
        let visible = b.eval(
            "Array.from(document.querySelectorAll('#mouth svg')).filter(s => getComputedStyle(s).display !== 'none').map(s => s.dataset.for)",
        );
        assert_eq!(visible, serde_json::json!([seen[0].0]), "at {t}");
    }
    assert!(distinct.len() >= 3, "{distinct:?}");
    // The hand-written cues at 1.00 s: D.
    b.navigate("about:blank");
    b.navigate(&url(&p.embedded, "#t=1.00"));
    assert_eq!(shown(&mut b)[1].0, "D");
    assert_clean(&mut b, "hash times");
}

#[test]
fn playing_for_a_second_moves_the_mouth_through_that_seconds_cues() {
    let Some((_one, mut b)) =
        open("playing_for_a_second_moves_the_mouth_through_that_seconds_cues")
    else {
        return;
    };
    let p = pages();
    b.navigate(&url(&p.embedded, "#t=0.50"));
    b.pump(Duration::from_millis(300));
    // Log every change the page makes to #mouth while the real audio plays.
    b.eval(
        "window.seen = []; new MutationObserver(() => { const m = document.getElementById('mouth'); \
         window.seen.push([parseFloat(m.dataset.time), m.dataset.shape]); }) \
         .observe(document.getElementById('mouth'), {attributes: true}); \
         document.getElementById('play').click(); true",
    );
    b.pump(Duration::from_millis(1300));
    b.eval("document.getElementById('play').click()");
    let log = b.eval("window.seen");
    let log: Vec<(f64, String)> = log
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (e[0].as_f64().unwrap(), e[1].as_str().unwrap().to_string()))
        .collect();
    let audio_time = b
        .eval("document.getElementById('audio0').currentTime")
        .as_f64()
        .unwrap();
    assert!(
        log.len() > 20,
        "{} updates (audio at {audio_time} s)",
        log.len()
    );
    let (first, last) = (log[0].0, log[log.len() - 1].0);
    assert!(
        first >= 0.49 && last - first >= 0.8,
        "played {first}..{last} s: the audio's clock did not run (audio at {audio_time} s)"
    );
    for pair in log.windows(2) {
        assert!(pair[1].0 >= pair[0].0, "time went back: {pair:?}");
    }
    // Every frame shows the cue at its time.
    for (t, shape) in &log {
        assert!(
            shows(&p.cues, *t, shape),
            "at {t} s: {shape}, not {}",
            shape_at(&p.cues, *t)
        );
    }
    // Every cue that second holds (each lasts two animation frames or more) was shown, in order.
    let shown_in_order: Vec<&str> =
        log.iter()
            .map(|e| e.1.as_str())
            .fold(Vec::new(), |mut v, s| {
                if v.last() != Some(&s) {
                    v.push(s);
                }
                v
            });
    let held: Vec<&str> = p
        .cues
        .iter()
        .filter(|c| c.1 > first && c.0 < last)
        .map(|c| c.2.as_str())
        .collect();
    assert_eq!(shown_in_order, held, "between {first} and {last} s");
    assert!(held.len() >= 3, "{held:?}");
    assert_clean(&mut b, "playing");
}

#[test]
fn keys_step_frames_and_play_and_the_robot_track_plays_in_its_place() {
    let Some((_one, mut b)) =
        open("keys_step_frames_and_play_and_the_robot_track_plays_in_its_place")
    else {
        return;
    };
    let p = pages();
    b.navigate(&url(&p.embedded, "#t=1.00"));
    // Arrows: one animation frame (1/30 s) each way, on the frame grid.
    b.press("ArrowRight", "ArrowRight", 39);
    b.press("ArrowRight", "ArrowRight", 39);
    let t = 32.0 / 30.0;
    let seen = shown(&mut b);
    assert_eq!(seen[0].1, format!("{t:.3}"));
    assert!(shows(&p.cues, t, &seen[0].0), "{seen:?}");
    b.press("ArrowLeft", "ArrowLeft", 37);
    let t = 31.0 / 30.0;
    assert_eq!(shown(&mut b)[0].1, format!("{t:.3}"));
    // Space plays and pauses the audio.
    b.press(" ", "Space", 32);
    b.pump(Duration::from_millis(400));
    assert_eq!(b.eval("document.getElementById('audio0').paused"), false);
    b.press(" ", "Space", 32);
    assert_eq!(b.eval("document.getElementById('audio0').paused"), true);
    let paused_at: f64 = shown(&mut b)[0].1.parse().unwrap();
    assert!(paused_at > t + 0.1, "played from {t} to {paused_at}");
    // The robot track: switching keeps the time and plays the robot voice instead.
    b.eval("document.querySelector('input[name=track][value=\"1\"]').click()");
    b.press(" ", "Space", 32);
    b.pump(Duration::from_millis(400));
    let state = b.eval("[document.getElementById('audio0').paused, document.getElementById('audio1').paused, document.getElementById('audio1').currentTime]");
    assert_eq!(state[0], true, "{state}");
    assert_eq!(state[1], false, "{state}");
    assert!(state[2].as_f64().unwrap() > paused_at, "{state}");
    b.press(" ", "Space", 32);
    // Scrubbing moves the mouth too.
    b.eval("(() => { const s = document.getElementById('scrub'); s.value = '2.5'; s.dispatchEvent(new Event('input')); })()");
    let seen = shown(&mut b);
    assert_eq!(seen[0].1, "2.500");
    assert!(shows(&p.cues, 2.5, &seen[0].0), "{seen:?}");
    assert_clean(&mut b, "keys");
}

#[test]
fn a_screenshot_shows_the_page_and_its_mouth() {
    let Some((_one, mut b)) = open("a_screenshot_shows_the_page_and_its_mouth") else {
        return;
    };
    let p = pages();
    b.navigate(&url(&p.embedded, "#t=1.00"));
    b.pump(Duration::from_millis(500));
    let png = b.screenshot();
    let decoder = png::Decoder::new(std::io::Cursor::new(&png[..]));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let (w, h) = (info.width as usize, info.height as usize);
    assert_eq!((w, h), (1280, 900));
    let at = |x: usize, y: usize| -> [u8; 3] {
        let i = (y * w + x) * channels;
        [buf[i], buf[i + 1], buf[i + 2]]
    };
    let mut colours = std::collections::HashSet::new();
    let mut plain = 0;
    for y in (0..h).step_by(2) {
        for x in (0..w).step_by(2) {
            let c = at(x, y);
            plain += usize::from(c == [255, 255, 255] || c == [250, 250, 250]);
            colours.insert(c);
        }
    }
    let sampled = (w / 2) * (h / 2);
    assert!(colours.len() > 300, "{} colours", colours.len());
    assert!(plain < sampled * 3 / 4, "{plain} of {sampled} plain");
    // The mouth's box holds the drawing: lip red and skin.
    let r = b.eval("(() => { const r = document.getElementById('mouth').getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; })()");
    let r: Vec<usize> = r
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() as usize)
        .collect();
    let (mut lip, mut skin) = (0, 0);
    for y in r[1]..r[1] + r[3] {
        for x in r[0]..r[0] + r[2] {
            let [cr, cg, cb] = at(x, y);
            lip += usize::from(
                cr.abs_diff(0xb5) < 12 && cg.abs_diff(0x47) < 12 && cb.abs_diff(0x4b) < 12,
            );
            skin += usize::from(
                cr.abs_diff(0xf2) < 6 && cg.abs_diff(0xc7) < 6 && cb.abs_diff(0xa5) < 6,
            );
        }
    }
    let area = r[2] * r[3];
    assert!(
        lip > area / 50 && skin > area / 3,
        "lip {lip}, skin {skin} of {area}"
    );
    assert_clean(&mut b, "screenshot");
}
