//! Bit-identity of the audio front end (issue 15's speed work on `timing::segment`): the
//! features (`timing::segment::analyze`) and the timed syllables (`timing::time` from audio)
//! of every committed clip, and of degraded copies of some, hashed bit for bit and compared
//! with digests computed by the code before that work.
//!
//! A change to the front end that is meant to be a pure speed-up must leave every digest as it
//! is; a change that is meant to alter results updates [`GOLDEN`] (print the new table with
//! `LIPBENCH_PRINT_DIGESTS=1 cargo test -p lipcore --test front_end_bits -- --nocapture`) and
//! says so in its commit.
//!
//! **The material**: every clip of `tests/data/speech` (espeak-ng, 8–48 kHz, pcm16/24, float,
//! stereo, noisy) and `scenarios/audio` (22.05 kHz, the 47 s passage among them), decoded with
//! `audio::decode_wav`; and of a few of them (one per sample rate family) four copies made
//! here, deterministically: with digital silence around and inside the speech (the filters'
//! state decays to nothing and is flushed), with seeded white noise, 60 dB quieter, and with a
//! DC offset and 50 Hz hum. When `../shared` is present (`LIPBENCH_SHARED`), the features of
//! the `chao1922` recordings (1922 phonograph, human speech) too.
//!
//! **What is hashed** (FNV-1a over 64-bit words, `f64::to_bits` of every value, lengths
//! included): every field of `Features`; of `time`'s result, every syllable's start, end,
//! confidence and viseme slots, every pause, the duration and every diagnostic's position and
//! message (or the error's message, when timing fails).

use lipcore::audio::{Audio, decode_wav};
use lipcore::timing::segment::{Features, analyze};
use lipcore::timing::{SegmentationConfig, SourceAudio, TimingConfig, TimingSource, time};
use lipcore_testkit::material;

