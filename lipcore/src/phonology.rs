//! Mandarin syllable structure: a plain (toneless) pinyin syllable → initial + final → 1–3 of
//! the paper's 14 visemes.
//!
//! [`PlainSyllable::parse`] decomposes any of the 426 plain syllables of the `pinyin` crate's
//! data ([`SYLLABLES`]), with or without an erhua `r`, into an [`Initial`] (or none) and a
//! [`Final`] named as in the *Hanyu Pinyin Fang'an* (`iou`, `uei`, `uen`, `ü`, …), and
//! [`PlainSyllable::spelling`] composes it back with the orthographic rules (y/w spellings,
//! `iu`/`ui`/`un` after initials, `u` for ü after j q x, `v` for ü after n l).
//!
//! # The mapping to visemes, and why
//!
//! The paper's Table I lists sounds per viseme and is ambiguous or silent in places. The
//! decisions, one rule each (the per-final table with its reasons is [`Final::mapping`], and
//! `visemes/README.md` renders it):
//!
//! 1. **Initials** take their Table I viseme: b p m V1, f V2, d t n l V3, g k h V4, j q x V5,
//!    z c s V6, zh ch sh r V7.
//! 2. **u-medial finals are medial + nucleus.** The table lists ua under V8, uo under V9 and ui
//!    under V14, but the paper's own examples gua = V4+V12+V8 and zuo = V6+V12+V9 show the
//!    medial u taking V12 (rounding) before the nucleus. The same holds for ui (V12+V14) and for
//!    the finals the table omits: uai V12+V14, uan/uang V12+V8, un/ueng V12+V10.
//! 3. **i-medial finals the table omits** (ia ie ian iang iao) are V11 (spread \[i\]) + nucleus
//!    after an initial. Written with y and no initial (ya ye yan yang yao), the glide is the
//!    paper's y in V5. The table itself puts iu and iong under V13: both finals look like a
//!    rounded front vowel (the tongue stays front for \[i\] while the lips round for \[ou\]/\[ʊŋ\];
//!    iong is \[yʊŋ\] for many speakers), so they are V13 alone; zero-initial you is the glide y
//!    (V5) + ou (V9), because its spelling has the glide the table puts in V5.
//! 4. **Silent y/w.** In yi yin ying the y is the vowel \[i\] itself (V11); in wu the w is \[u\]
//!    (V12); in yu yue yun yuan yong the y only marks ü, which is already rounded (V13). Where
//!    y/w is a real glide (ya ye yao you yan yang yo; wa wo wai wei wan wen wang weng wong) it
//!    takes V5/V12 as the first viseme.
//! 5. **an is V8**, not V14. The table lists an under both. The nucleus of an/ang/uan is an open
//!    \[a\] and the nasal coda closes no visible articulator, so an looks like a; V14 is a
//!    *closing* diphthong (ai/ei) and an does not close toward spread lips. The raised \[ɛ\] of
//!    ian/üan is steadier and more open than the closing phase of V14, so they too take V8.
//! 6. **ao is V8+V9** (open, then rounding with the jaw still open: \[ɑʊ\] ends nearer \[o\] than
//!    \[u\]); **ang V8, en/eng V10, ong V12** (the rounding of \[ʊŋ\] is strong; by analogy with the
//!    table's iong = V13, the unfronted ong is V12); **ou V9**.
//! 7. **ü finals**: ü, üe (the table's ue), ün are V13; üan is V13+V8 (the jaw visibly opens).
//! 8. **Apical vowels** of zi ci si and zhi chi shi ri are the consonant's posture held with
//!    voicing (\[ɿ\], \[ʅ\]): the syllable is V6 or V7 alone.
//! 9. **er is V7** (the table); **ê** (\[ɛ\], only the interjection 欸) is V10, a steady mid vowel
//!    with neutral lips rather than the closing V14; syllabic **m** is V1 (hm = V4+V1),
//!    syllabic **n** and **ng** are V3 (a hum with the jaw nearly closed and the tongue hidden,
//!    the look of V3 whatever the place), hng = V4+V3.
//! 10. **More than three** (only iao after an initial, and erhua of medial finals): the medial
//!     right after the initial is dropped (biao = V1+V8+V9, jiao = V5+V8+V9). The initial's
//!     release already moves toward the glide, while the nucleus and offglide carry the largest
//!     jaw and lip movement. Adjacent repeats merge (one viseme held), so the output always has
//!     1–3 visemes.
//! 11. **Erhua** (a final with a rhotic `r`: 哪儿 nar, 一点儿 dianr) follows the standard
//!     Beijing rules: a coda i or n is deleted before the r (wanr \[uɐɻ\], huir \[xuəɻ\]), a coda
//!     ng only nasalizes the vowel, and the rhotic end is V7, the table's viseme for r and er
//!     (slight protrusion and funnel). A mid central vowel left before the r (\[ə\] of en, ei,
//!     un, ui, and the apical vowels) is the r-colored \[ɚ\] of er itself, so it is V7 alone; i
//!     and ü keep their vowel (V11/V13) before V7. So nar = V3+V8+V7, dianr = V3+V8+V7 (rule
//!     10 drops the medial), huir = V4+V12+V7, shir = V7.

use std::fmt;

use crate::viseme::VisemeId;
use crate::viseme::VisemeId::{
    V1Bpm, V2F, V3D, V4Gkh, V5Jqx, V6Zcs, V7Zh, V8A, V9O, V10E, V11I, V12U, V13V, V14Ai,
};

