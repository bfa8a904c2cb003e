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
/// the front-end speed work of branch h18), with
/// `LIPBENCH_PRINT_DIGESTS=1 cargo test -p lipcore --test front_end_bits -- --nocapture`.
/// A timing digest of 0 means the clip is not timed (the `chao1922` recordings: features only).
const GOLDEN: &[(&str, u64, u64)] = &[
    ("dev01", 0x5e4b0acfd358b153, 0x90020674e9281e9f),
    ("dev01+silence", 0x0308dd0cc92b06ff, 0x216c19054f4bfe35),
    ("dev01+noise", 0xe73e6ea5e87cfe11, 0xbeb2275a2f802037),
    ("dev01+quiet", 0x57745e00329b9331, 0xbeb2275a2f802037),
    ("dev01+hum", 0x8a1bcb65ce0da00b, 0xbeb2275a2f802037),
    ("dev02", 0x3d4ceee702d6ac47, 0xb0b1f9bdcf807ff8),
    ("dev03", 0xfd250f9aac873b5b, 0x35388b91f7ab8db4),
    ("dev04", 0xa2ea4f7a68120d21, 0xb4e4df9e68c02ab2),
    ("dev05", 0xb11f5fed11e46090, 0xb872ec610ce9c8ed),
    ("dev06", 0xdd8b28dfad49170a, 0xd7c9c96335c4f2a4),
    ("dev06+silence", 0xf38b71e9521d1c21, 0x2585c1c813517fac),
    ("dev06+noise", 0x110c1e9cb322a79d, 0x737169b17bfa99ad),
    ("dev06+quiet", 0x904de79b677e6326, 0x7b6936720594bdd7),
    ("dev06+hum", 0x1571cdad5d4fd0f3, 0x1a9d2c06cd45eef7),
    ("dev07", 0x4d2825d71b721e80, 0x9a38ff0d52b63dc4),
    ("dev08", 0x96e103a5bb8a8798, 0x2c0318927b34acd5),
    ("dev09", 0xb774a9c5c79160eb, 0xb421aa0d8dea3cb0),
    ("dev09+silence", 0x7173cd515f71ec56, 0x44f1f23ed7abd1bf),
    ("dev09+noise", 0xd15e856e8b7ff75b, 0x9b69e215add489c5),
    ("dev09+quiet", 0x668b50113c62f813, 0x9b69e215add489c5),
    ("dev09+hum", 0xa7504c58200d00fd, 0x51f7000c23838eca),
    ("dev10", 0x7c978359a6822d65, 0x8a9ae489a5673f98),
    ("dev11", 0x39b3d3f395fbbc29, 0x316f45abfdc900b3),
    ("dev12", 0x97ca792a807b44a2, 0x610ebf4b9a8ae2c8),
    ("dev13", 0x04280843339caf17, 0x236d4e26c5ccd847),
    ("dev14", 0x1012dc16e8511084, 0xb1af0aeee0f63c30),
    ("dev14+silence", 0xe0ad8d6cdde43b3b, 0x9ae870f3e9264b8d),
    ("dev14+noise", 0x82125b736c1e49ec, 0x480ff3d525b254bc),
    ("dev14+quiet", 0xd087a290cad31767, 0x9c100eddee0e6b70),
    ("dev14+hum", 0xba9ad8c677d24ad0, 0xba3fe1b7ad8f94db),
    ("dev15", 0xadf88ef74e02d5a6, 0xa54f29b59beb94a5),
    ("dev16", 0x0a96b1eeedd0e6cb, 0x166681bcd0223c58),
    ("dev17", 0xd17d6cf5caf61789, 0xc8e427551106bbf9),
    ("dev18", 0x955db92a1e7dcacb, 0x66c5197525d12585),
    ("dev19", 0xf076d06ec0594408, 0xfd06ca7b814ac911),
    ("dev20", 0xb256ac3b69756d27, 0xb6a0250c049a4510),
    ("dev21", 0x1c83c5b52674b1fa, 0x890a70da28a865e1),
    ("dev22", 0x924abd8f6a817285, 0x7b293bd219509bc1),
    ("dev23", 0x3c880c63e968e35d, 0xc2cf9bc6f41d1248),
    ("dev24", 0x8e887a817153952a, 0x8a613e8b7b0a5334),
    ("dev25", 0x565b976646ceb5f7, 0xf5d8f065c625bef6),
    ("dev26", 0x5145cd3a4a13f6fc, 0x7757df072898bbea),
    ("dev27", 0x4a6b071aac9cd974, 0x068e0340068fa617),
    ("dev28", 0x77afc5c817964d76, 0x1893bf98dc1d93fd),
    ("dev28+silence", 0xe51501c6844fd6ff, 0x5e778908165d484c),
    ("dev28+noise", 0x267ed943b3105dbf, 0x358ca732cffec8f0),
    ("dev28+quiet", 0x3e513ae79e091a71, 0xdbc9cd5ae4cf9545),
    ("dev28+hum", 0x0e18fa30a3c4f7d7, 0x0bad941d74b20528),
    ("dev29", 0x7a5318c26775398d, 0xa0fb1f315b7f43f3),
    ("dev29+silence", 0x805371dd9571b2ad, 0x53c8b3eca0dea6c4),
    ("dev29+noise", 0x0b198286c2913406, 0x2a49fa390624e5f0),
    ("dev29+quiet", 0xf17dc5a3c81bdf4f, 0x2a49fa390624e5f0),
    ("dev29+hum", 0x89e3bfbba08821f6, 0x7b1af4b66bfc83f3),
    ("dev30", 0xbb92f36e4a69a55b, 0xdbbf8568df7de232),
    ("dev31", 0x8bf54474b5c5e958, 0xbcbd6e2332ef770b),
    ("dev32", 0x08515193d269b020, 0x5ac98776711c6a9f),
    ("dev32+silence", 0xcc5d6fc62a7a51e9, 0xd24002a1fd1b2263),
    ("dev32+noise", 0x9d00c8dcfab6de9a, 0xec368a82724f1f0d),
    ("dev32+quiet", 0x68f977adeff1fd58, 0x5ac98776711c6a9f),
    ("dev32+hum", 0x33dea2323b2cb8b7, 0x5009e5608563958e),
    ("dev33", 0x29466d7b1a860b42, 0xb7697bf9c2325862),
    ("dev34", 0xf3f687abe281eefe, 0x14a9e31b37405761),
    ("held01", 0x14e3081c114d14dc, 0x06fd59d88fb120c9),
    ("held02", 0x05da6d332af56a9f, 0xd6f337ea4c3f7837),
    ("held03", 0x1e2e15081fd3031b, 0xceb748fff8f26eaf),
    ("held04", 0x4b7afd67c5527ffc, 0xa47608ab7fd0a31a),
    ("held05", 0x8de1246d72098440, 0xcbb1bf015026f899),
    ("held06", 0x608cff1d93259cca, 0x6226b250a2f54f0e),
    ("held07", 0xff545be57d18815b, 0xbfc19a39a9a4ffea),
    ("held08", 0xa31c523b7215c58a, 0x13e3b6524b45e48f),
    ("held09", 0x0817bac8d2827e27, 0x6805decca736fd7a),
    ("held10", 0x78f882a32081a90e, 0x6afe30424e1a8c50),
    ("held11", 0xe49c265855c01a04, 0x5d0806f42e4e2657),
    ("held12", 0x6aed2ffb53406036, 0x4ffa38f862c47f95),
    ("s1", 0xb3a3e19508fa6cb0, 0x4353852f24f0fdb5),
    ("s2", 0x9263dd71c0c5af0d, 0x3deded329b2d031f),
    ("s3", 0x1dc5389f715c6857, 0x4e3faf67e1ae4830),
    ("s4", 0x59ba29108aa71dca, 0x328df7902cb10e04),
    ("passage", 0xea6570561ad7188f, 0x804c30f7520e3df1),
    ("passage+silence", 0x0408450ed9581b89, 0xa7030f6d6d85c7e2),
    ("passage+noise", 0x6373a7b5792c2552, 0x58246b4c14cbc66a),
    ("passage+quiet", 0xd1e003e09b53fd20, 0xe8a9b6ed57c82d00),
    ("passage+hum", 0x2944d11d61454237, 0xbe01e4b317dd90ec),
    ("fast", 0x30f8e5b89148a2c1, 0xbda7983c03bc12a6),
    ("quiet", 0x69c90c1eed1dbfa2, 0xfd883d37bb97978f),
    ("long_pauses", 0xd06b2194f2421fe9, 0xd663fe9cf87b1015),
    ("slow", 0x5400167310fa71e1, 0xd119a9ef4b48db3d),
    ("bilabial", 0xd3050c5309cd4493, 0x8bb09566052c64f8),
    (
        "chao1922_02_second_syll_stressed",
        0x3568d8757e838a4a,
        0x0000000000000000,
    ),
    (
        "chao1922_03_second_syll_neutral",
        0xd3c3e2a41ec1348b,
        0x0000000000000000,
    ),
    (
        "chao1922_04_shangban",
        0x7d60b2ae34875b5d,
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
        &f.total_db,
        &f.low_db,
        &f.high_db,
        &f.voicing,
        &f.floor_db,
        &f.high_snr_db,
        &f.peak_db,
    ] {
        d.values(v);
    }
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