/// `(clip, features digest, timing digest)`, computed by the code at `d26f182` (main before
/// the front-end speed work of branch h18); the timing digests recomputed on branch h20,
/// whose duration prior lengthens a syllable before a pause (a deliberate change of the
/// timing; the features are as they were), and again on branch h22, whose utterance edges
/// reach over a weak first or last syllable past the strong frames (`dev11` and `fast`
/// changed; the features are as they were), and again on `main` after the local speech
/// level near a clip's start and end came from a full window (every features digest changed
/// with `peak_db`; of the timings only `dev26`'s), and again when `Features::steady_noise`
/// joined the features (every features digest; `dev26`'s timing back to what it was), and
/// when a comma read at a gap shorter than a pause began to cost (`dev34` and `fast`), and
/// when the high band's noise power was subtracted under steady noise (the features of every
/// clip with steady noise; the timings of `dev06+noise`, `dev24` and `dev34`), and when the
/// speech map began to read the low band's SNR where steady noise lies within 30 dB of the
/// speech (`Features::level_db`, formerly `total_db`: the features and timings of the noisy
/// and humming copies of `dev06`, `dev09`, `dev14` and `dev32`, of `dev29+hum`, `dev26` and
/// `dev34`), and when a pause inside a word began to cost more
/// (`SegmentationConfig::within_word_pause_cost`: the timing of `dev06+silence`), with
/// `LIPBENCH_PRINT_DIGESTS=1 cargo test -p lipcore --test front_end_bits -- --nocapture`.
/// A timing digest of 0 means the clip is not timed (the `chao1922` recordings: features only).
const GOLDEN: &[(&str, u64, u64)] = &[
    ("dev01", 0x883382e0c77b38af, 0x400535409f561508),
    ("dev01+silence", 0xaa155d40e8d9434a, 0x238f479a9ced2b26),
    ("dev01+noise", 0xcaed3884a82977e0, 0x1f011c132eb3c808),
    ("dev01+quiet", 0xebc4f290d9f6066a, 0x1f011c132eb3c808),
    ("dev01+hum", 0x52a454658851e650, 0x1f011c132eb3c808),
    ("dev02", 0x19be0d9e85e1c7f3, 0x0887723cd25bb3ce),
    ("dev03", 0x3738e5a58974be66, 0x75dfdb5382d09320),
    ("dev04", 0xb5644242ed59c883, 0xa1f590ec74094c37),
    ("dev05", 0x3f5616d5213f251a, 0x49f6f6bfef1fc0e2),
    ("dev06", 0x7332c3c1223b0d18, 0x3bcbec2a30ba6743),
    ("dev06+silence", 0x2cd8e4191ef1cc81, 0xce5c050f27f8e8b3),
    ("dev06+noise", 0xd3a36670ca39f8ca, 0x6094f6a1d4e99073),
    ("dev06+quiet", 0x3da22687080c37b2, 0x3c22f05a90318e90),
    ("dev06+hum", 0x736bba5898612566, 0xda83fbdb7970a6d4),
    ("dev07", 0xae92a7a0533fe9f8, 0x11f9e03ceff6fd7f),
    ("dev08", 0x2b27ca609b520007, 0x1abb97fb72a97df9),
    ("dev09", 0xf3645316ec3b80fd, 0xb24526dca29cbb2e),
    ("dev09+silence", 0xf4e7af5fc8675a2e, 0xb5b6fe548efe6ce7),
    ("dev09+noise", 0x881de0e777cbbd26, 0x28b6482af5f9ce0c),
    ("dev09+quiet", 0xeafcc5fc90d225eb, 0xbf9fbbbf42eedfd2),
    ("dev09+hum", 0xd87947c4f3719894, 0x6a68d64a2d5ca520),
    ("dev10", 0x0afd9205a59b3ab1, 0xa2a9b49ebbd62719),
    ("dev11", 0xc5c26071cf87068d, 0xecffabac1ba5af6f),
    ("dev12", 0x5d6f74e63421e8c7, 0xad0a5cf83e0e9565),
    ("dev13", 0xa6dce97c98bc7668, 0xd3b4cc4a58a3f075),
    ("dev14", 0xc1570ee98594e195, 0x1b2b63d38a9737a6),
    ("dev14+silence", 0xc89a87d76a0a8236, 0x0a1a55b380f49a8c),
    ("dev14+noise", 0x0d97bb3bcbf782b4, 0x4b2b7f5065b0c3fc),
    ("dev14+quiet", 0xe60d74413b6b91c1, 0x623687f82425bdd8),
    ("dev14+hum", 0xf59661fee0210a64, 0x06a75e6a7a6b847d),
    ("dev15", 0x1e42a3857296b9a5, 0x00e51b9b4d17ffe0),
    ("dev16", 0x758c2091356aaf01, 0x5f6082fbda48e7dd),
    ("dev17", 0x78b1bb3aa68c0ea2, 0xac638b1a7552ca45),
    ("dev18", 0x885606219db00f9a, 0x7cf02143cb87394e),
    ("dev19", 0xcf0861a0032179cc, 0x6d8495b081af6b20),
    ("dev20", 0x3f7a58f07cb4cee1, 0x59677dfe494b2658),
    ("dev21", 0xe9157eb4a1b8bafe, 0x7cab7fc3565010aa),
    ("dev22", 0x63b1afb260844285, 0x5142d824ed2a828f),
    ("dev23", 0x45c2c56c4e1130fd, 0xc15b84be8c7a3386),
    ("dev24", 0x49b605482a2073e5, 0x81e9bcbf20553119),
    ("dev25", 0x5a9496ad6e6eb38e, 0x83ba10111ca7f7dd),
    ("dev26", 0x9a7bf29d1e37338d, 0x9721cb42f7f8f626),
    ("dev27", 0x89695ca67b80d6ba, 0xfa712582d11e8331),
    ("dev28", 0xdf1d56dbde072636, 0x8d07e2fdaafd0b4c),
    ("dev28+silence", 0x78ad6d7d7e9131a0, 0x50a200a081161163),
    ("dev28+noise", 0xa0d63a17028c124d, 0x9226a75cb7e5b10b),
    ("dev28+quiet", 0x87a9dc94c8078de2, 0x3363a60c7f9381bf),
    ("dev28+hum", 0x642051b3525d0cc4, 0xacf1119ea55b5c3d),
    ("dev29", 0x30a162268076c547, 0xd8f2a159ccf7ee8b),
    ("dev29+silence", 0xdc68bd19fa994fa0, 0x9411906405ee3340),
    ("dev29+noise", 0x8ba7745d1de8dc12, 0x9e70477185f8f9fc),
    ("dev29+quiet", 0x79fb92c7dc2aa032, 0x9e70477185f8f9fc),
    ("dev29+hum", 0x7a27e758e0ac1c9a, 0xd4a855c45c4407f9),
    ("dev30", 0x1d4d69040f5f9ebb, 0xfaaa2c31ac732308),
    ("dev31", 0x4c0c921ff53b93de, 0x392fc3c6ad4153a0),
    ("dev32", 0xd70896eae1e24d34, 0x4be164f8d4187a14),
    ("dev32+silence", 0x6bafa04ea3e39ceb, 0x346a399d04d9fa62),
    ("dev32+noise", 0x7c074f5bfeba9daf, 0xe4067cd72b254d70),
    ("dev32+quiet", 0x957567420ee888a5, 0x4be164f8d4187a14),
    ("dev32+hum", 0x9e3743bbdc170566, 0xc57ecd1e93a11ab6),
    ("dev33", 0x9e5086ae75579800, 0x6bab40f794cd41ff),
    ("dev34", 0xbdc8500e7ed53fe4, 0x383b063f4a56b3b5),
    ("held01", 0xc450f1ace7b74165, 0xacfe883aecab7c1e),
    ("held02", 0xb95899dab64dc763, 0x3690945f7926afbd),
    ("held03", 0x8f40a9dfc878df89, 0xe06dae86240e8bb8),
    ("held04", 0xb0d1d1d0a320a7f4, 0xd8ccbaf8fc80914c),
    ("held05", 0x6541801854b74f3b, 0x45a7143e8e301a57),
    ("held06", 0xa0145293c462bec7, 0x3e4d5fde2054fc18),
    ("held07", 0x4d7cc4414d91d204, 0xe92fb25e952815e8),
    ("held08", 0x1bd0c79456f519e7, 0x8981b93bd29505e0),
    ("held09", 0xb3376047ffd0b4c9, 0x8856e2db660fd026),
    ("held10", 0x2c86918ac96a65fe, 0x416e4d465707b620),
    ("held11", 0x167878c207de2dbb, 0x8ecc8d0701b198c4),
    ("held12", 0x8f63cce1b16acd92, 0x34ec7c066f1a102d),
    ("s1", 0x89e2915e5614f00c, 0x224f3e47d6758b76),
    ("s2", 0x60488582d8329e59, 0x93ac4f345ffc15b8),
    ("s3", 0x59000b7b76ce184f, 0x179a4853a923f353),
    ("s4", 0xefdcb1d722745010, 0x2a45fc78f7c21347),
    ("passage", 0x626e3e6f9064d534, 0xfc213c0414b54470),
    ("passage+silence", 0xcb61b5d9edd3648c, 0x3a92b8a30777cd68),
    ("passage+noise", 0x838d45ae2771b5e2, 0x540c48661621cb56),
    ("passage+quiet", 0x5f844cbb26c4ac0c, 0x54cc306b07cefccf),
    ("passage+hum", 0xa032a1b3fcc12355, 0x4e4437c34f8b3da1),
    ("fast", 0x842709134960e651, 0x22a0a46e90c45314),
    ("quiet", 0x8f8c14921946ac60, 0xb2ab237015731393),
    ("long_pauses", 0x3359d3e1e75a996b, 0x983849aa450fd941),
    ("slow", 0x29a4b1e9b042b801, 0xa8a5504ea1183a84),
    ("bilabial", 0x54f56bc84b4ed7fa, 0x0df874de7365c819),
    (
        "chao1922_02_second_syll_stressed",
        0xc025fd35c5752f3f,
        0x0000000000000000,
    ),
    (
        "chao1922_03_second_syll_neutral",
        0xae92466abdec2b79,
        0x0000000000000000,
    ),
    (
        "chao1922_04_shangban",
        0x59f2e865217c42de,
        0x0000000000000000,
    ),
];

