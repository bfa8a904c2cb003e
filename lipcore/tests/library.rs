//! The viseme library: loading and validation, the published (HUST) library read back value for
//! value, and our own library — its phonetic content and that it is exactly what its authoring
//! source produces.

use std::path::{Path, PathBuf};

use lipcore::blendshape::{Channel, Pose};
use lipcore::library::{LibraryOptions, LibraryWarningKind, VisemeLibrary};
use lipcore::viseme::VisemeId::{self, *};
use lipcore_testkit::authoring;
use lipcore_testkit::material;

fn visemes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../visemes")
}

/// Our library's CSVs as `(name, text)`, optionally edited.
fn our_files() -> Vec<(String, String)> {
    VisemeId::ALL
        .iter()
        .map(|id| {
            let path = visemes_dir().join(id.file_name());
            (
                format!("lib/{}", id.file_name()),
                std::fs::read_to_string(path).unwrap(),
            )
        })
        .collect()
}

fn load(files: &[(String, String)]) -> Result<VisemeLibrary, String> {
    let named: Vec<(&str, &[u8])> = files
        .iter()
        .map(|(n, t)| (n.as_str(), t.as_bytes()))
        .collect();
    VisemeLibrary::load("lib", &named, &LibraryOptions::default()).map_err(|e| e.to_string())
}

/// Loading `files` fails with a message containing every one of `expected`.
fn check_error(files: &[(String, String)], expected: &[&str]) {
    match load(files) {
        Ok(_) => panic!("expected an error containing {expected:?}"),
        Err(message) => {
            for e in expected {
                assert!(message.contains(e), "{message:?} lacks {e:?}");
            }
        }
    }
}