/// Every plain syllable of the `pinyin` crate's data (pinyin-data 0.15, as shipped in `pinyin`
/// 0.11), toneless, ü written `v`, sorted by byte. `lipcore/tests/all_syllables.rs` checks this
/// list against the crate's data, character by character, including heteronyms.
pub const SYLLABLES: [&str; 426] = [
    "a", "ai", "an", "ang", "ao", "ba", "bai", "ban", "bang", "bao", "bei", "ben", "beng", "bi",
    "bian", "biang", "biao", "bie", "bin", "bing", "bo", "bong", "bu", "ca", "cai", "can", "cang",
    "cao", "ce", "cei", "cen", "ceng", "cha", "chai", "chan", "chang", "chao", "che", "chen",
    "cheng", "chi", "chong", "chou", "chu", "chua", "chuai", "chuan", "chuang", "chui", "chun",
    "chuo", "ci", "cong", "cou", "cu", "cuan", "cui", "cun", "cuo", "da", "dai", "dan", "dang",
    "dao", "de", "dei", "den", "deng", "di", "dia", "dian", "diao", "die", "din", "ding", "diu",
    "dong", "dou", "du", "duan", "dui", "dun", "duo", "e", "ei", "en", "eng", "er", "fa", "fan",
    "fang", "fei", "fen", "feng", "fiao", "fo", "fou", "fu", "ga", "gai", "gan", "gang", "gao",
    "ge", "gei", "gen", "geng", "gong", "gou", "gu", "gua", "guai", "guan", "guang", "gui", "gun",
    "guo", "ha", "hai", "han", "hang", "hao", "he", "hei", "hen", "heng", "hm", "hng", "hong",
    "hou", "hu", "hua", "huai", "huan", "huang", "hui", "hun", "huo", "ji", "jia", "jian", "jiang",
    "jiao", "jie", "jin", "jing", "jiong", "jiu", "ju", "juan", "jue", "jun", "ka", "kai", "kan",
    "kang", "kao", "ke", "kei", "ken", "keng", "kong", "kou", "ku", "kua", "kuai", "kuan", "kuang",
    "kui", "kun", "kuo", "la", "lai", "lan", "lang", "lao", "le", "lei", "len", "leng", "li",
    "lia", "lian", "liang", "liao", "lie", "lin", "ling", "liu", "lo", "long", "lou", "lu", "luan",
    "lun", "luo", "lv", "lve", "m", "ma", "mai", "man", "mang", "mao", "me", "mei", "men", "meng",
    "mi", "mian", "miao", "mie", "min", "ming", "miu", "mo", "mou", "mu", "n", "na", "nai", "nan",
    "nang", "nao", "ne", "nei", "nen", "neng", "ng", "ni", "nia", "nian", "niang", "niao", "nie",
    "nin", "ning", "niu", "nong", "nou", "nu", "nuan", "nun", "nuo", "nv", "nve", "o", "ou", "pa",
    "pai", "pan", "pang", "pao", "pei", "pen", "peng", "pi", "pian", "piao", "pie", "pin", "ping",
    "po", "pou", "pu", "qi", "qia", "qian", "qiang", "qiao", "qie", "qin", "qing", "qiong", "qiu",
    "qu", "quan", "que", "qun", "ran", "rang", "rao", "re", "ren", "reng", "ri", "rong", "rou",
    "ru", "rua", "ruan", "rui", "run", "ruo", "sa", "sai", "san", "sang", "sao", "se", "sen",
    "seng", "sha", "shai", "shan", "shang", "shao", "she", "shei", "shen", "sheng", "shi", "shou",
    "shu", "shua", "shuai", "shuan", "shuang", "shui", "shun", "shuo", "si", "song", "sou", "su",
    "suan", "sui", "sun", "suo", "ta", "tai", "tan", "tang", "tao", "te", "tei", "teng", "ti",
    "tian", "tiao", "tie", "ting", "tong", "tou", "tu", "tuan", "tui", "tun", "tuo", "wa", "wai",
    "wan", "wang", "wei", "wen", "weng", "wo", "wong", "wu", "xi", "xia", "xian", "xiang", "xiao",
    "xie", "xin", "xing", "xiong", "xiu", "xu", "xuan", "xue", "xun", "ya", "yan", "yang", "yao",
    "ye", "yi", "yin", "ying", "yo", "yong", "you", "yu", "yuan", "yue", "yun", "za", "zai", "zan",
    "zang", "zao", "ze", "zei", "zen", "zeng", "zha", "zhai", "zhan", "zhang", "zhao", "zhe",
    "zhei", "zhen", "zheng", "zhi", "zhong", "zhou", "zhu", "zhua", "zhuai", "zhuan", "zhuang",
    "zhui", "zhun", "zhuo", "zi", "zong", "zou", "zu", "zuan", "zui", "zun", "zuo", "ê",
];

/// True if `spelling` (toneless, ü as `v`, no erhua `r`) is one of [`SYLLABLES`].
pub fn is_syllable(spelling: &str) -> bool {
    SYLLABLES.binary_search(&spelling).is_ok()
}

/// What is wrong with a would-be syllable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PhonologyError {
    /// The spelling is none of the 426 plain syllables (with or without an erhua `r`).
    #[error("`{spelling}` is not a Mandarin syllable (none of the 426 plain pinyin syllables)")]
    NotASyllable {
        /// The spelling as given.
        spelling: String,
    },
    /// The syllable exists but its final cannot take an erhua `r` (er, ê, m, n, ng).
    #[error("`{spelling}` cannot take erhua: its final `{final_name}` has no rhotic form")]
    NoErhua {
        /// The syllable's spelling without the `r`.
        spelling: String,
        /// The final's name.
        final_name: &'static str,
    },
}

/// A tone. Tone is not articulated differently by the lips, so it plays no part in the visemes;
/// it is carried for the output's pinyin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Tone {
    /// High level (ā), digit 1.
    First,
    /// Rising (á), digit 2.
    Second,
    /// Dipping (ǎ), digit 3.
    Third,
    /// Falling (à), digit 4.
    Fourth,
    /// Neutral (a), digit 5.
    Neutral,
}

impl Tone {
    /// The tone's digit, `1`–`5` (`5` is neutral).
    pub const fn digit(self) -> char {
        match self {
            Tone::First => '1',
            Tone::Second => '2',
            Tone::Third => '3',
            Tone::Fourth => '4',
            Tone::Neutral => '5',
        }
    }

