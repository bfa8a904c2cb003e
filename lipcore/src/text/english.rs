//! English words inside Mandarin text: pronunciation (dictionary, else spelling rules) →
//! syllables → the 14 visemes.
//!
//! # Pronunciation
//! Words are looked up, lower-cased, in an embedded subset of the CMU Pronouncing Dictionary
//! (117,392 words: a–z only, first pronunciation, stress dropped; built by
//! `tools/english-dict/build.py`, which documents the source and format; licence in
//! `english/CMUDICT-LICENSE`). A word the dictionary lacks is read by [`spelling_rules`]: a
//! small longest-match table of English grapheme → phone rules (`tch` → CH, `ph` → F, `ee` →
//! IY, a final silent `e`, …), good enough for the visemes, which is all lipcore needs.
//!
//! # Syllables
//! Each vowel phone is a syllable nucleus. Consonants before the first vowel are its onset and
//! after the last its coda; between two vowels one consonant starts the next syllable, and of
//! two or more the last one does — the last two when they make an English onset cluster (a
//! stop or f/θ + r/l/w, or s + p/t/k/m/n/l/w). `apple` AE P . AH L is two syllables, `iPhone`
//! AY . F OW N two, `WiFi` W AY . F AY two.
//!
//! # Visemes (the table, English phones → the nearest Mandarin visemes)
//! | phones | viseme | why |
//! |---|---|---|
//! | P B M | V1_BPM | lips closed, as b p m |
//! | F V | V2_F | lower lip to upper teeth, as f |
//! | TH DH | V3_D | tongue tip at the teeth, lips neutral and slightly open: nearest d t |
//! | T D N L | V3_D | as d t n l |
//! | K G NG HH | V4_GKH | as g k h (back, lips neutral) |
//! | S Z | V6_ZCS | as z c s (spread, teeth close) |
//! | SH ZH CH JH R | V7_ZH | rounded, protruded post-alveolars, as zh ch sh r |
//! | W | V12_U | rounded glide, as the w of wa |
//! | Y | V5_JQX | the palatal glide, as the y of ya (phonology rule 3) |
//! | AA AE | V8_A | open jaw |
//! | AH EH | V10_E | mid, neutral lips (as e, en) |
//! | AO OW | V9_O | rounded mid-back (as o, ou) |
//! | AW | V8_A V9_O | open then rounding, as ao |
//! | AY EY | V14_AI | the closing diphthongs ai/ei |
//! | OY | V9_O V14_AI | rounded then closing |
//! | ER | V7_ZH | r-coloured, as er |
//! | IH IY | V11_I | spread, as i |
//! | UH UW | V12_U | rounded, as u |
//!
//! A syllable has 1–3 visemes, like a Mandarin one: its onset's most visible consonant (lips
//! closed > lip-teeth > rounding > protrusion > the rest, so `play` is V1 and `tree` V7 — the
//! order the lips show them), the nucleus (1 or 2), and its coda's viseme when that is a
//! labial (V1, V2), whose closure is visible; other codas, like Mandarin n and ng, close
//! nothing the camera sees. Four are cut to three by dropping the diphthong's second part.
//! Consecutive repeats merge.

use std::sync::OnceLock;

use crate::viseme::VisemeId::{
    self, V1Bpm, V2F, V3D, V4Gkh, V5Jqx, V6Zcs, V7Zh, V8A, V9O, V10E, V11I, V12U, V14Ai,
};

/// An English phone (CMUdict's ARPAbet, without stress).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Phone(u8);

/// The ARPAbet names, in the dictionary's code order.
const PHONES: [&str; 39] = [
    "AA", "AE", "AH", "AO", "AW", "AY", "B", "CH", "D", "DH", "EH", "ER", "EY", "F", "G", "HH",
    "IH", "IY", "JH", "K", "L", "M", "N", "NG", "OW", "OY", "P", "R", "S", "SH", "T", "TH", "UH",
    "UW", "V", "W", "Y", "Z", "ZH",
];

