//! The Rhubarb-compatible writers against golden files from a real Rhubarb Lip Sync 1.14 run
//! (`../shared/formats/rhubarb/`, or `$LPVOX_SHARED_DIR/formats/rhubarb`): the golden cues are
//! fed through lpvox's writers and the bytes compared.

#[path = "support/shared.rs"]
mod shared;

use lpvox::lipsync::export::moho::{Names, switch_file};
use lpvox::lipsync::export::rhubarb::{json, parse_tsv, tsv, xml};
use lpvox::lipsync::{Segment, Shape, ShapeSet};

/// The golden file `name`, or `None` (after a printed line) when the files are absent.
fn golden(test: &str, name: &str) -> Option<String> {
    let dir = shared::rhubarb_dir(test)?;
    Some(std::fs::read_to_string(dir.join(name)).unwrap())
}

const SOUND_FILE: &str = "/home/user/clips/speech16k.wav";

/// A golden file of a test that has found them present.
fn golden_text(test: &str, name: &str) -> String {
    golden(test, name).expect("the golden files were found")
}

fn golden_cues(test: &str) -> Option<(Vec<Segment<Shape>>, f64)> {
    Some(parse_tsv(&golden(test, "speech16k.tsv")?).expect("golden TSV parses"))
}

#[test]
fn tsv_matches_rhubarb_byte_for_byte() {
    let Some((cues, duration)) = golden_cues("tsv_matches_rhubarb_byte_for_byte") else {
        return;
    };
    assert_eq!(cues.len(), 54);
    assert_eq!(duration, 9.64);
    assert_eq!(
        tsv(&cues, duration, ShapeSet::default()),
        golden_text("tsv_matches_rhubarb_byte_for_byte", "speech16k.tsv")
    );
}

#[test]
fn json_matches_rhubarb_byte_for_byte() {
    let Some((cues, duration)) = golden_cues("json_matches_rhubarb_byte_for_byte") else {
        return;
    };
    assert_eq!(
        json(&cues, duration, SOUND_FILE, ShapeSet::default()),
        golden_text("json_matches_rhubarb_byte_for_byte", "speech16k.json")
    );
}

#[test]
fn xml_matches_rhubarb_byte_for_byte() {
    let Some((cues, duration)) = golden_cues("xml_matches_rhubarb_byte_for_byte") else {
        return;
    };
    assert_eq!(
        xml(&cues, duration, SOUND_FILE, ShapeSet::default()),
        golden_text("xml_matches_rhubarb_byte_for_byte", "speech16k.xml")
    );
}

#[test]
fn moho_switch_files_match_rhubarb_at_24_and_30_fps() {
    let Some((cues, duration)) = golden_cues("moho_switch_files_match_rhubarb_at_24_and_30_fps")
    else {
        return;
    };
    assert_eq!(
        switch_file(&cues, duration, 24.0, Names::Letters, ShapeSet::default()),
        golden_text(
            "moho_switch_files_match_rhubarb_at_24_and_30_fps",
            "speech16k.dat"
        )
    );
    assert_eq!(
        switch_file(
            &cues,
            duration,
            30.0,
            Names::PrestonBlair,
            ShapeSet::default()
        ),
        golden_text(
            "moho_switch_files_match_rhubarb_at_24_and_30_fps",
            "speech16k.pb30.dat"
        )
    );
}

#[test]
fn basic_shapes_file_round_trips_and_closes_with_a() {
    let Some(text) = golden(
        "basic_shapes_file_round_trips_and_closes_with_a",
        "speech16k.basic.tsv",
    ) else {
        return;
    };
    let (cues, duration) = parse_tsv(&text).unwrap();
    assert!(cues.iter().all(|c| !c.value.is_extended()));
    assert_eq!(tsv(&cues, duration, ShapeSet::BASIC), text);
    assert!(text.ends_with("9.64\tA\n"));
}

#[test]
fn empty_cue_lists_get_rhubarbs_dummy_rest_cue() {
    let j = json(&[], 0.0, "a.wav", ShapeSet::default());
    assert!(
        j.contains("{ \"start\": 0.00, \"end\": 0.00, \"value\": \"X\" }\n"),
        "{j}"
    );
    let d = switch_file(&[], 1.0, 24.0, Names::Letters, ShapeSet::BASIC);
    assert_eq!(d, "MohoSwitch1\n1 A\n25 A\n");
    let x = xml(&[], 0.0, "a&b.wav", ShapeSet::default());
    assert!(x.contains("<soundFile>a&amp;b.wav</soundFile>"), "{x}");
}
