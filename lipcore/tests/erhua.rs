//! 儿 at the start of a word, or in a noun compound, keeps its syllable ér (issue 11: 自闭症儿童
//! read 症儿=zhengr4, a syllable lost); erhua only in the erhua words.

use lipcore::text::{TextConfig, read};

/// The pinyin of the syllables of `text`, space-separated, and the syllable count.
fn pinyin(text: &str) -> String {
    let t = read(text, &TextConfig::default()).unwrap_or_else(|e| panic!("{text}: {e}"));
    t.syllables()
        .map(|s| s.pinyin.clone())
        .collect::<Vec<_>>()
        .join(" ")
}

#[test]
fn er_that_begins_a_word_or_means_child_is_a_syllable() {
    // (text, the 儿 word in it): each 儿 must be read er2, one syllable per character.
    let cases = [
        ("自闭症儿童", "儿童"),
        ("关心留守儿童的成长", "儿童"),
        ("他有两个儿子", "儿子"),
        ("她是儿科医生", "儿科"),
        ("孩子们在唱儿歌", "儿歌"),
        ("每天送孩子去幼儿园", "幼儿园"),
        ("好男儿志在四方", "男儿"),
        ("婴儿在睡觉", "婴儿"),
        ("体育健儿为国争光", "健儿"),
        ("儿童节快乐", "儿童"),
        ("联合国儿童权利委员会", "儿童"),
        ("在笛卡儿坐标系中", "笛卡儿"),
    ];
    for (text, word) in cases {
        let got = pinyin(text);
        let syllables = got.split(' ').count();
        assert_eq!(
            syllables,
            text.chars().count(),
            "{text} ({word}): a syllable was swallowed: {got}"
        );
        assert!(got.contains("er2"), "{text} ({word}): {got}");
    }
}

#[test]
fn erhua_words_merge() {
    for (text, expected) in [
        ("这儿", "zher4"),
        ("你去哪儿", "ni3 qu4 nar3"),
        ("等一会儿", "deng3 yi2 huir4"),
        ("快一点儿", "kuai4 yi4 dianr3"),
        ("小孩儿", "xiao3 hair2"),
        ("花儿开了", "huar1 kai1 le5"),
    ] {
        assert_eq!(pinyin(text), expected, "{text}");
    }
}

#[test]
fn erhua_off_keeps_every_er() {
    let config = TextConfig {
        erhua: false,
        ..TextConfig::default()
    };
    let t = read("这儿一会儿", &config).unwrap();
    let got: Vec<_> = t.syllables().map(|s| s.pinyin.as_str()).collect();
    // The dictionary reads 一会儿 with a neutral er5.
    assert_eq!(got, ["zhe4", "er2", "yi2", "hui4", "er5"]);
}

/// The per-character override `行(hang2)`: the reading written after a character is read.
#[test]
fn a_reading_in_brackets_after_a_character_overrides_it() {
    assert_eq!(pinyin("银行(hang2)"), "yin2 hang2");
    assert_eq!(pinyin("他在银行(xing2)"), "ta1 zai4 yin2 xing2");
    assert_eq!(pinyin("重（chong2）新开始"), "chong2 xin1 kai1 shi3");
    assert_eq!(pinyin("绿(lu:4)色"), "lv4 se4");
    // Not a reading: no override. 行 keeps its own reading and the letters in the brackets are
    // read as the Latin text they are (no Latin span is skipped): `xyz` by spelling rules, with a
    // diagnostic saying so; `hang` (no tone) as the English word.
    let syllables = |text: &str| -> Vec<(String, String)> {
        read(text, &TextConfig::default())
            .unwrap()
            .syllables()
            .map(|s| (s.text.clone(), s.pinyin.clone()))
            .collect()
    };
    for text in ["行(xyz)", "行(hang)"] {
        let got = syllables(text);
        assert_eq!(got.len(), 2, "{text}: {got:?}");
        assert_eq!(got[0], ("行".to_string(), "xing2".to_string()), "{text}");
    }
    let t = read("行(xyz)", &TextConfig::default()).unwrap();
    assert_eq!(t.diagnostics.len(), 1);
    assert!(t.diagnostics[0].message.contains("spelling rules"));
}