/// The one-character codes of the dictionary file, index = phone.
const PHONE_CODES: &[u8; 39] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZ!#$%&()*+,-./";

impl Phone {
    /// The phone with ARPAbet name `name` (upper case, no stress).
    pub fn from_name(name: &str) -> Option<Phone> {
        PHONES
            .iter()
            .position(|&p| p == name)
            .and_then(|i| u8::try_from(i).ok())
            .map(Phone)
    }

    /// The ARPAbet name.
    pub fn name(self) -> &'static str {
        PHONES.get(usize::from(self.0)).copied().unwrap_or("AH")
    }

    fn from_code(code: u8) -> Option<Phone> {
        match code {
            b'A'..=b'Z' => Some(Phone(code - b'A')),
            _ => PHONE_CODES
                .iter()
                .position(|&c| c == code)
                .and_then(|i| u8::try_from(i).ok())
                .map(Phone),
        }
    }

    /// True for a vowel (a syllable nucleus).
    pub fn is_vowel(self) -> bool {
        matches!(
            self.name(),
            "AA" | "AE"
                | "AH"
                | "AO"
                | "AW"
                | "AY"
                | "EH"
                | "ER"
                | "EY"
                | "IH"
                | "IY"
                | "OW"
                | "OY"
                | "UH"
                | "UW"
        )
    }

    /// The phone's visemes by the module's table (two for the diphthongs AW and OY).
    pub fn visemes(self) -> &'static [VisemeId] {
        match self.name() {
            "P" | "B" | "M" => &[V1Bpm],
            "F" | "V" => &[V2F],
            "TH" | "DH" | "T" | "D" | "N" | "L" => &[V3D],
            "K" | "G" | "NG" | "HH" => &[V4Gkh],
            "S" | "Z" => &[V6Zcs],
            "SH" | "ZH" | "CH" | "JH" | "R" | "ER" => &[V7Zh],
            "W" | "UH" | "UW" => &[V12U],
            "Y" => &[V5Jqx],
            "AA" | "AE" => &[V8A],
            "AH" | "EH" => &[V10E],
            "AO" | "OW" => &[V9O],
            "AW" => &[V8A, V9O],
            "AY" | "EY" => &[V14Ai],
            "OY" => &[V9O, V14Ai],
            _ => &[V11I], // IH IY
        }
    }
}

/// Visibility rank of an onset consonant's viseme (lower shows more).
fn visibility(v: VisemeId) -> u8 {
    match v {
        V1Bpm => 0,
        V2F => 1,
        V12U => 2,
        V7Zh => 3,
        V6Zcs => 4,
        V5Jqx => 5,
        V3D => 6,
        _ => 7,
    }
}

/// One English syllable: its phones (onset, nucleus, coda) and where the nucleus is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EnglishSyllable {
    /// The phones in order.
    pub phones: Vec<Phone>,
    /// Index of the vowel in `phones`.
    pub nucleus: usize,
}

impl EnglishSyllable {
    /// The phones, lower-case ARPAbet joined (`fown` for F OW N).
    pub fn spelling(&self) -> String {
        self.phones
            .iter()
            .map(|p| p.name().to_lowercase())
            .collect()
    }

    /// The onset, lower-case ARPAbet joined (`f`), and the rest (`own`).
    pub fn onset_and_rest(&self) -> (String, String) {
        let join =
            |ps: &[Phone]| -> String { ps.iter().map(|p| p.name().to_lowercase()).collect() };
        let (onset, rest) = self.phones.split_at(self.nucleus.min(self.phones.len()));
        (join(onset), join(rest))
    }