    /// The tone for a digit: `1`–`4`, and `5` or `0` for neutral.
    pub const fn from_digit(digit: char) -> Option<Tone> {
        match digit {
            '1' => Some(Tone::First),
            '2' => Some(Tone::Second),
            '3' => Some(Tone::Third),
            '4' => Some(Tone::Fourth),
            '5' | '0' => Some(Tone::Neutral),
            _ => None,
        }
    }
}

/// A Mandarin initial consonant. y and w are spellings, not initials: `ya` has no initial and
/// the final `ia` ([`PlainSyllable::initial_spelling`] still reports the `y`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[allow(missing_docs)] // each variant is the initial it names
pub enum Initial {
    B,
    P,
    M,
    F,
    D,
    T,
    N,
    L,
    G,
    K,
    H,
    J,
    Q,
    X,
    Zh,
    Ch,
    Sh,
    R,
    Z,
    C,
    S,
}

impl Initial {
    /// All 21 initials, in the order of the *Hanyu Pinyin Fang'an*.
    pub const ALL: [Initial; 21] = [
        Initial::B,
        Initial::P,
        Initial::M,
        Initial::F,
        Initial::D,
        Initial::T,
        Initial::N,
        Initial::L,
        Initial::G,
        Initial::K,
        Initial::H,
        Initial::J,
        Initial::Q,
        Initial::X,
        Initial::Zh,
        Initial::Ch,
        Initial::Sh,
        Initial::R,
        Initial::Z,
        Initial::C,
        Initial::S,
    ];

    /// The initial as pinyin spells it.
    pub const fn spelling(self) -> &'static str {
        match self {
            Initial::B => "b",
            Initial::P => "p",
            Initial::M => "m",
            Initial::F => "f",
            Initial::D => "d",
            Initial::T => "t",
            Initial::N => "n",
            Initial::L => "l",
            Initial::G => "g",
            Initial::K => "k",
            Initial::H => "h",
            Initial::J => "j",
            Initial::Q => "q",
            Initial::X => "x",
            Initial::Zh => "zh",
            Initial::Ch => "ch",
            Initial::Sh => "sh",
            Initial::R => "r",
            Initial::Z => "z",
            Initial::C => "c",
            Initial::S => "s",
        }
    }

    /// The initial's viseme (Table I).
    pub const fn viseme(self) -> VisemeId {
        match self {
            Initial::B | Initial::P | Initial::M => V1Bpm,
            Initial::F => V2F,
            Initial::D | Initial::T | Initial::N | Initial::L => V3D,
            Initial::G | Initial::K | Initial::H => V4Gkh,
            Initial::J | Initial::Q | Initial::X => V5Jqx,
            Initial::Z | Initial::C | Initial::S => V6Zcs,
            Initial::Zh | Initial::Ch | Initial::Sh | Initial::R => V7Zh,
        }
    }

    /// j, q or x: a following `u` is ü.
    const fn is_palatal(self) -> bool {
        matches!(self, Initial::J | Initial::Q | Initial::X)
    }

    fn from_spelling(s: &str) -> Option<Initial> {
        Initial::ALL.into_iter().find(|i| i.spelling() == s)
    }
}

/// A Mandarin final (rime), named as in the *Hanyu Pinyin Fang'an* rather than as spelled
/// after a particular initial: `iou` (spelled `iu` in liu, `you` alone), `uei` (`ui`, `wei`),
/// `uen` (`un`, `wen`), `ü` (`u` after j q x, `v` after n l, `yu` alone).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Final {
    /// a
    A,
    /// o (bo po mo fo lo, and o alone)
    O,
    /// e (\[ɤ\])
    E,
    /// ê (\[ɛ\]), only the interjection 欸
    EHat,
    /// The front apical vowel \[ɿ\], spelled i after z c s.
    ApicalFront,
    /// The back apical vowel \[ʅ\], spelled i after zh ch sh r.
    ApicalBack,
    /// er
    Er,
    /// ai
    Ai,
    /// ei
    Ei,
    /// ao
    Ao,
    /// ou
    Ou,
    /// an
    An,
    /// en
    En,
    /// ang
    Ang,
    /// eng
    Eng,
    /// ong (spelled wong with no initial)
    Ong,
    /// i
    I,
    /// ia
    Ia,
    /// io, only in yo
    Io,
    /// ie
    Ie,
    /// iao
    Iao,
    /// iou (iu)
    Iou,
    /// ian
    Ian,
    /// in
    In,
    /// iang
    Iang,
    /// ing
    Ing,
    /// iong
    Iong,
    /// u
    U,
    /// ua
    Ua,
    /// uo
    Uo,
    /// uai
    Uai,
    /// uei (ui)
    Uei,
    /// uan
    Uan,
    /// uen (un)
    Uen,
    /// uang
    Uang,
    /// ueng, only in weng
    Ueng,
    /// ü
    V,
    /// üe
    Ve,
    /// üan
    Van,
    /// ün
    Vn,
    /// Syllabic m (呣, and hm)
    M,
    /// Syllabic n (嗯)
    N,
    /// Syllabic ng (嗯, and hng)
    Ng,
}

/// How a final maps to visemes: after an initial and with no initial, plain and with erhua, and
/// why. An empty list means the final never occurs in that position (or, for the apical vowels
/// after an initial, that the initial alone carries the syllable).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FinalMapping {
    /// The final's visemes after an initial (the initial's viseme comes first).
    pub after_initial: &'static [VisemeId],
    /// The syllable's visemes with no initial (y/w spellings included).
    pub zero_initial: &'static [VisemeId],
    /// The final's visemes with erhua, after an initial.
    pub erhua_after_initial: &'static [VisemeId],
    /// The syllable's visemes with erhua and no initial.
    pub erhua_zero_initial: &'static [VisemeId],
    /// The phonetic reason for the choice.
    pub reason: &'static str,
}