/// FNV-1a, 64-bit, over whole 64-bit words.
struct Digest(u64);

impl Digest {
    fn new() -> Digest {
        Digest(0xcbf2_9ce4_8422_2325)
    }

    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn f64(&mut self, v: f64) {
        self.word(v.to_bits());
    }

    fn values(&mut self, values: &[f64]) {
        self.word(values.len() as u64);
        for &v in values {
            self.f64(v);
        }
    }

    fn text(&mut self, s: &str) {
        self.word(s.len() as u64);
        for b in s.bytes() {
            self.word(u64::from(b));
        }
    }
}

fn features_digest(f: &Features) -> u64 {
    let mut d = Digest::new();
    d.f64(f.hop_s);
    for v in [
        &f.level_db,
        &f.low_db,
        &f.high_db,
        &f.voicing,
        &f.floor_db,
        &f.high_snr_db,
        &f.peak_db,
    ] {
        d.values(v);
    }
    d.f64(f64::from(u8::from(f.steady_noise)));
    d.0
}

fn timing_digest(name: &str, audio: &Audio, hanzi: &str, pinyin: &str) -> u64 {
    let transcript = material::transcript(hanzi, pinyin);
    let source = SourceAudio {
        source_name: name,
        audio,
    };
    let mut d = Digest::new();
    match time(
        &transcript,
        TimingSource::Audio(source),
        &TimingConfig::default(),
    ) {
        Ok(u) => {
            d.word(u.syllables.len() as u64);
            for s in &u.syllables {
                d.f64(s.start_s);
                d.f64(s.end_s);
                d.f64(s.confidence);
                d.word(s.slots.len() as u64);
                for slot in &s.slots {
                    d.text(&format!("{:?}", slot.viseme));
                    d.f64(slot.start_s);
                    d.f64(slot.end_s);
                }
            }
            d.word(u.pauses.len() as u64);
            for p in &u.pauses {
                d.f64(p.start_s);
                d.f64(p.end_s);
            }
            d.f64(u.duration_s);
            d.word(u.diagnostics.len() as u64);
            for diag in &u.diagnostics {
                d.word(diag.position as u64);
                d.text(&diag.message);
            }
        }
        Err(e) => d.text(&e.to_string()),
    }
    d.0
}