    /// The syllable's 1–3 visemes (rules in the module documentation).
    pub fn visemes(&self) -> Vec<VisemeId> {
        let (onset, rest) = self.phones.split_at(self.nucleus.min(self.phones.len()));
        let onset_viseme = onset
            .iter()
            .flat_map(|p| p.visemes().iter().copied())
            .min_by_key(|&v| visibility(v));
        let mut nucleus: Vec<VisemeId> = rest.first().map_or(&[][..], |p| p.visemes()).to_vec();
        let coda = rest
            .get(1..)
            .unwrap_or_default()
            .iter()
            .flat_map(|p| p.visemes().iter().copied())
            .find(|&v| matches!(v, V1Bpm | V2F));
        let mut out = Vec::with_capacity(4);
        out.extend(onset_viseme);
        if onset_viseme.is_some() && coda.is_some() && nucleus.len() > 1 {
            nucleus.truncate(1);
        }
        out.extend(nucleus);
        out.extend(coda);
        out.dedup();
        if out.is_empty() {
            out.push(V10E);
        }
        out.truncate(3);
        out
    }
}

/// Divides phones into syllables (the module's rule). A word without a vowel phone is one
/// syllable around a schwa-less nucleus: its consonants with the last as the nucleus.
pub fn syllabify(phones: &[Phone]) -> Vec<EnglishSyllable> {
    let vowels: Vec<usize> = (0..phones.len())
        .filter(|&i| phones.get(i).is_some_and(|p| p.is_vowel()))
        .collect();
    if vowels.is_empty() {
        return if phones.is_empty() {
            Vec::new()
        } else {
            vec![EnglishSyllable {
                phones: phones.to_vec(),
                nucleus: phones.len() - 1,
            }]
        };
    }
    // Start of each syllable.
    let mut starts = vec![0usize];
    for pair in vowels.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let between = b - a - 1;
        let start = match between {
            0 => b,
            1 => b - 1,
            _ => {
                let c1 = phones.get(b - 2).map(|p| p.name()).unwrap_or("");
                let c2 = phones.get(b - 1).map(|p| p.name()).unwrap_or("");
                if is_onset_cluster(c1, c2) {
                    b - 2
                } else {
                    b - 1
                }
            }
        };
        starts.push(start);
    }
    let mut out = Vec::with_capacity(starts.len());
    for (k, &start) in starts.iter().enumerate() {
        let end = starts.get(k + 1).copied().unwrap_or(phones.len());
        let nucleus = vowels
            .get(k)
            .copied()
            .unwrap_or(start)
            .saturating_sub(start);
        out.push(EnglishSyllable {
            phones: phones.get(start..end).unwrap_or_default().to_vec(),
            nucleus,
        });
    }
    out
}

fn is_onset_cluster(c1: &str, c2: &str) -> bool {
    let stop_like = matches!(c1, "P" | "B" | "T" | "D" | "K" | "G" | "F" | "TH");
    (stop_like && matches!(c2, "R" | "L" | "W") && !(matches!(c1, "T" | "D" | "TH") && c2 == "L"))
        || (c1 == "S" && matches!(c2, "P" | "T" | "K" | "M" | "N" | "L" | "W"))
}

/// The embedded dictionary, decoded once: words (sorted, concatenated, with their end
/// offsets) and their phones (concatenated, with end offsets). Two allocations each, so
/// decoding takes milliseconds.
struct Dictionary {
    letters: String,
    word_ends: Vec<u32>,
    phones: Vec<Phone>,
    phone_ends: Vec<u32>,
}

impl Dictionary {
    fn len(&self) -> usize {
        self.word_ends.len()
    }

    fn range(ends: &[u32], i: usize) -> std::ops::Range<usize> {
        let start = i
            .checked_sub(1)
            .and_then(|j| ends.get(j))
            .map_or(0, |&e| e as usize);
        let end = ends.get(i).map_or(start, |&e| e as usize);
        start..end
    }

    fn word(&self, i: usize) -> &str {
        self.letters
            .get(Self::range(&self.word_ends, i))
            .unwrap_or_default()
    }

