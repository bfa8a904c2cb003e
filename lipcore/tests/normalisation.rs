//! Issue 19: text normalisation and Latin text on the development set
//! (`tests/data/normalisation.tsv`, sources in its header), and the rules one by one.

use lipcore::syllable::{Lang, Transcript};
use lipcore::text::{TextConfig, read};

/// The toneless pinyin of a transcript's syllables, space-separated.
fn toneless(t: &Transcript) -> String {
    t.syllables()
        .map(|s| s.pinyin.trim_end_matches(|c: char| c.is_ascii_digit()))
        .collect::<Vec<_>>()
        .join(" ")
}

fn said(text: &str) -> String {
    toneless(&read(text, &TextConfig::default()).unwrap_or_else(|e| panic!("{text}: {e}")))
}

#[test]
fn development_set_reads_every_line_right() {
    let data = include_str!("data/normalisation.tsv");
    let mut total = 0;
    let mut wrong = Vec::new();
    for row in data
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let mut cols = row.split('\t');
        let (Some(line), Some(expected), Some(_source)) = (cols.next(), cols.next(), cols.next())
        else {
            panic!("malformed row {row:?}");
        };
        total += 1;
        let t = read(line, &TextConfig::default()).unwrap_or_else(|e| panic!("{line}: {e}"));
        let got = toneless(&t);
        if got != expected {
            wrong.push(format!("{line}\n   expected {expected}\n   got      {got}"));
        }
        // No Latin span is skipped.
        for d in &t.diagnostics {
            assert!(
                !d.message.contains("Latin letters"),
                "{line}: {}",
                d.message
            );
        }
        for s in t.syllables() {
            assert!((1..=3).contains(&s.visemes.len()), "{line}: {s:?}");
        }
    }
    assert!(total >= 150, "only {total} lines");
    assert!(
        wrong.is_empty(),
        "{} of {total} lines wrong:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}

#[test]
fn times_and_scores() {
    assert_eq!(said("3:45"), "san dian si shi wu");
    assert_eq!(said("15:00"), "shi wu dian");
    assert_eq!(said("9:30"), "jiu dian san shi");
    assert_eq!(said("9:05"), "jiu dian ling wu");
    assert_eq!(said("2:00"), "liang dian");
    assert_eq!(said("10:30:15"), "shi dian san shi fen shi wu miao");
    assert_eq!(said("9:30pm"), "xia wu jiu dian san shi");
    assert_eq!(said("比分是3:2"), "bi fen shi san bi er");
    assert_eq!(said("3:2"), "san bi er");
    assert_eq!(said("比分10:30"), "bi fen shi bi san shi");
    assert_eq!(said("比赛10:30开始"), "bi sai shi dian san shi kai shi");
    assert_eq!(said("1:100"), "yi bi yi bai");
}

#[test]
fn dates_ranges_fractions() {
    assert_eq!(
        said("2024-12-16"),
        "er ling er si nian shi er yue shi liu ri"
    );
    assert_eq!(said("2024/1/5"), "er ling er si nian yi yue wu ri");
    assert_eq!(said("2024-12"), "er ling er si nian shi er yue");
    assert_eq!(said("12/16"), "shi er yue shi liu ri");
    assert_eq!(said("3/4"), "si fen zhi san");
    assert_eq!(said("3-5天"), "san dao wu tian");
    assert_eq!(said("3~5"), "san dao wu");
    assert_eq!(said("-3~5℃"), "fu san dao wu she shi du");
    assert_eq!(said("5-3=2"), "wu jian san deng yu er");
    assert_eq!(
        said("2020-2024年"),
        "er ling er ling dao er ling er si nian"
    );
    assert_eq!(said("3x4"), "san cheng si");
}

#[test]
fn codes_by_context() {
    assert_eq!(said("请拨打110"), "qing bo da yao yao ling");
    assert_eq!(said("房间号是302"), "fang jian hao shi san ling er");
    assert_eq!(said("CA1234"), "xi ei yao er san si");
    assert_eq!(
        said("400-820-8820"),
        "si ling ling ba er ling ba ba er ling"
    );
    assert_eq!(
        said("+86 138 0013 8000"),
        "jia ba liu yao san ba ling ling yao san ba ling ling ling"
    );
    // Short numbers after a code word are quantities: 88号, 12A.
    assert_eq!(said("门牌号是88号"), "men pai hao shi ba shi ba hao");
    // Plain 110 is a quantity.
    assert_eq!(said("110"), "yi bai yi shi");
}

#[test]
fn currency_units_symbols() {
    assert_eq!(said("¥12.5"), "shi er dian wu yuan");
    assert_eq!(said("$5"), "wu mei yuan");
    assert_eq!(said("3km"), "san gong li");
    assert_eq!(said("5kg"), "wu gong jin");
    assert_eq!(said("2kg"), "liang gong jin");
    assert_eq!(said("2个"), "liang ge");
    assert_eq!(said("第2个"), "di er ge");
    assert_eq!(said("2月"), "er yue");
    assert_eq!(said("20m²"), "er shi ping fang mi");
    assert_eq!(said("60km/h"), "liu shi gong li mei xiao shi");
    assert_eq!(said("-5℃"), "ling xia wu she shi du");
    assert_eq!(said("-2.3%"), "fu bai fen zhi er dian san");
    assert_eq!(said("5‰"), "qian fen zhi wu");
    assert_eq!(said("1+1=2"), "yi jia yi deng yu er");
    assert_eq!(said("1st"), "di yi");
    assert_eq!(said("我@你"), "wo ai te ni");
    // Full-width forms read as ASCII; the syllables keep the text as written.
    assert_eq!(said("３：４５"), "san dian si shi wu");
    let t = read("３ｋｍ", &TextConfig::default()).unwrap();
    assert_eq!(toneless(&t), "san gong li");
    assert!(t.syllables().all(|s| s.text == "３ｋｍ" && s.position == 0));
}

#[test]
fn ambiguous_numbers_are_diagnosed() {
    let t = read("共2024", &TextConfig::default()).unwrap();
    assert_eq!(toneless(&t), "gong liang qian ling er shi si");
    assert!(
        t.diagnostics
            .iter()
            .any(|d| d.message.contains("year or a quantity")),
        "{:?}",
        t.diagnostics
    );
    // A year word or a measure word decides it: no diagnostic.
    for text in ["2024年", "2024款", "2024元", "2024个"] {
        let t = read(text, &TextConfig::default()).unwrap();
        assert!(t.diagnostics.is_empty(), "{text}: {:?}", t.diagnostics);
    }
    let t = read("3/4", &TextConfig::default()).unwrap();
    assert!(t.diagnostics.iter().any(|d| d.message.contains("date")));
}

#[test]
fn latin_letters_and_english_words() {
    assert_eq!(said("VIP"), "wei ai pi");
    assert_eq!(said("W"), "da bu liu");
    assert_eq!(said("OK"), "ou kai");
    assert_eq!(said("WiFi"), "way fay");
    assert_eq!(said("打开WiFi"), "da kai way fay");
    assert_eq!(said("iPhone"), "ay fown");
    assert_eq!(said("看NASA"), "kan nae sah");
    assert_eq!(said("usb"), "you ai si bi");
    assert_eq!(said("Huawei手机"), "hua wei shou ji");
    let t = read("打开WiFi", &TextConfig::default()).unwrap();
    let en: Vec<_> = t.syllables().filter(|s| s.lang == Lang::En).collect();
    assert_eq!(en.len(), 2);
    assert!(en.iter().all(|s| s.text == "WiFi" && s.position == 2));
    // Out-of-vocabulary words are read by rule, with a diagnostic.
    let t = read("用TikTok", &TextConfig::default()).unwrap();
    assert_eq!(t.syllables().count(), 3);
    assert_eq!(t.diagnostics.len(), 1, "{:?}", t.diagnostics);
    // JSON marks English syllables, and only them.
    let json = serde_json::to_string(&t.syllables().collect::<Vec<_>>()).unwrap();
    assert_eq!(json.matches("\"lang\":\"en\"").count(), 2, "{json}");
    assert!(!json.contains("\"lang\":\"zh\""));
}

#[test]
fn issue_16_pinyin_and_escapes_inside_hanzi_text() {
    // Tone digits are tones, not the number 3.
    assert_eq!(said("ni3 hao3 世界"), "ni hao shi jie");
    let t = read("ni3 hao3 世界", &TextConfig::default()).unwrap();
    assert!(t.syllables().all(|s| s.lang == Lang::Zh));
    // A terminal escape is skipped whole, with a diagnostic.
    let t = read("你好\u{1b}[31m世界", &TextConfig::default()).unwrap();
    assert_eq!(toneless(&t), "ni hao shi jie");
    assert_eq!(t.diagnostics.len(), 1);
    assert!(
        t.diagnostics[0].message.contains("escape"),
        "{:?}",
        t.diagnostics
    );
    let t = read("\u{1b}[31mhello\u{1b}[0m", &TextConfig::default()).unwrap();
    assert_eq!(toneless(&t), "hhah low");
}

#[test]
fn english_only_text() {
    assert_eq!(said("OK"), "ou kai");
    assert_eq!(said("Hello world"), "hhah low werld");
    // Pinyin stays pinyin, and a typo in it stays an error.
    assert_eq!(said("ni hao"), "ni hao");
    assert!(read("henng", &TextConfig::default()).is_err());
    assert!(read("ni3 hello", &TextConfig::default()).is_err());
}

#[test]
fn accented_latin_and_tone_marked_pinyin_inside_hanzi_text() {
    assert_eq!(said("nǐ hǎo 世界"), "ni hao shi jie");
    let t = read("喝café", &TextConfig::default()).unwrap();
    assert!(t.syllables().count() >= 2, "{:?}", t);
    assert!(
        t.syllables()
            .skip(1)
            .all(|s| s.lang == Lang::En && s.text == "café")
    );
    assert!(
        t.diagnostics
            .iter()
            .all(|d| !d.message.contains("Latin letters"))
    );
}

#[test]
fn scores_with_a_hyphen_need_a_score_context() {
    assert_eq!(said("比分3-2"), "bi fen san bi er");
    assert_eq!(said("以2-1获胜"), "yi er bi yi huo sheng");
    assert_eq!(said("3-2天"), "san dao liang tian");
    assert_eq!(said("2-3天"), "liang dao san tian");
    assert_eq!(said("2-3"), "er dao san");
}

#[test]
fn money_and_ranges_between_words() {
    assert_eq!(said("¥99.00"), "jiu shi jiu yuan");
    assert_eq!(said("12.50元"), "shi er dian wu yuan");
    assert_eq!(said("0.50元"), "ling dian wu yuan");
    assert_eq!(said("3.50米"), "san dian wu ling mi");
    assert_eq!(said("8点-9点"), "ba dian dao jiu dian");
    assert_eq!(said("周一~周五"), "zhou yi dao zhou wu");
    assert_eq!(said("A-B"), "ei bi");
}

proptest::proptest! {
    #[test]
    fn mixed_text_never_panics_and_syllables_have_1_to_3_visemes(
        text in "[a-zA-Z0-9:/\\-~.,%¥$+=@&℃°²x ０-９Ａ-Ｚ年月日号比分拨打是的个，。\u{1b}\\[]{0,40}"
    ) {
        if let Ok(t) = read(&text, &TextConfig::default()) {
            for s in t.syllables() {
                proptest::prop_assert!((1..=3).contains(&s.visemes.len()), "{text:?}: {s:?}");
                proptest::prop_assert!(!s.text.is_empty());
                let n = s.text.chars().count();
                let original: String = text.chars().skip(s.position).take(n).collect();
                proptest::prop_assert_eq!(&original, &s.text);
            }
        }
    }
}

#[test]
fn runs_of_toneless_pinyin_inside_hanzi_text() {
    assert_eq!(said("我说ni hao"), "wo shuo ni hao");
    assert_eq!(said("xie xie 你"), "xie xie ni");
    // One word alone, or a run with an English word, is English.
    assert_eq!(said("我爱you"), "wo ai yuw");
    assert_eq!(said("说long time"), "shuo laong taym");
}
