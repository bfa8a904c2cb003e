//! The text front end at its boundary: text in, transcript out.

use lipcore::phonology::SYLLABLES;
use lipcore::syllable::{PauseKind, Transcript, TranscriptItem};
use lipcore::text::{PinyinProblem, TextConfig, TextError, read};
use proptest::prelude::*;

/// The transcript as one line: syllables by pinyin, short pauses `,`, long pauses `.`.
fn render(t: &Transcript) -> String {
    t.items
        .iter()
        .map(|item| match item {
            TranscriptItem::Syllable(s) => s.pinyin.clone(),
            TranscriptItem::Pause {
                kind: PauseKind::Short,
                ..
            } => ",".to_string(),
            TranscriptItem::Pause {
                kind: PauseKind::Long,
                ..
            } => ".".to_string(),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

fn check_with(config: &TextConfig, input: &str, expected: &str) {
    let t = read(input, config).unwrap_or_else(|e| panic!("{input:?}: {e}"));
    assert_eq!(render(&t), expected, "{input:?}");
}

/// Reads `input` with the default config and compares the rendered transcript.
fn check(input: &str, expected: &str) {
    check_with(&TextConfig::default(), input, expected);
}

/// Each syllable as `text@position=pinyin:initial+final:visemes`.
fn details(input: &str) -> Vec<String> {
    read(input, &TextConfig::default())
        .unwrap()
        .syllables()
        .map(|s| {
            let v: Vec<&str> = s.visemes.iter().map(|v| v.name()).collect();
            format!(
                "{}@{}={}:{}+{}:{}",
                s.text,
                s.position,
                s.pinyin,
                s.initial,
                s.final_,
                v.join(",")
            )
        })
        .collect()
}

fn error(input: &str) -> TextError {
    read(input, &TextConfig::default()).expect_err(input)
}

#[test]
fn paper_sentences() {
    assert_eq!(
        details("一个大西瓜"),
        [
            "一@0=yi2:y+i:V11_I",
            "个@1=ge4:g+e:V4_GKH,V10_E",
            "大@2=da4:d+a:V3_D,V8_A",
            "西@3=xi1:x+i:V5_JQX,V11_I",
            "瓜@4=gua1:g+ua:V4_GKH,V12_U,V8_A",
        ]
    );
    assert_eq!(
        details("师傅喝绿茶"),
        [
            "师@0=shi1:sh+i:V7_ZH",
            "傅@1=fu4:f+u:V2_F,V12_U",
            "喝@2=he1:h+e:V4_GKH,V10_E",
            "绿@3=lv4:l+v:V3_D,V13_V",
            "茶@4=cha2:ch+a:V7_ZH,V8_A",
        ]
    );
    check("爸爸买白菜", "ba4 ba4 mai3 bai2 cai4");
    assert_eq!(
        details("自己做早餐"),
        [
            "自@0=zi4:z+i:V6_ZCS",
            "己@1=ji3:j+i:V5_JQX,V11_I",
            "做@2=zuo4:z+uo:V6_ZCS,V12_U,V9_O",
            "早@3=zao3:z+ao:V6_ZCS,V8_A,V9_O",
            "餐@4=can1:c+an:V6_ZCS,V8_A",
        ]
    );
}

#[test]
fn polyphones_from_the_issue() {
    for (text, expected) in [
        ("银行", "yin2 hang2"),
        ("步行", "bu4 xing2"),
        ("音乐", "yin1 yue4"),
        ("快乐", "kuai4 le4"),
        ("重新", "chong2 xin1"),
        ("重要", "zhong4 yao4"),
        ("还钱", "huan2 qian2"),
        ("还有", "hai2 you3"),
        ("睡觉", "shui4 jiao4"),
        ("觉得", "jue2 de5"),
        ("长大", "zhang3 da4"),
        ("长城", "chang2 cheng2"),
        ("的确", "di2 que4"),
        ("目的", "mu4 di4"),
        ("了解", "liao3 jie3"),
        ("首都", "shou3 du1"),
        ("都是", "dou1 shi4"),
        ("便宜", "pian2 yi5"),
        ("方便", "fang1 bian4"),
        ("因为", "yin1 wei4"),
        ("作为", "zuo4 wei2"),
        ("处理", "chu3 li3"),
        ("到处", "dao4 chu4"),
        ("行长", "hang2 zhang3"),
        ("调查", "diao4 cha2"),
        ("调整", "tiao2 zheng3"),
        ("背包", "bei1 bao1"),
        ("背后", "bei4 hou4"),
        ("出差", "chu1 chai1"),
        ("参差", "cen1 ci1"),
        ("头发", "tou2 fa4"),
        ("睡着", "shui4 zhao2"),
        ("着急", "zhao2 ji2"),
        // Where the phrase dictionary's word is not the better segmentation.
        ("为人民服务", "wei4 ren2 min2 fu2 wu4"),
        ("都会好的", "dou1 hui4 hao3 de5"),
        ("大夫", "dai4 fu5"),
        ("马尾", "ma3 wei3"),
    ] {
        check(text, expected);
    }
}

#[test]
fn context_rules() {
    check("我得去", "wo3 dei3 qu4");
    check("他跑得很快", "ta1 pao3 de5 hen3 kuai4");
    check("他得到了", "ta1 de2 dao4 le5");
    check("慢慢地走", "man4 man4 de5 zou3");
    check("这块地", "zhe4 kuai4 di4");
    check("受不了", "shou4 bu4 liao3");
    check("很长", "hen3 chang2");
    check("长得高", "zhang3 de5 gao1");
    check("数一数", "shu3 yi5 shu3");
    check("他教我", "ta1 jiao1 wo3");
    check("这种", "zhe4 zhong3");
    check("种在", "zhong4 zai4");
    // Free-standing 地 after an adverbial, 地 inside a word, 地 after a classifier.
    check("认真地学习", "ren4 zhen1 de5 xue2 xi2");
    check("轻轻地关门", "qing1 qing1 de5 guan1 men2");
    check("营地在山上", "ying2 di4 zai4 shan1 shang4");
    // 还 as the verb: before the particle 了, before a debt.
    check("昨天还了", "zuo2 tian1 huan2 le5");
    check("还房贷", "huan2 fang2 dai4");
    check("还了解", "hai2 liao3 jie3");
    // 得 beginning a word; potential complements with 着; titles.
    check("得以实现", "de2 yi3 shi2 xian4");
    check("用不着", "yong4 bu4 zhao2");
    check("睡得着吗", "shui4 de5 zhao2 ma5");
    check("秘书长说", "mi4 shu1 zhang3 shuo1");
    check("全长五米", "quan2 chang2 wu3 mi3");
    // 行 as the classifier.
    check("这几行字", "zhe4 ji3 hang2 zi4");
    check("第3行", "di4 san1 hang2");
    check("不行", "bu4 xing2");
    // The separable verb 睡觉.
    check("睡了一大觉", "shui4 le5 yi2 da4 jiao4");
    // Verbs of their own versus the same characters in compounds.
    check("削苹果", "xiao1 ping2 guo3");
    check("削减", "xue1 jian3");
    check("盛饭", "cheng2 fan4");
    check("盛了一碗汤", "cheng2 le5 yi4 wan3 tang1");
    check("盛开", "sheng4 kai1");
    check("系鞋带", "ji4 xie2 dai4");
    check("关系", "guan1 xi4");
    let off = TextConfig {
        context_rules: false,
        ..TextConfig::default()
    };
    check_with(&off, "我得去", "wo3 de2 qu4");
}

#[test]
fn tone_sandhi() {
    check("一个一天一年一起", "yi2 ge4 yi4 tian1 yi4 nian2 yi4 qi3");
    check("第一", "di4 yi1");
    check("不是不好", "bu2 shi4 bu4 hao3");
    check("是不是", "shi4 bu5 shi4");
    let off = TextConfig {
        tone_sandhi: false,
        ..TextConfig::default()
    };
    check_with(&off, "一个不是", "yi1 ge4 bu4 shi4");
}

#[test]
fn erhua() {
    assert_eq!(details("哪儿"), ["哪儿@0=nar3:n+ar:V3_D,V8_A,V7_ZH"]);
    assert_eq!(
        details("一点儿"),
        ["一@0=yi4:y+i:V11_I", "点儿@1=dianr3:d+ianr:V3_D,V8_A,V7_ZH"]
    );
    check("玩儿", "wanr2");
    check("这儿那儿", "zher4 nar4");
    check("一会儿", "yi2 huir4");
    check("花儿", "huar1");
    check("女儿", "nv3 er2");
    check("儿子", "er2 zi5");
    check("儿童", "er2 tong2");
    check("幼儿园", "you4 er2 yuan2");
    check("儿", "er2");
    check("，儿", ", er2");
    let off = TextConfig {
        erhua: false,
        ..TextConfig::default()
    };
    check_with(&off, "哪儿", "na3 er2");
}

#[test]
fn punctuation() {
    check("你好，世界。", "ni3 hao3 , shi4 jie4 .");
    check("你好,世界!", "ni3 hao3 , shi4 jie4 .");
    check("真的吗？！", "zhen1 de5 ma5 .");
    check("好……走吧", "hao3 , zou3 ba5");
    check("他说：“来。”", "ta1 shuo1 , lai2 .");
    check("《红楼梦》（小说）", "hong2 lou2 meng4 xiao3 shuo1");
    check("一、二；三", "yi1 , er4 , san1");
    // A pause keeps the position of its first mark.
    let t = read("好！？", &TextConfig::default()).unwrap();
    assert_eq!(
        t.items.last(),
        Some(&TranscriptItem::Pause {
            kind: PauseKind::Long,
            position: 1
        })
    );
}

#[test]
fn numerals() {
    for (text, expected) in [
        ("12个", "shi2 er4 ge4"),
        ("105", "yi4 bai3 ling2 wu3"),
        ("110", "yi4 bai3 yi1 shi2"),
        ("2000", "liang3 qian1"),
        ("22000", "liang3 wan4 er4 qian1"),
        ("10010", "yi2 wan4 ling2 yi1 shi2"),
        ("100000000", "yi2 yi4"),
        ("0", "ling2"),
        ("1998年", "yi1 jiu3 jiu3 ba1 nian2"),
        ("2008年", "er4 ling2 ling2 ba1 nian2"),
        ("007", "ling2 ling2 qi1"),
        (
            "13812345678",
            "yao1 san1 ba1 yao1 er4 san1 si4 wu3 liu4 qi1 ba1",
        ),
        ("3.14", "san1 dian3 yi1 si4"),
        ("0.5", "ling2 dian3 wu3"),
        ("50%", "bai3 fen1 zhi1 wu3 shi2"),
        ("3.5％", "bai3 fen1 zhi1 san1 dian3 wu3"),
        ("-5度", "ling2 xia4 wu3 du4"),
        ("是-3.5℃", "shi4 ling2 xia4 san1 dian3 wu3 she4 shi4 du4"),
        ("号A-1", "hao4 ei yi1"),
        ("1,000,000", "yi4 bai3 wan4"),
        ("302室", "san1 ling2 er4 shi4"),
        (
            "电话是12345678",
            "dian4 hua4 shi4 yao1 er4 san1 si4 wu3 liu4 qi1 ba1",
        ),
        ("１２", "shi2 er4"),
        ("3-5天", "san1 dao4 wu3 tian1"),
    ] {
        check(text, expected);
    }
    let t = read("有105个", &TextConfig::default()).unwrap();
    let numeral: Vec<_> = t
        .syllables()
        .filter(|s| s.text == "105")
        .map(|s| s.position)
        .collect();
    assert_eq!(numeral, [1, 1, 1, 1]);
    let config = TextConfig {
        numerals: lipcore::text::numerals::NumeralConfig {
            one_as_yao_in_codes: false,
            two_as_liang: false,
            max_place_value_digits: 3,
        },
        ..TextConfig::default()
    };
    check_with(&config, "2000", "er4 ling2 ling2 ling2");
    check_with(&config, "200 0123", "er4 bai3 ling2 yi1 er4 san1");
    let config = TextConfig {
        numerals: lipcore::text::numerals::NumeralConfig {
            max_place_value_digits: 100,
            ..Default::default()
        },
        ..TextConfig::default()
    };
    check_with(
        &config,
        "1000000000000",
        "yao1 ling2 ling2 ling2 ling2 ling2 ling2 ling2 ling2 ling2 ling2 ling2 ling2",
    );
    check_with(
        &config,
        "999999999999",
        "jiu3 qian1 jiu3 bai3 jiu3 shi2 jiu3 yi4 jiu3 qian1 jiu3 bai3 jiu3 shi2 jiu3 wan4 jiu3 qian1 jiu3 bai3 jiu3 shi2 jiu3",
    );
}

/// The diagnostics of `input` as `position: message`.
fn diagnostics(input: &str) -> Vec<String> {
    read(input, &TextConfig::default())
        .unwrap()
        .diagnostics
        .iter()
        .map(|d| format!("{}: {}", d.position, d.message))
        .collect()
}

#[test]
fn other_scripts_are_diagnosed_and_skipped() {
    // One diagnostic per run of one kind, naming the characters, the kind, the codes of the
    // first and last, the position range and the reason.
    // Latin letters are read (issue 19: `tests/normalisation.rs`), so Cyrillic stands in for
    // another script here.
    let t = read("我爱привет😀！", &TextConfig::default()).unwrap();
    assert_eq!(render(&t), "wo3 ai4 .");
    assert_eq!(
        diagnostics("我爱привет😀！"),
        [
            "2: skipped \"привет\" (Cyrillic letters, U+043F…U+0442) at characters 2–7: letters \
             of other scripts are not read in Hanzi text",
            "8: skipped \"😀\" (emoji, U+1F600) at character 8: not a Han character, digit or \
             punctuation mark",
        ]
    );
    // Positions count chars, not bytes.
    let t = read("😀😀你", &TextConfig::default()).unwrap();
    assert_eq!(t.syllables().next().unwrap().position, 2);
    assert_eq!(
        diagnostics("😀😀你"),
        [
            "0: skipped \"😀😀\" (emoji, U+1F600…U+1F600) at characters 0–1: not a Han \
          character, digit or punctuation mark"
        ]
    );
    // Other scripts: a run each.
    let t = read("你好привет안녕", &TextConfig::default()).unwrap();
    assert_eq!(render(&t), "ni3 hao3");
    let d = diagnostics("你好привет안녕");
    assert_eq!(d.len(), 2, "{d:?}");
    assert!(
        d[0].starts_with("2: skipped \"привет\" (Cyrillic letters"),
        "{d:?}"
    );
    assert!(d[0].contains("at characters 2–7"), "{d:?}");
    assert!(d[1].starts_with("8: skipped \"안녕\" (Hangul"), "{d:?}");
    // Words separated by spaces are one run; a run of another kind, or a Han character,
    // ends it.
    let d = diagnostics("他说Привет мир吧");
    assert_eq!(d.len(), 1, "{d:?}");
    assert!(d[0].contains("\"Привет мир\" (Cyrillic letters"), "{d:?}");
    assert!(d[0].contains("at characters 2–11"), "{d:?}");
    let d = diagnostics("Д你Ж😀Щ");
    assert_eq!(d.len(), 4, "{d:?}");
    let d = diagnostics("好Абв😀👍где");
    assert_eq!(d.len(), 3, "{d:?}");
    assert!(d[1].contains("\"😀👍\" (emoji"), "{d:?}");
    // An emoji ZWJ sequence with its variation selectors is one run.
    let d = diagnostics("好👨\u{200D}👩\u{200D}👧❤\u{FE0F}好");
    assert_eq!(d.len(), 1, "{d:?}");
    assert!(d[0].contains("at characters 1–7"), "{d:?}");
    // Trailing spaces are not part of a run.
    let d = diagnostics("好Аб  好");
    assert!(
        d[0].contains("\"Аб\"") && d[0].contains("characters 1–2"),
        "{d:?}"
    );
    // Pinyin text: symbols are grouped the same way.
    let t = read("ni3 ☺☺ hao3", &TextConfig::default()).unwrap();
    assert_eq!(render(&t), "ni3 hao3");
    assert_eq!(t.diagnostics.len(), 1, "{:?}", t.diagnostics);
    assert!(t.diagnostics[0].message.contains("characters 4–5"));
}

#[test]
fn han_characters_without_a_reading_are_diagnosed() {
    use pinyin::ToPinyin;
    let unreadable = ('\u{4E00}'..='\u{9FFF}')
        .find(|c| c.to_pinyin().is_none())
        .expect("an unreadable ideograph");
    let text = format!("好{unreadable}人");
    let t = read(&text, &TextConfig::default()).unwrap();
    assert_eq!(render(&t), "hao3 ren2");
    assert_eq!(t.diagnostics.len(), 1);
    assert_eq!(t.diagnostics[0].position, 1);
    assert!(
        t.diagnostics[0]
            .message
            .contains(&format!("U+{:04X}", u32::from(unreadable)))
    );
}

#[test]
fn empty_and_unspeakable_text() {
    assert_eq!(error(""), TextError::Empty);
    assert_eq!(error("  \n\t\u{3000}"), TextError::Empty);
    // Issue 16: this said "(0 character(s) skipped; first: only punctuation and spaces)".
    assert_eq!(error("，。！？"), TextError::OnlyPunctuation);
    assert_eq!(
        error("，。！？").to_string(),
        "the text is only punctuation and spaces: nothing to speak"
    );
    assert!(matches!(
        error("😀"),
        TextError::NothingToSpeak { skipped: 1, .. }
    ));
    // Characters are counted, not diagnostics.
    assert!(matches!(
        error("😀😀 😀"),
        TextError::NothingToSpeak { skipped: 3, .. }
    ));
    assert_eq!(error("“”"), TextError::OnlyPunctuation);
    let message = error("😀").to_string();
    assert!(message.contains("U+1F600"), "{message}");
}

#[test]
fn pinyin_input() {
    check("yi2 ge4 da4 xi1 gua1", "yi2 ge4 da4 xi1 gua1");
    check("yí gè dà xī guā", "yi2 ge4 da4 xi1 gua1");
    check("yi ge da xi gua", "yi ge da xi gua");
    check("xi1gua1", "xi1 gua1");
    check("xigua", "xi gua");
    check("Xī'ān", "xi1 an1");
    check("xian", "xian");
    check("xi'an", "xi an");
    check("xi1an1", "xi1 an1");
    check("fangan", "fan gan");
    check("Beijing", "bei jing");
    check("lv4 lü4 lu:4 LÜ4 nǚ", "lv4 lv4 lv4 lv4 nv3");
    check("lue4 nve4", "lve4 nve4");
    check("ma5 ma0 ma", "ma5 ma5 ma");
    check("nar3 yidianr", "nar3 yi dianr");
    check("ni3 hao3, shi4jie4!", "ni3 hao3 , shi4 jie4 .");
    check("xi\u{0304} gua\u{0304}", "xi1 gua1");
    check("nu\u{0308}", "nv");
    check("ê m n ng hm hng", "ê m n ng hm hng");
    check("yi1-ge4", "yi1 ge4");
    check("san1 3 ge4", "san1 san1 ge4");
    assert_eq!(
        details("ni3 Xī'ān"),
        [
            "ni3@0=ni3:n+i:V3_D,V11_I",
            "Xī@4=xi1:x+i:V5_JQX,V11_I",
            "ān@7=an1:+an:V8_A",
        ]
    );
}

#[test]
fn pinyin_errors_name_the_word_and_position() {
    let not = |input: &str| match error(input) {
        TextError::NotPinyin {
            word,
            position,
            problem,
        } => (word, position, problem),
        other => panic!("{input}: {other:?}"),
    };
    assert_eq!(
        not("ni3 hello"),
        ("hello".into(), 4, PinyinProblem::NotSyllables)
    );
    assert_eq!(
        not("ma7"),
        ("ma7".into(), 0, PinyinProblem::BadToneDigit("7".into()))
    );
    assert_eq!(
        not("ma12"),
        ("ma12".into(), 0, PinyinProblem::BadToneDigit("12".into()))
    );
    assert_eq!(
        not("mā1"),
        ("mā1".into(), 0, PinyinProblem::MarkAndDigit("ma".into()))
    );
    assert_eq!(not("māā"), ("māā".into(), 0, PinyinProblem::NotSyllables));
    assert!(matches!(not("xiāō").2, PinyinProblem::TwoToneMarks(_)));
    assert!(matches!(
        not("niß").2,
        PinyinProblem::NotPinyinLetter('ß', 0xDF)
    ));
    assert!(matches!(not("henng").2, PinyinProblem::NotSyllables));
    let message = error("wo3 xyz").to_string();
    assert!(
        message.contains("`xyz`") && message.contains("character 4"),
        "{message}"
    );
    // Non-letter symbols in pinyin text are diagnosed, not fatal.
    let t = read("ni3 😀 hao3", &TextConfig::default()).unwrap();
    assert_eq!(render(&t), "ni3 hao3");
    assert_eq!(t.diagnostics.len(), 1);
}

/// Any two syllables written together (the second not starting with a, o or e, which would
/// need an apostrophe) split back into the same two.
#[test]
fn every_pair_of_syllables_splits_uniquely() {
    let standalone = ["ê", "m", "n", "ng", "hm", "hng"];
    let usable: Vec<&str> = SYLLABLES
        .iter()
        .copied()
        .filter(|s| !standalone.contains(s))
        .collect();
    let second: Vec<&str> = usable
        .iter()
        .copied()
        .filter(|s| !s.starts_with(['a', 'o', 'e']))
        .collect();
    let config = TextConfig::default();
    for a in &usable {
        for b in &second {
            let word = format!("{a}{b}");
            let t = read(&word, &config).unwrap_or_else(|e| panic!("{word}: {e}"));
            let got: Vec<&str> = t.syllables().map(|s| s.pinyin.as_str()).collect();
            assert_eq!(got, [*a, *b], "{word}");
        }
    }
}

/// The pinyin of `syllable` with `tone` written as a mark on the right vowel.
fn with_mark(syllable: &str, tone: usize, precomposed: bool) -> String {
    const MARKS: [char; 4] = ['\u{0304}', '\u{0301}', '\u{030C}', '\u{0300}'];
    let s = syllable.replace('v', "ü");
    let vowels: Vec<(usize, char)> = s
        .char_indices()
        .filter(|(_, c)| "aeiouü".contains(*c))
        .collect();
    let target = vowels
        .iter()
        .find(|(_, c)| *c == 'a' || *c == 'e')
        .or_else(|| {
            if s.contains("ou") {
                vowels.iter().find(|(_, c)| *c == 'o')
            } else {
                None
            }
        })
        .or(vowels.last())
        .map(|(i, _)| *i)
        .unwrap();
    let mut out = String::new();
    for (i, c) in s.char_indices() {
        out.push(c);
        if i == target {
            out.push(MARKS[tone - 1]);
        }
    }
    if precomposed {
        for (decomposed, composed) in [
            ("a\u{0304}", "ā"),
            ("a\u{0301}", "á"),
            ("a\u{030C}", "ǎ"),
            ("a\u{0300}", "à"),
            ("e\u{0304}", "ē"),
            ("e\u{0301}", "é"),
            ("e\u{030C}", "ě"),
            ("e\u{0300}", "è"),
            ("i\u{0304}", "ī"),
            ("i\u{0301}", "í"),
            ("i\u{030C}", "ǐ"),
            ("i\u{0300}", "ì"),
            ("o\u{0304}", "ō"),
            ("o\u{0301}", "ó"),
            ("o\u{030C}", "ǒ"),
            ("o\u{0300}", "ò"),
            ("u\u{0304}", "ū"),
            ("u\u{0301}", "ú"),
            ("u\u{030C}", "ǔ"),
            ("u\u{0300}", "ù"),
            ("ü\u{0304}", "ǖ"),
            ("ü\u{0301}", "ǘ"),
            ("ü\u{030C}", "ǚ"),
            ("ü\u{0300}", "ǜ"),
        ] {
            out = out.replace(decomposed, composed);
        }
    }
    out
}

/// Parses Han numerals back to a number (the inverse of place-value reading).
fn parse_han_numeral(s: &str) -> u64 {
    let (mut total, mut section, mut number) = (0u64, 0u64, 0u64);
    for c in s.chars() {
        let digit = "零一二三四五六七八九".chars().position(|d| d == c);
        match (c, digit) {
            ('两', _) => number = 2,
            (_, Some(d)) => number = d as u64,
            ('十', _) => {
                section += if number == 0 { 1 } else { number } * 10;
                number = 0;
            }
            ('百', _) => {
                section += number * 100;
                number = 0;
            }
            ('千', _) => {
                section += number * 1000;
                number = 0;
            }
            ('万', _) => {
                total += (section + number) * 10_000;
                (section, number) = (0, 0);
            }
            ('亿', _) => {
                total = (total + section + number) * 100_000_000;
                (section, number) = (0, 0);
            }
            _ => panic!("{s}: unexpected {c}"),
        }
    }
    total + section + number
}

fn syllable_strategy() -> impl Strategy<Value = &'static str> {
    let usable: Vec<&'static str> = SYLLABLES
        .iter()
        .copied()
        .filter(|s| !["ê", "m", "n", "ng", "hm", "hng"].contains(s))
        .collect();
    proptest::sample::select(usable)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// No input panics; every result is a transcript or an error.
    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,40}") {
        let _ = read(&text, &TextConfig::default());
    }

    /// Place-value reading is exact: it parses back to the number, never doubles or ends in
    /// 零, and never starts with 一十.
    #[test]
    fn place_value_round_trips(
        n in prop_oneof![0u64..100_000, 0u64..1_000_000_000_000],
        liang in any::<bool>(),
    ) {
        let hanzi = lipcore::text::numerals::place_value(n, liang).unwrap();
        prop_assert_eq!(parse_han_numeral(&hanzi), n, "{}", hanzi);
        prop_assert!(!hanzi.contains("零零"), "{}", hanzi);
        prop_assert!(n == 0 || !hanzi.ends_with('零'), "{}", hanzi);
        prop_assert!(!hanzi.starts_with("一十"), "{}", hanzi);
    }

    #[test]
    fn long_pinyin_words_read_in_linear_time(n in 1usize..2000) {
        let word = "ba".repeat(n);
        let t = read(&word, &TextConfig::default()).unwrap();
        prop_assert_eq!(t.syllables().count(), n);
    }

    #[test]
    fn arbitrary_mixed_text_never_panics(text in "[a-zü:'1-9 ，。儿一不得地了长数教还背种觉行银的0-9%.,\\-]{0,30}") {
        let _ = read(&text, &TextConfig::default());
    }

    /// Syllables written with tone digits, tone marks (precomposed or combining) or no tone,
    /// together or apart, read back as the same syllables and tones.
    #[test]
    fn pinyin_round_trips(
        syllables in proptest::collection::vec((syllable_strategy(), 1usize..=5), 1..6),
        style in 0usize..4,
        joined in any::<bool>(),
    ) {
        let words: Vec<String> = syllables
            .iter()
            .map(|&(s, tone)| match style {
                0 => format!("{s}{tone}"),
                1 if tone < 5 => with_mark(s, tone, true),
                2 if tone < 5 => with_mark(s, tone, false),
                1 | 2 => s.replace('v', "ü"),
                _ => s.to_string(),
            })
            .collect();
        let mut text = String::new();
        for (i, w) in words.iter().enumerate() {
            if i > 0 {
                // Joined words need an apostrophe before a, o, e.
                text.push_str(if !joined { " " } else if w.starts_with(['a', 'o', 'e', 'ā', 'á', 'ǎ', 'à', 'ē', 'é', 'ě', 'è', 'ō', 'ó', 'ǒ', 'ò']) { "'" } else { "" });
            }
            text.push_str(w);
        }
        let t = read(&text, &TextConfig::default()).map_err(|e| TestCaseError::fail(format!("{text}: {e}")))?;
        let got: Vec<String> = t.syllables().map(|s| s.pinyin.clone()).collect();
        let expected: Vec<String> = syllables
            .iter()
            .map(|&(s, tone)| match (style, tone) {
                (3, _) | (1 | 2, 5) => s.to_string(),
                _ => format!("{s}{tone}"),
            })
            .collect();
        prop_assert_eq!(got, expected, "{}", text);
    }
}