    fn phones(&self, i: usize) -> &[Phone] {
        self.phones
            .get(Self::range(&self.phone_ends, i))
            .unwrap_or_default()
    }
}

static DICTIONARY_TEXT: &str = include_str!("english/cmudict.txt");

fn dictionary() -> &'static Dictionary {
    static DICT: OnceLock<Dictionary> = OnceLock::new();
    DICT.get_or_init(|| {
        let mut dict = Dictionary {
            letters: String::with_capacity(1_100_000),
            word_ends: Vec::with_capacity(120_000),
            phones: Vec::with_capacity(800_000),
            phone_ends: Vec::with_capacity(120_000),
        };
        let mut prev_start = 0usize;
        for line in DICTIONARY_TEXT.lines() {
            let bytes = line.as_bytes();
            // An empty line holds no word.
            let Some((&p, rest)) = bytes.split_first() else {
                continue;
            };
            let prev_len = dict.letters.len() - prev_start;
            let shared = usize::from(p.saturating_sub(b'0')).min(prev_len);
            let split = rest
                .iter()
                .position(|b| !b.is_ascii_lowercase())
                .unwrap_or(rest.len());
            let (suffix, codes) = rest.split_at(split);
            let start = dict.letters.len();
            let shared_range = prev_start..prev_start + shared;
            dict.letters.extend_from_within(shared_range);
            dict.letters
                .push_str(std::str::from_utf8(suffix).unwrap_or_default());
            dict.phones
                .extend(codes.iter().filter_map(|&c| Phone::from_code(c)));
            dict.word_ends
                .push(u32::try_from(dict.letters.len()).unwrap_or(u32::MAX));
            dict.phone_ends
                .push(u32::try_from(dict.phones.len()).unwrap_or(u32::MAX));
            prev_start = start;
        }
        dict
    })
}

/// The dictionary pronunciation of `word` (any case), if it has one.
pub fn lookup(word: &str) -> Option<&'static [Phone]> {
    let lower = word.to_ascii_lowercase();
    let dict = dictionary();
    let (mut lo, mut hi) = (0, dict.len());
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        match dict.word(mid).cmp(lower.as_str()) {
            std::cmp::Ordering::Less => lo = mid + 1,
            std::cmp::Ordering::Greater => hi = mid,
            std::cmp::Ordering::Equal => return Some(dict.phones(mid)),
        }
    }
    None
}

/// True if `phones` is `word` spelled out by English letter names (CMUdict spells acronyms:
/// `usb` Y UW EH S B IY).
pub fn is_spelled(word: &str, phones: &[Phone]) -> bool {
    const NAMES: [&str; 26] = [
        "EY",
        "B IY",
        "S IY",
        "D IY",
        "IY",
        "EH F",
        "JH IY",
        "EY CH",
        "AY",
        "JH EY",
        "K EY",
        "EH L",
        "EH M",
        "EH N",
        "OW",
        "P IY",
        "K Y UW",
        "AA R",
        "EH S",
        "T IY",
        "Y UW",
        "V IY",
        "D AH B AH L Y UW",
        "EH K S",
        "W AY",
        "Z IY",
    ];
    let mut spelled = Vec::with_capacity(phones.len());
    for c in word.bytes() {
        let Some(name) = c
            .to_ascii_lowercase()
            .checked_sub(b'a')
            .and_then(|k| NAMES.get(usize::from(k)))
        else {
            return false;
        };
        spelled.extend(name.split(' ').filter_map(Phone::from_name));
    }
    spelled == phones
}