fn replace_line(text: &str, line: usize, edit: impl Fn(&str) -> String) -> String {
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            if i + 1 == line {
                edit(l)
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn committed_csvs_are_what_the_authoring_source_produces() {
    let source = std::fs::read_to_string(visemes_dir().join("authoring.toml")).unwrap();
    let spec: authoring::Spec = toml::from_str(&source).unwrap();
    for v in &spec.viseme {
        assert!(!v.phonetics.trim().is_empty(), "{} lacks phonetics", v.id);
    }
    let files = authoring::author(&spec).unwrap();
    assert_eq!(files.len(), 14);
    for (id, text) in files {
        let committed = std::fs::read_to_string(visemes_dir().join(id.file_name())).unwrap();
        assert!(
            committed == text,
            "visemes/{} differs from what visemes/authoring.toml produces: run `cargo run -p \
             lipcore --example author_visemes` and commit the result",
            id.file_name()
        );
    }
}

#[test]
fn the_embedded_library_is_ours_and_clean() {
    let lib = VisemeLibrary::embedded().unwrap();
    assert!(lib.warnings().is_empty(), "{:?}", lib.warnings());
    assert_eq!(load(&our_files()).unwrap().visemes(), lib.visemes());
    let rest = lib.rest();
    let mut expected = Pose::ZERO;
    expected.set(Channel::JawOpen, 0.03);
    expected.set(Channel::MouthClose, 0.02);
    expected.set(Channel::MouthPressLeft, 0.02);
    expected.set(Channel::MouthPressRight, 0.02);
    assert_eq!(rest, expected);
    for v in lib.visemes() {
        assert_eq!(v.len(), 60, "{}", v.id());
        // A full cycle: from rest, back to rest, peaking in between.
        assert_eq!(v.frames().first(), Some(&rest), "{} starts at rest", v.id());
        assert_eq!(v.frames().last(), Some(&rest), "{} ends at rest", v.id());
        assert!(
            (0.15..0.7).contains(&v.peak_tau()),
            "{} peaks at τ {}",
            v.id(),
            v.peak_tau()
        );
    }
}

/// The largest value `channel` reaches in viseme `id` exceeds its largest value in every other
/// viseme.
fn check_strongest(lib: &VisemeLibrary, id: VisemeId, channel: Channel) {
    let own = lib.viseme(id).max(channel);
    for other in VisemeId::ALL.into_iter().filter(|o| *o != id) {
        let theirs = lib.viseme(other).max(channel);
        assert!(
            own > theirs,
            "{id}'s {channel} peak {own} is not above {other}'s {theirs}"
        );
    }
}

#[test]
fn each_of_our_visemes_has_its_phonetic_content() {
    let lib = VisemeLibrary::embedded().unwrap();
    use Channel::*;
    check_strongest(&lib, V1Bpm, MouthClose);
    check_strongest(&lib, V1Bpm, MouthPressLeft);
    check_strongest(&lib, V2F, MouthRollLower);
    check_strongest(&lib, V7Zh, MouthShrugUpper);
    check_strongest(&lib, V8A, JawOpen);
    check_strongest(&lib, V11I, MouthStretchLeft);
    check_strongest(&lib, V11I, MouthSmileRight);
    check_strongest(&lib, V12U, MouthPucker);
    check_strongest(&lib, V13V, MouthFunnel);
    let jaw = |id: VisemeId| lib.viseme(id).max(JawOpen);
    // Bilabials and labiodentals keep the jaw nearly closed; teeth near-closed for the
    // sibilants and palatals and for i.
    for id in [V1Bpm, V2F, V5Jqx, V6Zcs, V11I] {
        assert!(jaw(id) < 0.1, "{id} jaw {}", jaw(id));
    }
    assert!(jaw(V3D) < jaw(V4Gkh) && jaw(V4Gkh) < jaw(V8A));
    assert!((0.25..0.45).contains(&jaw(V9O)), "V9 jaw {}", jaw(V9O));
    assert!(lib.viseme(V9O).max(MouthFunnel) > 0.3 && lib.viseme(V9O).max(MouthPucker) > 0.3);
    assert!(lib.viseme(V2F).max(MouthLowerDownLeft) < 0.1);
    for id in [V5Jqx, V6Zcs] {
        assert!(lib.viseme(id).max(MouthStretchLeft) > 0.25, "{id} spreads");
    }
    assert!(lib.viseme(V5Jqx).max(MouthSmileLeft) > lib.viseme(V6Zcs).max(MouthSmileLeft));
    assert!(lib.viseme(V6Zcs).max(MouthStretchLeft) > lib.viseme(V5Jqx).max(MouthStretchLeft));
    // V13 (ü) keeps some spread tension; V12 (u) none.
    assert!(lib.viseme(V13V).max(MouthStretchLeft) > lib.viseme(V12U).max(MouthStretchLeft));
    // V14, a diphthong: the jaw peaks early, the spread later, as the jaw closes.
    let peak_frame = |id: VisemeId, c: Channel| {
        let v = lib.viseme(id);
        let m = v.max(c);
        v.frames().iter().position(|p| p.get(c) == m).unwrap()
    };
    assert!(peak_frame(V14Ai, JawOpen) + 10 < peak_frame(V14Ai, MouthStretchLeft));
    let v14 = lib.viseme(V14Ai);
    let at_spread = v14.frames()[peak_frame(V14Ai, MouthStretchLeft)].get(JawOpen);
    assert!(
        at_spread < 0.5 * v14.max(JawOpen),
        "jaw closes toward the spread"
    );
}

/// When a channel leaves rest, peaks and returns, in frames.
fn onset_peak_release(frames: &[Pose], channel: Channel) -> (usize, usize, usize) {
    let values: Vec<f64> = frames.iter().map(|p| p.get(channel)).collect();
    let rest = values[0];
    let moved = |v: &f64| (v - rest).abs() > 1e-3;
    let onset = values.iter().position(moved).unwrap();
    let release = values.len() - 1 - values.iter().rev().position(moved).unwrap();
    let peak = values
        .iter()
        .enumerate()
        .max_by(|a, b| (a.1 - rest).abs().total_cmp(&(b.1 - rest).abs()))
        .unwrap()
        .0;
    (onset, peak, release)
}

#[test]
fn our_cycles_release_slower_than_they_open_and_lips_lead_the_jaw() {
    let lib = VisemeLibrary::embedded().unwrap();
    for v in lib.visemes() {
        let main = Channel::ALL
            .into_iter()
            .max_by(|a, b| v.range(*a).total_cmp(&v.range(*b)))
            .unwrap();
        let (onset, peak, release) = onset_peak_release(v.frames(), main);
        assert!(
            release - peak > peak - onset,
            "{}: {main} opens over {} frames, releases over {}",
            v.id(),
            peak - onset,
            release - peak
        );
        // Left and right nearly, not exactly, symmetric.
        let (l, r) = (
            v.max(Channel::MouthStretchLeft),
            v.max(Channel::MouthStretchRight),
        );
        assert!(
            r <= l && (l == 0.0 || r / l > 0.9),
            "{}: {l} vs {r}",
            v.id()
        );
    }
    let v8 = lib.viseme(V8A);
    let (jaw_onset, ..) = onset_peak_release(v8.frames(), Channel::JawOpen);
    let (lip_onset, ..) = onset_peak_release(v8.frames(), Channel::MouthLowerDownLeft);
    assert!(lip_onset < jaw_onset, "lips lead the jaw");
}

#[test]
fn the_published_library_reads_back_value_for_value() {
    let Some(shared) = material::shared_dir("the_published_library_reads_back_value_for_value")
    else {
        return;
    };
    let dir = shared.join("reference/visemes-hust");
    let files = material::read_dir(&dir);
    let named: Vec<(&str, &[u8])> = files
        .iter()
        .map(|(n, b)| (n.as_str(), b.as_slice()))
        .collect();
    let lib = VisemeLibrary::load(
        &dir.display().to_string(),
        &named,
        &LibraryOptions::default(),
    )
    .unwrap();
    // The one known defect is reported, and nothing else.
    let kinds: Vec<_> = lib.warnings().iter().map(|w| (w.viseme, w.kind)).collect();
    assert_eq!(kinds, [(Some(V2F), LibraryWarningKind::NoLipMotion)]);
    assert!(lib.warnings()[0].message.contains("V2_F.csv"));
    assert!(lib.warnings()[0].message.contains("no lip motion"));
    // Every lip value, parsed independently of lipcore.
    let mut checked = 0usize;
    for id in VisemeId::ALL {
        let text = std::fs::read_to_string(dir.join(id.file_name())).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let rows: Vec<Vec<&str>> = lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| l.split(',').collect())
            .collect();
        let v = lib.viseme(id);
        assert_eq!(v.len(), rows.len(), "{id}");
        for (frame, row) in v.frames().iter().zip(&rows) {
            for channel in Channel::ALL {
                let col = header
                    .iter()
                    .position(|h| *h == channel.live_link_name())
                    .unwrap();
                let expected: f64 = row[col].parse().unwrap();
                assert_eq!(
                    frame.get(channel).to_bits(),
                    expected.to_bits(),
                    "{id} {channel}"
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 14 * 60 * 27);
    // The rest pose is a plausible relaxed face (the median of first frames): jaw nearly shut.
    assert!(lib.rest().get(Channel::JawOpen) < 0.1);
    assert!(lib.viseme(V8A).peak().get(Channel::JawOpen) > 0.8);
}

#[test]
fn a_missing_viseme_is_an_error_naming_it_and_the_library() {
    let mut files = our_files();
    files.retain(|(n, _)| !n.ends_with("V5_JQX.csv") && !n.ends_with("V9_O.csv"));
    check_error(&files, &["lib: missing V5_JQX.csv, V9_O.csv", "all 14"]);
    check_error(&[], &["missing V1_BPM.csv"]);
}

#[test]
fn other_files_are_ignored_csvs_with_a_warning() {
    let mut files = our_files();
    files.push(("lib/README.md".into(), "# not a viseme".into()));
    files.push(("lib/v1_bpm.csv".into(), "junk".into()));
    files.push(("lib/V15_X.csv".into(), "junk".into()));
    let lib = load(&files).unwrap();
    let ignored: Vec<&str> = lib
        .warnings()
        .iter()
        .filter(|w| w.kind == LibraryWarningKind::IgnoredFile)
        .map(|w| w.source_name.as_str())
        .collect();
    assert_eq!(ignored, ["lib/v1_bpm.csv", "lib/V15_X.csv"]);
    let mut files = our_files();
    files.push(("other/V1_BPM.csv".into(), files[0].1.clone()));
    check_error(&files, &["V1_BPM.csv is given twice"]);
}

#[test]
fn bad_files_are_errors_naming_file_line_and_column() {
    let edit = |id: VisemeId, text: String| {
        let mut files = our_files();
        let entry = files
            .iter_mut()
            .find(|(n, _)| n.ends_with(&id.file_name()))
            .unwrap();
        entry.1 = text;
        files
    };
    let v8 = |files: &[(String, String)]| {
        files
            .iter()
            .find(|(n, _)| n.ends_with("V8_A.csv"))
            .unwrap()
            .1
            .clone()
    };
    let base = our_files();
    let text = v8(&base);
    // JawOpen is the 18th value column, field 20 of a row (after Timecode, BlendshapeCount).
    let set_jaw = |line: &str, value: &str| {
        let mut fields: Vec<&str> = line.split(',').collect();
        fields[19] = value;
        fields.join(",")
    };
    check_error(
        &edit(V8A, replace_line(&text, 5, |l| set_jaw(l, "NaN"))),
        &["lib/V8_A.csv", "line 5, column JawOpen", "not finite"],
    );
    check_error(
        &edit(V8A, replace_line(&text, 7, |l| set_jaw(l, "inf"))),
        &["lib/V8_A.csv", "line 7, column JawOpen"],
    );
    check_error(
        &edit(V8A, replace_line(&text, 9, |l| set_jaw(l, "1.5"))),
        &["lib/V8_A.csv", "line 9, column JawOpen: value 1.5"],
    );
    check_error(
        &edit(
            V8A,
            replace_line(&text, 4, |l| l.replacen("00:00:00:02", "00:00:00:00", 1)),
        ),
        &["lib/V8_A.csv", "line 4", "goes backwards"],
    );
    let two_lines: String = text.lines().take(2).collect::<Vec<_>>().join("\n");
    check_error(&edit(V8A, two_lines), &["lib/V8_A.csv", "1 data row(s)"]);
    let mut files = our_files();
    files[3].1 = String::new();
    check_error(&files, &["lib/V4_GKH.csv", "empty"]);
    let named: Vec<(String, Vec<u8>)> = our_files()
        .into_iter()
        .map(|(n, t)| {
            let bytes = if n.ends_with("V3_D.csv") {
                vec![b'T', 0xff, 0xfe]
            } else {
                t.into_bytes()
            };
            (n, bytes)
        })
        .collect();
    let refs: Vec<(&str, &[u8])> = named
        .iter()
        .map(|(n, b)| (n.as_str(), b.as_slice()))
        .collect();
    let e = VisemeLibrary::load("lib", &refs, &LibraryOptions::default()).unwrap_err();
    assert!(e.to_string().contains("lib/V3_D.csv: not UTF-8"), "{e}");
}

#[test]
fn slight_overshoot_is_clamped_with_a_warning() {
    let mut files = our_files();
    let text = files[7].1.clone();
    files[7].1 = replace_line(&text, 30, |l| {
        let mut fields: Vec<&str> = l.split(',').collect();
        fields[19] = "1.02";
        fields.join(",")
    });
    let lib = load(&files).unwrap();
    assert_eq!(lib.viseme(V8A).frames()[28].get(Channel::JawOpen), 1.0);
    let w = &lib.warnings()[0];
    assert_eq!(w.kind, LibraryWarningKind::Parse);
    assert!(w.message.contains("lib/V8_A.csv") && w.message.contains("JawOpen"));
}

#[test]
fn a_viseme_without_lip_motion_is_flagged_and_left_out_of_the_rest_pose() {
    // From frames: V2 still (like the published V2_F), the others a jaw cycle from 0.05.
    let cycle = |peak: f64| -> Vec<Pose> {
        (0..20)
            .map(|i| {
                let mut p = Pose::ZERO;
                let x = (std::f64::consts::PI * i as f64 / 19.0).sin();
                p.set(Channel::JawOpen, 0.05 + peak * x);
                p
            })
            .collect()
    };
    let frames: [Vec<Pose>; 14] = std::array::from_fn(|i| {
        if i == V2F.index() {
            vec![Pose::ZERO; 20]
        } else {
            cycle(0.1 + 0.05 * i as f64)
        }
    });
    let lib = VisemeLibrary::from_frames("mem", frames, &LibraryOptions::default()).unwrap();
    assert_eq!(lib.warnings().len(), 1);
    assert_eq!(lib.warnings()[0].viseme, Some(V2F));
    assert!(lib.warnings()[0].message.starts_with("mem/V2_F:"));
    assert!((lib.rest().get(Channel::JawOpen) - 0.05).abs() < 1e-12);
    assert_eq!(
        lib.viseme(V8A).peak_index(),
        9,
        "first of the two middle frames"
    );

    // Just above the threshold is motion; just below is not.
    let nudge = |delta: f64| {
        let frames: [Vec<Pose>; 14] = std::array::from_fn(|i| {
            let mut f = cycle(0.2);
            if i == V2F.index() {
                f = vec![Pose::ZERO; 20];
                f[3].set(Channel::MouthFunnel, delta);
            }
            f
        });
        VisemeLibrary::from_frames("mem", frames, &LibraryOptions::default())
            .unwrap()
            .warnings()
            .len()
    };
    assert_eq!(nudge(0.011), 0);
    assert_eq!(nudge(0.009), 1);

    let mut bad: [Vec<Pose>; 14] = std::array::from_fn(|_| cycle(0.2));
    bad[4][7].set(Channel::MouthPucker, f64::NAN);
    let e = VisemeLibrary::from_frames("mem", bad, &LibraryOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("mem/V5_JQX: frame 7, channel mouthPucker"),
        "{e}"
    );
    let mut short: [Vec<Pose>; 14] = std::array::from_fn(|_| cycle(0.2));
    short[13].truncate(1);
    let e = VisemeLibrary::from_frames("mem", short, &LibraryOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("mem/V14_AI: a viseme needs at least 2 frames"),
        "{e}"
    );
}

#[test]
fn irregular_timecodes_are_resampled_uniformly() {
    // Drop line 12 (frame 10) of V8: the gap is interpolated, the cycle keeps 60 frames.
    let mut files = our_files();
    let text = files[7].1.clone();
    files[7].1 = text
        .lines()
        .enumerate()
        .filter(|(i, _)| *i != 11)
        .map(|(_, l)| l)
        .collect::<Vec<_>>()
        .join("\n");
    let lib = load(&files).unwrap();
    let ours = VisemeLibrary::embedded().unwrap();
    let (a, b) = (lib.viseme(V8A), ours.viseme(V8A));
    assert_eq!(a.len(), 60);
    assert_eq!(a.frames()[9], b.frames()[9]);
    let mid = b.frames()[9].lerp(&b.frames()[11], 0.5);
    for c in Channel::ALL {
        assert!((a.frames()[10].get(c) - mid.get(c)).abs() < 1e-9);
    }
    // All rows at one timecode: no duration.
    let mut files = our_files();
    let same: String = files[0]
        .1
        .lines()
        .take(3)
        .map(|l| l.replacen("00:00:00:01", "00:00:00:00", 1))
        .collect::<Vec<_>>()
        .join("\n");
    files[0].1 = same;
    check_error(&files, &["lib/V1_BPM.csv", "same timecode"]);
}