/// A small LCG, so the noise is the same on every machine.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The degraded copies of a clip: `(suffix, audio)`.
fn degraded(audio: &Audio) -> Vec<(&'static str, Audio)> {
    let rate = audio.sample_rate_hz;
    let x = &audio.samples;
    let zeros = |s: f64| vec![0.0f32; (s * f64::from(rate)) as usize];
    let mid = x.len() / 2;
    let mut silence = zeros(0.5);
    silence.extend_from_slice(&x[..mid]);
    silence.extend(zeros(0.3));
    silence.extend_from_slice(&x[mid..]);
    silence.extend(zeros(0.5));
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let noisy = x
        .iter()
        .map(|&s| s + (0.02 * (rng.uniform() - 0.5)) as f32)
        .collect();
    let quiet = x.iter().map(|&s| s * 1e-3).collect();
    let hum = x
        .iter()
        .enumerate()
        .map(|(k, &s)| {
            let t = k as f64 / f64::from(rate);
            s + (0.05 + 0.02 * (2.0 * std::f64::consts::PI * 50.0 * t).sin()) as f32
        })
        .collect();
    [
        ("silence", silence),
        ("noise", noisy),
        ("quiet", quiet),
        ("hum", hum),
    ]
    .into_iter()
    .map(|(suffix, samples)| {
        (
            suffix,
            Audio {
                sample_rate_hz: rate,
                samples,
            },
        )
    })
    .collect()
}

/// The clips degraded: one per sample rate (and the 47 s passage).
const DEGRADED: &[&str] = &[
    "dev01", "dev06", "dev09", "dev14", "dev28", "dev29", "dev32", "passage",
];

/// Every clip's digests, in a fixed order.
fn digests() -> Vec<(String, u64, u64)> {
    let config = SegmentationConfig::default();
    let mut out = Vec::new();
    for dir in [material::speech_dir(), material::scenario_dir()] {
        for clip in material::clips(&dir) {
            let name = format!("{}.wav", clip.id);
            let bytes = std::fs::read(dir.join(&name)).unwrap();
            let audio = decode_wav(&name, &bytes).unwrap();
            let mut variants = vec![(clip.id.clone(), audio.clone())];
            if DEGRADED.contains(&clip.id.as_str()) {
                variants.extend(
                    degraded(&audio)
                        .into_iter()
                        .map(|(suffix, a)| (format!("{}+{suffix}", clip.id), a)),
                );
            }
            for (id, audio) in variants {
                let features = features_digest(&analyze(&audio, &config));
                let timing = timing_digest(&name, &audio, &clip.hanzi, &clip.pinyin);
                out.push((id, features, timing));
            }
        }
    }
    if let Some(shared) = material::shared_dir("front_end_bits (chao1922)") {
        for wav in material::chao1922_wavs(&shared) {
            let name = wav.file_stem().unwrap().to_string_lossy().to_string();
            let audio = decode_wav(&name, &std::fs::read(&wav).unwrap()).unwrap();
            out.push((name, features_digest(&analyze(&audio, &config)), 0));
        }
    }
    out
}

#[test]
fn the_front_end_gives_the_same_bits_as_before_the_speed_work() {
    let got = digests();
    if std::env::var_os("LIPBENCH_PRINT_DIGESTS").is_some() {
        for (id, f, t) in &got {
            println!("    (\"{id}\", 0x{f:016x}, 0x{t:016x}),");
        }
    }
    let mut differ = Vec::new();
    for (id, f, t) in &got {
        match GOLDEN.iter().find(|(g, _, _)| g == id) {
            Some((_, gf, gt)) => {
                if gf != f {
                    differ.push(format!("{id}: features 0x{f:016x}, golden 0x{gf:016x}"));
                }
                if gt != t {
                    differ.push(format!("{id}: timing 0x{t:016x}, golden 0x{gt:016x}"));
                }
            }
            None => differ.push(format!("{id}: no golden digest")),
        }
    }
    // Every golden clip was measured, except the shared recordings when ../shared is absent.
    for (id, _, timing) in GOLDEN {
        if *timing != 0 && !got.iter().any(|(g, _, _)| g == id) {
            differ.push(format!("{id}: golden digest but no clip"));
        }
    }
    assert!(differ.is_empty(), "{}", differ.join("\n"));
}