/// Letter-to-sound rules for a word the dictionary lacks (lower-case a–z): longest match
/// first, left to right. A final `e` after a consonant is silent when the word has another
/// vowel letter (`cake`); `y` is a consonant before a vowel letter and the vowel IY or AY
/// otherwise.
pub fn spelling_rules(word: &str) -> Vec<Phone> {
    const RULES: &[(&str, &[&str])] = &[
        ("tch", &["CH"]),
        ("sch", &["S", "K"]),
        ("igh", &["AY"]),
        ("ough", &["AO"]),
        ("tion", &["SH", "AH", "N"]),
        ("sion", &["ZH", "AH", "N"]),
        ("ch", &["CH"]),
        ("sh", &["SH"]),
        ("th", &["TH"]),
        ("ph", &["F"]),
        ("wh", &["W"]),
        ("ck", &["K"]),
        ("ng", &["NG"]),
        ("qu", &["K", "W"]),
        ("gh", &[]),
        ("kn", &["N"]),
        ("wr", &["R"]),
        ("ee", &["IY"]),
        ("ea", &["IY"]),
        ("ie", &["IY"]),
        ("oo", &["UW"]),
        ("ou", &["AW"]),
        ("ow", &["OW"]),
        ("oa", &["OW"]),
        ("oi", &["OY"]),
        ("oy", &["OY"]),
        ("ai", &["EY"]),
        ("ay", &["EY"]),
        ("ei", &["EY"]),
        ("ey", &["EY"]),
        ("au", &["AO"]),
        ("aw", &["AO"]),
        ("ew", &["Y", "UW"]),
        ("ue", &["UW"]),
        ("ar", &["AA", "R"]),
        ("er", &["ER"]),
        ("ir", &["ER"]),
        ("ur", &["ER"]),
        ("or", &["AO", "R"]),
        ("a", &["AE"]),
        ("e", &["EH"]),
        ("i", &["IH"]),
        ("o", &["AA"]),
        ("u", &["AH"]),
        ("b", &["B"]),
        ("c", &["K"]),
        ("d", &["D"]),
        ("f", &["F"]),
        ("g", &["G"]),
        ("h", &["HH"]),
        ("j", &["JH"]),
        ("k", &["K"]),
        ("l", &["L"]),
        ("m", &["M"]),
        ("n", &["N"]),
        ("p", &["P"]),
        ("q", &["K"]),
        ("r", &["R"]),
        ("s", &["S"]),
        ("t", &["T"]),
        ("v", &["V"]),
        ("w", &["W"]),
        ("x", &["K", "S"]),
        ("z", &["Z"]),
    ];
    let lower = word.to_ascii_lowercase();
    let b = lower.as_bytes();
    let is_vowel_letter = |c: u8| matches!(c, b'a' | b'e' | b'i' | b'o' | b'u');
    let vowel_letters = b
        .iter()
        .filter(|&&c| is_vowel_letter(c) || c == b'y')
        .count();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let rest = lower.get(i..).unwrap_or_default();
        let at = |k: usize| b.get(k).copied();
        // Silent final e after a consonant.
        if rest == "e"
            && i > 0
            && at(i - 1).is_some_and(|c| !is_vowel_letter(c))
            && vowel_letters > 1
        {
            break;
        }
        if at(i) == Some(b'y') {
            let before_vowel = at(i + 1).is_some_and(is_vowel_letter);
            let name = if before_vowel {
                "Y"
            } else if i + 1 == b.len() && vowel_letters == 1 {
                "AY" // my, by, fly
            } else if i == 0 {
                "Y"
            } else {
                "IY"
            };
            out.extend(Phone::from_name(name));
            i += 1;
            continue;
        }
        // c and g before e i y are soft.
        if at(i) == Some(b'c') && at(i + 1).is_some_and(|c| matches!(c, b'e' | b'i' | b'y')) {
            out.extend(Phone::from_name("S"));
            i += 1;
            continue;
        }
        let Some((pattern, phones)) = RULES.iter().find(|(p, _)| rest.starts_with(p)) else {
            i += 1; // Not a letter a–z: nothing to say.
            continue;
        };
        out.extend(phones.iter().filter_map(|n| Phone::from_name(n)));
        i += pattern.len();
    }
    // Doubled consonant letters give one phone.
    out.dedup_by(|a, b| a == b && !a.is_vowel());
    out
}