const fn m(
    after_initial: &'static [VisemeId],
    zero_initial: &'static [VisemeId],
    erhua_after_initial: &'static [VisemeId],
    erhua_zero_initial: &'static [VisemeId],
    reason: &'static str,
) -> FinalMapping {
    FinalMapping {
        after_initial,
        zero_initial,
        erhua_after_initial,
        erhua_zero_initial,
        reason,
    }
}

impl Final {
    /// All 43 finals.
    pub const ALL: [Final; 43] = [
        Final::A,
        Final::O,
        Final::E,
        Final::EHat,
        Final::ApicalFront,
        Final::ApicalBack,
        Final::Er,
        Final::Ai,
        Final::Ei,
        Final::Ao,
        Final::Ou,
        Final::An,
        Final::En,
        Final::Ang,
        Final::Eng,
        Final::Ong,
        Final::I,
        Final::Ia,
        Final::Io,
        Final::Ie,
        Final::Iao,
        Final::Iou,
        Final::Ian,
        Final::In,
        Final::Iang,
        Final::Ing,
        Final::Iong,
        Final::U,
        Final::Ua,
        Final::Uo,
        Final::Uai,
        Final::Uei,
        Final::Uan,
        Final::Uen,
        Final::Uang,
        Final::Ueng,
        Final::V,
        Final::Ve,
        Final::Van,
        Final::Vn,
        Final::M,
        Final::N,
        Final::Ng,
    ];

