//! Real speech on the default model (text → timing → method D → retargeting → twin, as the
//! application chains them; `common::speech`): ordinary sentences stay within every limit,
//! fast speech saturates the jaw. The full table over every scenario clip is
//! `cargo run -p sim --example speech_check`.

mod common;

use sim_testkit::speech;

fn digest(id: &str) -> Option<speech::Digest> {
    let Some(dir) = speech::audio_dir() else {
        println!("skipping {id}: scenarios/audio/index.tsv not found");
        return None;
    };
    let clip = speech::clip(&dir, id).unwrap();
    let trajectory = speech::generate_clip(&dir, &clip).unwrap();
    let (_, d) = speech::run(&common::head14(), &trajectory).unwrap();
    println!("{id}: {d:?}");
    Some(d)
}

#[test]
fn ordinary_sentences_stay_within_every_limit_and_follow_the_generated_mouth() {
    // S3 爸爸买白菜 (4.8 syl/s, repeated bilabial closures and open vowels) and S1 一个大西瓜.
    for id in ["s3", "s1"] {
        let Some(d) = digest(id) else { return };
        let violations = speech::normal_speech_violations(&d);
        assert!(violations.is_empty(), "{id}: {violations:?}");
        assert!(
            d.pcc_jaw.unwrap() >= 0.95,
            "{id}: jawOpen PCC {:?}",
            d.pcc_jaw
        );
        assert!(d.pcc_active.unwrap() >= 0.9, "{id}: PCC {:?}", d.pcc_active);
        // A conversational jaw: opens a tenth to a quarter of a radian.
        assert!(
            (0.1..0.25).contains(&d.jaw_range_rad.1),
            "{id}: {:?}",
            d.jaw_range_rad
        );
    }
}

#[test]
fn fast_speech_saturates_the_jaw() {
    // 8.3 syl/s: open–close strokes of ≈ 0.08 rad in ≈ 80 ms need more acceleration than the
    // current-limited jaw servo has.
    let Some(d) = digest("fast") else { return };
    assert!(
        d.jaw_torque.max(d.jaw_speed) >= 0.03,
        "jaw torque {:.2} %, speed {:.2} %",
        d.jaw_torque * 100.0,
        d.jaw_speed * 100.0
    );
}