#[test]
fn config_is_serde_with_defaults_and_no_unknown_fields() {
    let config: TextConfig = serde_json::from_str("{}").unwrap();
    assert_eq!(config, TextConfig::default());
    let config: TextConfig =
        serde_json::from_str(r#"{"erhua": false, "numerals": {"two_as_liang": false}}"#).unwrap();
    assert!(!config.erhua && !config.numerals.two_as_liang && config.tone_sandhi);
    assert!(serde_json::from_str::<TextConfig>(r#"{"erhau": false}"#).is_err());
    let json = serde_json::to_string(&TextConfig::default()).unwrap();
    assert_eq!(
        serde_json::from_str::<TextConfig>(&json).unwrap(),
        TextConfig::default()
    );
}

/// The benchmark passage reads cleanly: no diagnostics, one syllable per Han character except
/// where erhua merges two.
#[test]
fn benchmark_passage_reads_cleanly() {
    let passage = include_str!("data/passage.txt");
    let t = read(passage, &TextConfig::default()).unwrap();
    assert!(t.diagnostics.is_empty(), "{:?}", t.diagnostics);
    let han = passage
        .chars()
        .filter(|&c| ('\u{4E00}'..='\u{9FFF}').contains(&c))
        .count();
    let merged = t
        .syllables()
        .filter(|s| s.text.chars().count() == 2)
        .count();
    let numerals: usize = t
        .syllables()
        .filter(|s| s.text.chars().all(|c| c.is_ascii_digit()))
        .count();
    assert!(han >= 1000, "{han} Han characters");
    assert_eq!(t.syllables().count() - numerals, han - merged);
}

/// The BiLSTM's second opinion: the surname 缪 (miào), which the perceptron alone read miù
/// (stop 31); and the phrase dictionary's words stay the perceptron's, though the BiLSTM, from
/// CPP's sample where 的 is only ever de, is sure of de5 in each, and the perceptron alone keeps
/// its old rule there.
#[test]
fn the_bilstm_second_opinion_and_what_it_may_not_override() {
    check(
        "那时，缪先生表明反对内战。",
        "na4 shi2 , miao4 xian1 sheng1 biao3 ming2 fan3 dui4 nei4 zhan4 .",
    );
    check("他的确很好。", "ta1 di2 que4 hen3 hao3 .");
    check("目的地还很远。", "mu4 di4 di4 hai2 hen3 yuan3 .");
    // Where the perceptron decides alone it keeps its context-margin rule: the bias of CPP's
    // balanced sample says chā, the context does not.
    check(
        "他的成绩比我差一点。",
        "ta1 de5 cheng2 ji4 bi3 wo3 cha4 yi4 dian3 .",
    );
}

/// Surnames read as surnames after 姓 and before a title, and not where the character is a
/// verb or inside a word.
#[test]
fn surnames_before_titles_and_after_xing() {
    let first = |text: &str, at: usize| -> String {
        let t = read(text, &TextConfig::default()).unwrap();
        t.syllables().nth(at).map(|s| s.pinyin.clone()).unwrap()
    };
    for (text, at, reading) in [
        ("单先生是我们的老师。", 0, "shan4"),
        ("区女士明天去广州。", 0, "ou1"),
        ("仇先生是一位画家。", 0, "qiu2"),
        ("曾老师讲得很好。", 0, "zeng1"),
        ("我跟解先生一起吃饭。", 2, "xie4"),
        ("查先生写了很多武侠小说。", 0, "zha1"),
        ("他姓单。", 2, "shan4"),
        ("她姓查，叫查小红。", 2, "zha1"),
        // Not surnames: the verb 查 after 来, 单 inside 名单, 曾 with no title.
        ("我们来查老师的作业。", 3, "cha2"),
        ("这份名单先生看过了吗？", 3, "dan1"),
        ("他曾经去过北京。", 1, "ceng2"),
    ] {
        assert_eq!(first(text, at), reading, "{text} syllable {at}");
    }
}

/// A reading the surname rule sets after the disambiguator decided is the one read, and no
/// ambiguity diagnostic names the disambiguator's overruled reading (缪先生 said "read miu4"
/// while reading miào).
#[test]
fn a_surname_overruling_the_disambiguator_leaves_no_stale_diagnostic() {
    let on = TextConfig {
        ambiguity_diagnostics: true,
        ..TextConfig::default()
    };
    let t = read("缪先生来了。", &on).unwrap();
    assert_eq!(
        t.syllables().next().map(|s| s.pinyin.as_str()),
        Some("miao4")
    );
    assert!(
        t.diagnostics
            .iter()
            .all(|d| !d.message.contains("read miu4")),
        "{:?}",
        t.diagnostics
    );
    // A decision the rule leaves alone is still reported.
    let t = read("这种菌类的孢子很薄。", &on).unwrap();
    assert!(
        t.diagnostics
            .iter()
            .any(|d| d.message.starts_with("ambiguous reading of 薄")),
        "{:?}",
        t.diagnostics
    );
}