/// True if the letters `word` (a–z, any case) look pronounceable as an English word rather
/// than a string of letters: at least one vowel letter (or y), at most 3 consonant letters in
/// a row inside the word, at most 2 at its start (other than s + 2), and not one letter.
pub fn pronounceable(word: &str) -> bool {
    let lower = word.to_ascii_lowercase();
    let b = lower.as_bytes();
    if b.len() < 2 {
        return false;
    }
    let is_vowel = |c: u8| matches!(c, b'a' | b'e' | b'i' | b'o' | b'u' | b'y');
    if !b.iter().any(|&c| is_vowel(c)) {
        return false;
    }
    let lead = b.iter().take_while(|&&c| !is_vowel(c)).count();
    if lead > 3 || (lead == 3 && b.first() != Some(&b's')) {
        return false;
    }
    let mut run = 0;
    for &c in b {
        run = if is_vowel(c) { 0 } else { run + 1 };
        if run > 3 {
            return false;
        }
    }
    // A word needs vowels between its consonants, not only at one end (`ktv` is caught above,
    // `pdfa` here).
    let trail = b.iter().rev().take_while(|&&c| !is_vowel(c)).count();
    trail <= 3
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(ps: &[Phone]) -> String {
        ps.iter().map(|p| p.name()).collect::<Vec<_>>().join(" ")
    }

    #[test]
    fn dictionary_lookup() {
        assert_eq!(names(lookup("WiFi").unwrap()), "W AY F AY");
        assert_eq!(names(lookup("iphone").unwrap()), "AY F OW N");
        assert_eq!(names(lookup("a").unwrap()), "AH");
        assert!(lookup("wechat").is_none());
        assert!(lookup("zzzzzzz").is_none());
        let dict = dictionary();
        assert!((1..dict.len()).all(|i| dict.word(i - 1) < dict.word(i)));
        assert!(dict.len() > 100_000);
        assert_eq!(dict.word(0), "a");
    }

    #[test]
    fn syllables() {
        let s = |w: &str| {
            syllabify(lookup(w).unwrap())
                .iter()
                .map(EnglishSyllable::spelling)
                .collect::<Vec<_>>()
                .join(".")
        };
        assert_eq!(s("wifi"), "way.fay");
        assert_eq!(s("iphone"), "ay.fown");
        assert_eq!(s("apple"), "ae.pahl");
        assert_eq!(s("hello"), "hhah.low");
        assert_eq!(s("android"), "aen.droyd");
        assert_eq!(s("extra"), "ehks.trah");
    }

    #[test]
    fn visemes() {
        let v = |w: &str| -> Vec<Vec<VisemeId>> {
            syllabify(lookup(w).unwrap())
                .iter()
                .map(EnglishSyllable::visemes)
                .collect()
        };
        assert_eq!(v("wifi"), [vec![V12U, V14Ai], vec![V2F, V14Ai]]);
        assert_eq!(v("the"), [vec![V3D, V10E]]);
        assert_eq!(v("map"), [vec![V1Bpm, V8A, V1Bpm]]);
        assert_eq!(v("play"), [vec![V1Bpm, V14Ai]]);
        for w in ["strengths", "out", "boy", "cow", "a", "hmm"] {
            for s in v(w) {
                assert!((1..=3).contains(&s.len()), "{w}: {s:?}");
            }
        }
    }

    #[test]
    fn rules() {
        assert_eq!(names(&spelling_rules("wechat")), "W EH CH AE T");
        assert_eq!(names(&spelling_rules("cake")), "K AE K");
        assert_eq!(names(&spelling_rules("tiktok")), "T IH K T AA K");
        assert!(pronounceable("nasa"));
        assert!(!pronounceable("http"));
        assert!(!pronounceable("ktv"));
        assert!(!pronounceable("x"));
    }
}