    /// The final's standard name: `iou`, `uei`, `ü`, `-i (z c s)`, ….
    pub const fn name(self) -> &'static str {
        match self {
            Final::A => "a",
            Final::O => "o",
            Final::E => "e",
            Final::EHat => "ê",
            Final::ApicalFront => "-i (z c s)",
            Final::ApicalBack => "-i (zh ch sh r)",
            Final::Er => "er",
            Final::Ai => "ai",
            Final::Ei => "ei",
            Final::Ao => "ao",
            Final::Ou => "ou",
            Final::An => "an",
            Final::En => "en",
            Final::Ang => "ang",
            Final::Eng => "eng",
            Final::Ong => "ong",
            Final::I => "i",
            Final::Ia => "ia",
            Final::Io => "io",
            Final::Ie => "ie",
            Final::Iao => "iao",
            Final::Iou => "iou",
            Final::Ian => "ian",
            Final::In => "in",
            Final::Iang => "iang",
            Final::Ing => "ing",
            Final::Iong => "iong",
            Final::U => "u",
            Final::Ua => "ua",
            Final::Uo => "uo",
            Final::Uai => "uai",
            Final::Uei => "uei",
            Final::Uan => "uan",
            Final::Uen => "uen",
            Final::Uang => "uang",
            Final::Ueng => "ueng",
            Final::V => "ü",
            Final::Ve => "üe",
            Final::Van => "üan",
            Final::Vn => "ün",
            Final::M => "m",
            Final::N => "n",
            Final::Ng => "ng",
        }
    }

    /// The final's spelling with no initial (`you`, `wei`, `yu`, …); `None` for the apical
    /// vowels, which never stand alone.
    pub const fn zero_initial_spelling(self) -> Option<&'static str> {
        Some(match self {
            Final::A => "a",
            Final::O => "o",
            Final::E => "e",
            Final::EHat => "ê",
            Final::ApicalFront | Final::ApicalBack => return None,
            Final::Er => "er",
            Final::Ai => "ai",
            Final::Ei => "ei",
            Final::Ao => "ao",
            Final::Ou => "ou",
            Final::An => "an",
            Final::En => "en",
            Final::Ang => "ang",
            Final::Eng => "eng",
            Final::Ong => "wong",
            Final::I => "yi",
            Final::Ia => "ya",
            Final::Io => "yo",
            Final::Ie => "ye",
            Final::Iao => "yao",
            Final::Iou => "you",
            Final::Ian => "yan",
            Final::In => "yin",
            Final::Iang => "yang",
            Final::Ing => "ying",
            Final::Iong => "yong",
            Final::U => "wu",
            Final::Ua => "wa",
            Final::Uo => "wo",
            Final::Uai => "wai",
            Final::Uei => "wei",
            Final::Uan => "wan",
            Final::Uen => "wen",
            Final::Uang => "wang",
            Final::Ueng => "weng",
            Final::V => "yu",
            Final::Ve => "yue",
            Final::Van => "yuan",
            Final::Vn => "yun",
            Final::M => "m",
            Final::N => "n",
            Final::Ng => "ng",
        })
    }

    /// The final's spelling after `initial`: `iu` for iou, `ui` for uei, `un` for uen, `u`/`ue`
    /// /`uan`/`un` for the ü finals after j q x, `v`/`ve` after n l, `i` for the apical vowels.
    pub const fn spelling_after(self, initial: Initial) -> &'static str {
        match self {
            Final::ApicalFront | Final::ApicalBack => "i",
            Final::Iou => "iu",
            Final::Uei => "ui",
            Final::Uen => "un",
            Final::V if initial.is_palatal() => "u",
            Final::V => "v",
            Final::Ve if initial.is_palatal() => "ue",
            Final::Ve => "ve",
            Final::Van => "uan",
            Final::Vn => "un",
            other => other.name(),
        }
    }

    /// True if the final has an erhua form (all but er, ê and the syllabic nasals).
    pub const fn has_erhua(self) -> bool {
        !matches!(
            self,
            Final::Er | Final::EHat | Final::M | Final::N | Final::Ng
        )
    }

    /// The final's viseme mapping and its reason (the table of `visemes/README.md`).
    ///
    /// A data table, not logic: one arm per final, each the four viseme sequences and the
    /// reason for them, read as a whole against the README's table (hence one function, kept
    /// long on purpose; there is nothing in it to split into phases).
    pub const fn mapping(self) -> FinalMapping {
        const NONE: &[VisemeId] = &[];
        match self {
            Final::A => m(
                &[V8A],
                &[V8A],
                &[V8A, V7Zh],
                &[V8A, V7Zh],
                "Table I: a is V8 (ba = V1+V8).",
            ),
            Final::O => m(
                &[V9O],
                &[V9O],
                &[V9O, V7Zh],
                &[V9O, V7Zh],
                "Table I. bo po mo fo are phonetically [uo], but the rounding is V9's own; no separate V12.",
            ),
            Final::E => m(
                &[V10E],
                &[V10E],
                &[V10E, V7Zh],
                &[V10E, V7Zh],
                "Table I: e [ɤ] is V10.",
            ),
            Final::EHat => m(
                NONE,
                &[V10E],
                NONE,
                NONE,
                "[ɛ], a steady mid vowel with neutral lips: V10, not the closing diphthong V14.",
            ),
            Final::ApicalFront => m(
                NONE,
                NONE,
                &[V7Zh],
                NONE,
                "[ɿ] is the z c s posture held with voicing: the initial's V6 alone (zi = V6). Erhua [əɻ] = V7.",
            ),
            Final::ApicalBack => m(
                NONE,
                NONE,
                &[V7Zh],
                NONE,
                "[ʅ] is the zh ch sh r posture held with voicing: the initial's V7 alone (shi = V7).",
            ),
            Final::Er => m(
                NONE,
                &[V7Zh],
                NONE,
                NONE,
                "Table I: er is V7 (r-colored [ɚ]).",
            ),
            Final::Ai => m(
                &[V14Ai],
                &[V14Ai],
                &[V8A, V7Zh],
                &[V8A, V7Zh],
                "Table I: the recorded diphthong V14. Erhua deletes the coda i: [ɐɻ] = V8+V7.",
            ),
            Final::Ei => m(
                &[V14Ai],
                &[V14Ai],
                &[V7Zh],
                &[V7Zh],
                "Table I: ai and ei play one viseme, V14. Erhua [əɻ] is the r-colored [ɚ] of er: V7.",
            ),
            Final::Ao => m(
                &[V8A, V9O],
                &[V8A, V9O],
                &[V8A, V7Zh],
                &[V8A, V7Zh],
                "Omitted by the table. [ɑʊ]: open, then rounding with the jaw still open (V9 nearer the end than V12). Erhua: the offglide merges into the rounded r.",
            ),
            Final::Ou => m(
                &[V9O],
                &[V9O],
                &[V9O, V7Zh],
                &[V9O, V7Zh],
                "Table I: ou is V9.",
            ),
            Final::An => m(
                &[V8A],
                &[V8A],
                &[V8A, V7Zh],
                &[V8A, V7Zh],
                "Table I lists an under V8 and V14: V8, because the nucleus is open [a] and the nasal coda moves no visible articulator; V14 closes toward spread lips, an does not.",
            ),
            Final::En => m(
                &[V10E],
                &[V10E],
                &[V7Zh],
                &[V7Zh],
                "Table I: en is V10. Erhua deletes the n: [əɻ] = V7.",
            ),
            Final::Ang => m(
                &[V8A],
                &[V8A],
                &[V8A, V7Zh],
                &[V8A, V7Zh],
                "Omitted by the table. Nucleus [ɑ], velar nasal invisible: V8.",
            ),
            Final::Eng => m(
                &[V10E],
                &[V10E],
                &[V7Zh],
                &[V7Zh],
                "Table I: eng is V10. Erhua nasalized [ə̃ɻ] = V7.",
            ),
            Final::Ong => m(
                &[V12U],
                &[V12U],
                &[V12U, V7Zh],
                &[V12U, V7Zh],
                "Omitted by the table. [ʊŋ] is strongly rounded: V12 (the table's iong = V13 is its fronted twin). Alone (wong) the w glide is the same V12.",
            ),
            Final::I => m(
                &[V11I],
                &[V11I],
                &[V11I, V7Zh],
                &[V11I, V7Zh],
                "Table I: i is V11; in yi the y is silent. Erhua [iəɻ] = V11+V7.",
            ),
            Final::Ia => m(
                &[V11I, V8A],
                &[V5Jqx, V8A],
                &[V11I, V8A, V7Zh],
                &[V5Jqx, V8A, V7Zh],
                "Omitted by the table. Medial i (V11) + a (V8); alone (ya) the glide y is Table I's V5.",
            ),
            Final::Io => m(
                NONE,
                &[V5Jqx, V9O],
                NONE,
                &[V5Jqx, V9O, V7Zh],
                "Only yo: glide y (V5) + o (V9).",
            ),
            Final::Ie => m(
                &[V11I, V10E],
                &[V5Jqx, V10E],
                &[V11I, V10E, V7Zh],
                &[V5Jqx, V10E, V7Zh],
                "Omitted by the table. Medial i (V11) + [ɛ] as e (V10); alone (ye) the glide y is V5.",
            ),
            Final::Iao => m(
                &[V11I, V8A, V9O],
                &[V5Jqx, V8A, V9O],
                &[V11I, V8A, V7Zh],
                &[V5Jqx, V8A, V7Zh],
                "Omitted by the table. i + ao would make four after an initial: the medial is dropped (biao = V1+V8+V9); alone, yao = V5+V8+V9.",
            ),
            Final::Iou => m(
                &[V13V],
                &[V5Jqx, V9O],
                &[V13V, V7Zh],
                &[V5Jqx, V9O, V7Zh],
                "Table I: iu is V13 (front tongue with rounding lips looks like ü). Alone, you spells the glide y (V5) + ou (V9).",
            ),
            Final::Ian => m(
                &[V11I, V8A],
                &[V5Jqx, V8A],
                &[V11I, V8A, V7Zh],
                &[V5Jqx, V8A, V7Zh],
                "Omitted by the table. Medial i (V11) + an (V8; the raised [ɛ] is steadier and more open than V14's closing). Alone, yan = V5+V8.",
            ),
            Final::In => m(
                &[V11I],
                &[V11I],
                &[V11I, V7Zh],
                &[V11I, V7Zh],
                "Table I: in is V11; in yin the y is silent. Erhua deletes the n: [iəɻ].",
            ),
            Final::Iang => m(
                &[V11I, V8A],
                &[V5Jqx, V8A],
                &[V11I, V8A, V7Zh],
                &[V5Jqx, V8A, V7Zh],
                "Omitted by the table. Medial i (V11) + ang (V8); alone, yang = V5+V8.",
            ),
            Final::Ing => m(
                &[V11I],
                &[V11I],
                &[V11I, V7Zh],
                &[V11I, V7Zh],
                "Table I: ing is V11; in ying the y is silent.",
            ),
            Final::Iong => m(
                &[V13V],
                &[V13V],
                &[V13V, V7Zh],
                &[V13V, V7Zh],
                "Table I: iong is V13 ([yʊŋ]); in yong the y only marks the rounded front onset.",
            ),
            Final::U => m(
                &[V12U],
                &[V12U],
                &[V12U, V7Zh],
                &[V12U, V7Zh],
                "Table I: u is V12; in wu the w is silent.",
            ),
            Final::Ua => m(
                &[V12U, V8A],
                &[V12U, V8A],
                &[V12U, V8A, V7Zh],
                &[V12U, V8A, V7Zh],
                "Table I lists ua under V8; the paper's gua = V4+V12+V8 makes it medial u (V12) + a. Alone, wa: the glide w is V12.",
            ),
            Final::Uo => m(
                &[V12U, V9O],
                &[V12U, V9O],
                &[V12U, V9O, V7Zh],
                &[V12U, V9O, V7Zh],
                "Table I lists uo under V9; the paper's zuo = V6+V12+V9 makes it medial u (V12) + o.",
            ),
            Final::Uai => m(
                &[V12U, V14Ai],
                &[V12U, V14Ai],
                &[V12U, V8A, V7Zh],
                &[V12U, V8A, V7Zh],
                "Omitted by the table. Medial u (V12) + ai (V14). Erhua deletes the coda i.",
            ),
            Final::Uei => m(
                &[V12U, V14Ai],
                &[V12U, V14Ai],
                &[V12U, V7Zh],
                &[V12U, V7Zh],
                "Table I lists ui under V14; as for ua and uo, the medial u is V12 first. Erhua [uəɻ] = V12+V7.",
            ),
            Final::Uan => m(
                &[V12U, V8A],
                &[V12U, V8A],
                &[V12U, V8A, V7Zh],
                &[V12U, V8A, V7Zh],
                "Omitted by the table. Medial u (V12) + an (V8).",
            ),
            Final::Uen => m(
                &[V12U, V10E],
                &[V12U, V10E],
                &[V12U, V7Zh],
                &[V12U, V7Zh],
                "Omitted by the table (un). Medial u (V12) + en (V10). Erhua [uəɻ] = V12+V7.",
            ),
            Final::Uang => m(
                &[V12U, V8A],
                &[V12U, V8A],
                &[V12U, V8A, V7Zh],
                &[V12U, V8A, V7Zh],
                "Omitted by the table. Medial u (V12) + ang (V8).",
            ),
            Final::Ueng => m(
                NONE,
                &[V12U, V10E],
                NONE,
                &[V12U, V7Zh],
                "Only weng: glide w (V12) + eng (V10).",
            ),
            Final::V => m(
                &[V13V],
                &[V13V],
                &[V13V, V7Zh],
                &[V13V, V7Zh],
                "Table I: ü (v) is V13; ju qu xu yu are ü. Erhua [yəɻ] = V13+V7.",
            ),
            Final::Ve => m(
                &[V13V],
                &[V13V],
                &[V13V, V7Zh],
                &[V13V, V7Zh],
                "Table I: ue is V13; the rounding of ü spans the final.",
            ),
            Final::Van => m(
                &[V13V, V8A],
                &[V13V, V8A],
                &[V13V, V8A, V7Zh],
                &[V13V, V8A, V7Zh],
                "Omitted by the table. ü (V13) + an (V8): the jaw visibly opens after the rounding.",
            ),
            Final::Vn => m(
                &[V13V],
                &[V13V],
                &[V13V, V7Zh],
                &[V13V, V7Zh],
                "Omitted by the table. [yn]: ü (V13), the nasal coda is invisible.",
            ),
            Final::M => m(
                &[V1Bpm],
                &[V1Bpm],
                NONE,
                NONE,
                "Syllabic m (呣): closed lips, V1; hm = V4+V1.",
            ),
            Final::N => m(
                NONE,
                &[V3D],
                NONE,
                NONE,
                "Syllabic n (嗯): a hum with the jaw nearly closed and the tongue hidden, V3.",
            ),
            Final::Ng => m(
                &[V3D],
                &[V3D],
                NONE,
                NONE,
                "Syllabic ng (嗯): looks like n from outside, V3; hng = V4+V3.",
            ),
        }
    }
}

impl fmt::Display for Final {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A toneless Mandarin syllable: an optional initial, a final, and whether it is rhotacized
/// (erhua, 儿化). Only combinations that are one of [`SYLLABLES`] (plus `r` where the final
/// allows it) can be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PlainSyllable {
    initial: Option<Initial>,
    final_: Final,
    erhua: bool,
}

impl PlainSyllable {
    /// Decomposes a toneless spelling (`zhuang`, `lv` or `lü`, `yue`, `nar`) into initial and
    /// final. Lower case only; an `r` after a syllable whose final allows it is erhua.
    pub fn parse(spelling: &str) -> Result<PlainSyllable, PhonologyError> {
        let normalized;
        let s = if spelling.contains('ü') {
            normalized = spelling.replace('ü', "v");
            normalized.as_str()
        } else {
            spelling
        };
        if is_syllable(s) {
            return Ok(decompose(s, false));
        }
        if let Some(base) = s.strip_suffix('r')
            && is_syllable(base)
        {
            let syllable = decompose(base, false);
            if !syllable.final_.has_erhua() {
                return Err(PhonologyError::NoErhua {
                    spelling: base.to_string(),
                    final_name: syllable.final_.name(),
                });
            }
            return Ok(PlainSyllable {
                erhua: true,
                ..syllable
            });
        }
        Err(PhonologyError::NotASyllable {
            spelling: spelling.to_string(),
        })
    }

    /// Builds a syllable from parts, if the combination is a Mandarin syllable.
    pub fn new(
        initial: Option<Initial>,
        final_: Final,
        erhua: bool,
    ) -> Result<PlainSyllable, PhonologyError> {
        let candidate = PlainSyllable {
            initial,
            final_,
            erhua: false,
        };
        let spelling = candidate.spelling();
        if spelling.is_empty() || !is_syllable(&spelling) {
            return Err(PhonologyError::NotASyllable { spelling });
        }
        // The spelling is valid, but must also decompose back to these parts (it does for
        // every valid spelling; this guards the rules against each other).
        if decompose(&spelling, false) != candidate {
            return Err(PhonologyError::NotASyllable { spelling });
        }
        if erhua {
            candidate.with_erhua()
        } else {
            Ok(candidate)
        }
    }

    /// The same syllable with erhua, or an error if its final has no rhotic form.
    pub fn with_erhua(self) -> Result<PlainSyllable, PhonologyError> {
        if self.final_.has_erhua() {
            Ok(PlainSyllable {
                erhua: true,
                ..self
            })
        } else {
            Err(PhonologyError::NoErhua {
                spelling: self.base_spelling(),
                final_name: self.final_.name(),
            })
        }
    }

    /// The initial; `None` for a zero-initial syllable (including y/w spellings).
    pub const fn initial(&self) -> Option<Initial> {
        self.initial
    }

    /// The final.
    pub const fn final_(&self) -> Final {
        self.final_
    }

    /// True for a rhotacized (erhua) syllable.
    pub const fn is_erhua(&self) -> bool {
        self.erhua
    }

    /// The spelling without the erhua `r`.
    fn base_spelling(&self) -> String {
        match self.initial {
            Some(initial) => {
                let mut s = String::from(initial.spelling());
                s.push_str(self.final_.spelling_after(initial));
                s
            }
            None => self
                .final_
                .zero_initial_spelling()
                .unwrap_or_default()
                .to_string(),
        }
    }

    /// The pinyin spelling, toneless, ü as `v`, erhua as a final `r` (`nar`).
    pub fn spelling(&self) -> String {
        let mut s = self.base_spelling();
        if self.erhua {
            s.push('r');
        }
        s
    }

    /// The spelling with a tone digit at the end (`nar3`), or without one for `None`.
    pub fn pinyin(&self, tone: Option<Tone>) -> String {
        let mut s = self.spelling();
        if let Some(tone) = tone {
            s.push(tone.digit());
        }
        s
    }

    /// The initial as written: the initial's spelling, `y` or `w` for those spellings of a
    /// zero-initial syllable (`ya`, `wu`, `yu`), `""` otherwise (`a`, `er`, `m`).
    pub fn initial_spelling(&self) -> &'static str {
        match self.initial {
            Some(initial) => initial.spelling(),
            None => match self.final_.zero_initial_spelling() {
                Some(s) if s.starts_with('y') => "y",
                Some(s) if s.starts_with('w') => "w",
                _ => "",
            },
        }
    }

    /// The final as written after [`initial_spelling`](Self::initial_spelling), erhua `r`
    /// included: `uang`, `i` (yi, zhi), `u` (ju, wu, yu), `ue` (yue), `v` (lv), `ar` (nar).
    /// `initial_spelling() + final_spelling()` is always [`spelling`](Self::spelling).
    pub fn final_spelling(&self) -> String {
        let spelling = self.spelling();
        let initial = self.initial_spelling();
        spelling
            .get(initial.len()..)
            .map(str::to_string)
            .unwrap_or_default()
    }

    /// The 1–3 visemes the syllable is articulated with, in order (see the module
    /// documentation for the rules).
    pub fn visemes(&self) -> Vec<VisemeId> {
        let mapping = self.final_.mapping();
        let mut visemes = Vec::with_capacity(4);
        match self.initial {
            Some(initial) => {
                visemes.push(initial.viseme());
                visemes.extend_from_slice(if self.erhua {
                    mapping.erhua_after_initial
                } else {
                    mapping.after_initial
                });
            }
            None => visemes.extend_from_slice(if self.erhua {
                mapping.erhua_zero_initial
            } else {
                mapping.zero_initial
            }),
        }
        visemes.dedup();
        // Rule 10: drop the medial right after the initial while there are more than three.
        while visemes.len() > 3 {
            visemes.remove(1);
        }
        visemes.dedup();
        visemes
    }
}

impl fmt::Display for PlainSyllable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.spelling())
    }
}

/// Decomposes a valid base spelling (one of [`SYLLABLES`]).
fn decompose(s: &str, erhua: bool) -> PlainSyllable {
    let zero = |final_| PlainSyllable {
        initial: None,
        final_,
        erhua,
    };
    // Syllabic nasals and the interjections hm, hng.
    match s {
        "m" => return zero(Final::M),
        "n" => return zero(Final::N),
        "ng" => return zero(Final::Ng),
        _ => {}
    }
    if let Some(rest) = s.strip_prefix('y') {
        return zero(match rest {
            "i" => Final::I,
            "a" => Final::Ia,
            "o" => Final::Io,
            "e" => Final::Ie,
            "ao" => Final::Iao,
            "ou" => Final::Iou,
            "an" => Final::Ian,
            "in" => Final::In,
            "ang" => Final::Iang,
            "ing" => Final::Ing,
            "ong" => Final::Iong,
            "u" => Final::V,
            "ue" => Final::Ve,
            "uan" => Final::Van,
            _ => Final::Vn, // "un", the last y spelling in SYLLABLES
        });
    }
    if let Some(rest) = s.strip_prefix('w') {
        return zero(match rest {
            "u" => Final::U,
            "a" => Final::Ua,
            "o" => Final::Uo,
            "ai" => Final::Uai,
            "ei" => Final::Uei,
            "an" => Final::Uan,
            "en" => Final::Uen,
            "ang" => Final::Uang,
            "eng" => Final::Ueng,
            _ => Final::Ong, // "ong" (wong)
        });
    }
    let initial_len = if s.len() >= 2 && matches!(s.get(..2), Some("zh" | "ch" | "sh")) {
        2
    } else {
        usize::from(s.starts_with(|c: char| "bpmfdtnlgkhjqxrzcs".contains(c)))
    };
    let (Some(head), Some(rest)) = (s.get(..initial_len), s.get(initial_len..)) else {
        return zero(Final::A);
    };
    let Some(initial) = Initial::from_spelling(head) else {
        return zero(final_by_name(rest).unwrap_or(Final::A));
    };
    let final_ = match rest {
        "i" => match initial {
            Initial::Z | Initial::C | Initial::S => Final::ApicalFront,
            Initial::Zh | Initial::Ch | Initial::Sh | Initial::R => Final::ApicalBack,
            _ => Final::I,
        },
        "u" if initial.is_palatal() => Final::V,
        "ue" | "ve" => Final::Ve,
        "v" => Final::V,
        "uan" if initial.is_palatal() => Final::Van,
        "un" if initial.is_palatal() => Final::Vn,
        "un" => Final::Uen,
        "iu" => Final::Iou,
        "ui" => Final::Uei,
        other => final_by_name(other).unwrap_or(Final::A),
    };
    PlainSyllable {
        initial: Some(initial),
        final_,
        erhua,
    }
}

fn final_by_name(name: &str) -> Option<Final> {
    Final::ALL.into_iter().find(|f| f.name() == name)
}

/// The visemes of a toneless spelling (`gua` → V4_GKH V12_U V8_A); see
/// [`PlainSyllable::visemes`].
pub fn visemes(spelling: &str) -> Result<Vec<VisemeId>, PhonologyError> {
    PlainSyllable::parse(spelling).map(|s| s.visemes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(spelling: &str, expected: &[VisemeId]) {
        assert_eq!(visemes(spelling).unwrap(), expected, "{spelling}");
    }

    #[test]
    fn paper_examples() {
        check("ba", &[V1Bpm, V8A]);
        check("gua", &[V4Gkh, V12U, V8A]);
        check("zuo", &[V6Zcs, V12U, V9O]);
        check("a", &[V8A]);
        check("ei", &[V14Ai]);
    }

    #[test]
    fn decisions() {
        check("shi", &[V7Zh]);
        check("zi", &[V6Zcs]);
        check("yi", &[V11I]);
        check("ya", &[V5Jqx, V8A]);
        check("wu", &[V12U]);
        check("yu", &[V13V]);
        check("ju", &[V5Jqx, V13V]);
        check("lv", &[V3D, V13V]);
        check("jiao", &[V5Jqx, V8A, V9O]);
        check("yao", &[V5Jqx, V8A, V9O]);
        check("liu", &[V3D, V13V]);
        check("you", &[V5Jqx, V9O]);
        check("gui", &[V4Gkh, V12U, V14Ai]);
        check("hng", &[V4Gkh, V3D]);
        check("er", &[V7Zh]);
        check("nar", &[V3D, V8A, V7Zh]);
        check("dianr", &[V3D, V8A, V7Zh]);
        check("huir", &[V4Gkh, V12U, V7Zh]);
        check("shir", &[V7Zh]);
        check("zher", &[V7Zh, V10E, V7Zh]);
        check("wanr", &[V12U, V8A, V7Zh]);
    }

    #[test]
    fn spellings_of_parts() {
        let s = PlainSyllable::parse("yue").unwrap();
        assert_eq!((s.initial(), s.final_()), (None, Final::Ve));
        assert_eq!(
            (s.initial_spelling(), s.final_spelling().as_str()),
            ("y", "ue")
        );
        let s = PlainSyllable::parse("lü").unwrap();
        assert_eq!(s.spelling(), "lv");
        assert_eq!(s.final_spelling(), "v");
        let s = PlainSyllable::parse("dianr").unwrap();
        assert_eq!(
            (s.initial_spelling(), s.final_spelling().as_str()),
            ("d", "ianr")
        );
        assert_eq!(s.pinyin(Some(Tone::Third)), "dianr3");
        assert_eq!(
            PlainSyllable::new(Some(Initial::J), Final::V, false)
                .unwrap()
                .spelling(),
            "ju"
        );
        assert!(PlainSyllable::new(Some(Initial::B), Final::V, false).is_err());
        assert!(PlainSyllable::new(Some(Initial::Z), Final::I, false).is_err());
    }

    #[test]
    fn bad_spellings() {
        assert!(matches!(
            PlainSyllable::parse("xyz"),
            Err(PhonologyError::NotASyllable { .. })
        ));
        assert!(matches!(
            PlainSyllable::parse("err"),
            Err(PhonologyError::NoErhua { .. })
        ));
        assert!(PlainSyllable::parse("").is_err());
        assert!(PlainSyllable::parse("r").is_err());
        assert!(PlainSyllable::parse("Ba").is_err());
    }

    #[test]
    fn inventory_is_sorted_and_unique() {
        assert!(SYLLABLES.windows(2).all(|w| w[0] < w[1]));
    }
}
