//! Tone sandhi of 一 and 不, applied within a run of Han characters.
//!
//! Tone does not change the visemes; this only keeps the output's pinyin as spoken.
//! With [`TextConfig::tone_sandhi`](super::TextConfig::tone_sandhi) on:
//!
//! - 不 is bú before a fourth tone (不是 bú shì), neutral between two copies of a word
//!   (是不是 shì bu shì), bù otherwise.
//! - 一 keeps yī when it counts or orders: after 第 or another numeral (十一, 第一), before a
//!   digit numeral (一九九八), and at the end of a run (统一). Between two copies of a verb it is
//!   neutral (看一看), but not in 一X一X (一盏一盏 yì zhǎn yì zhǎn). Otherwise it is yí before a fourth (or neutral) tone (一个 yí gè) and yì
//!   before the other tones (一天 yì tiān, 一年 yì nián, 一起 yì qǐ).
//!
//! With it off, 一 is always yī and 不 bù (the citation tones), whatever the dictionary wrote.
//! The third-tone sandhi is never applied (pinyin is conventionally written without it).

use super::Reading;
use crate::phonology::Tone;

/// Numerals after which 一 keeps its first tone.
const NUMERAL_BEFORE: &[char] = &[
    '第', '〇', '零', '一', '二', '两', '三', '四', '五', '六', '七', '八', '九', '十', '百', '千',
    '万', '亿',
];
/// Digit numerals before which 一 keeps its first tone.
const DIGIT_AFTER: &[char] = &[
    '〇', '零', '一', '二', '三', '四', '五', '六', '七', '八', '九',
];

/// Applies the sandhi rules to a run's readings (`chars[i]` is read as `readings[i]`).
pub(crate) fn apply(chars: &[char], readings: &mut [Reading], enabled: bool) {
    // 不 first: 一不小心 depends on 不's tone.
    for target in ['不', '一'] {
        for i in 0..chars.len().min(readings.len()) {
            let (Some(&c), Some(&reading)) = (chars.get(i), readings.get(i)) else {
                continue; // i is below both lengths
            };
            if c != target {
                continue;
            }
            let spelling = reading.syllable.spelling();
            if (target == '不' && spelling != "bu") || (target == '一' && spelling != "yi") {
                continue;
            }
            let tone = if enabled {
                let prev = i.checked_sub(1).and_then(|j| chars.get(j)).copied();
                let next = chars.get(i + 1).copied();
                let next_tone = readings.get(i + 1).and_then(|r| r.tone);
                // 一X一X (一盏一盏): the second 一 counts, it is not a reduplicated verb's.
                let counted = i
                    .checked_sub(2)
                    .and_then(|j| chars.get(j))
                    .is_some_and(|&c| c == '一');
                if target == '不' {
                    bu_tone(prev, next, next_tone)
                } else if counted && prev == next {
                    yi_tone(None, next, next_tone)
                } else {
                    yi_tone(prev, next, next_tone)
                }
            } else if target == '不' {
                Tone::Fourth
            } else {
                Tone::First
            };
            if let Some(r) = readings.get_mut(i) {
                r.tone = Some(tone);
            }
        }
    }
}

fn bu_tone(prev: Option<char>, next: Option<char>, next_tone: Option<Tone>) -> Tone {
    if prev.is_some() && prev == next {
        Tone::Neutral
    } else if next_tone == Some(Tone::Fourth) {
        Tone::Second
    } else {
        Tone::Fourth
    }
}

fn yi_tone(prev: Option<char>, next: Option<char>, next_tone: Option<Tone>) -> Tone {
    let counting = prev.is_some_and(|c| NUMERAL_BEFORE.contains(&c))
        || next.is_some_and(|c| DIGIT_AFTER.contains(&c));
    if counting || next.is_none() {
        Tone::First
    } else if prev.is_some() && prev == next {
        Tone::Neutral
    } else {
        match next_tone {
            Some(Tone::Fourth | Tone::Neutral) => Tone::Second,
            Some(_) => Tone::Fourth,
            None => Tone::First,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(text: &str, tones: &[&str], expected: &str) {
        let chars: Vec<char> = text.chars().collect();
        let mut readings: Vec<Reading> = tones.iter().map(|t| Reading::parse(t).unwrap()).collect();
        apply(&chars, &mut readings, true);
        let got: Vec<String> = readings.iter().map(|r| r.syllable.pinyin(r.tone)).collect();
        assert_eq!(got.join(" "), expected, "{text}");
    }

    #[test]
    fn yi_and_bu() {
        check("一个", &["yi1", "ge4"], "yi2 ge4");
        check("一天", &["yi1", "tian1"], "yi4 tian1");
        check("第一", &["di4", "yi1"], "di4 yi1");
        check("十一", &["shi2", "yi1"], "shi2 yi1");
        check("一九", &["yi1", "jiu3"], "yi1 jiu3");
        check("看一看", &["kan4", "yi1", "kan4"], "kan4 yi5 kan4");
        check("不是", &["bu4", "shi4"], "bu2 shi4");
        check("是不是", &["shi4", "bu4", "shi4"], "shi4 bu5 shi4");
        check("不好", &["bu4", "hao3"], "bu4 hao3");
        check(
            "一不小心",
            &["yi1", "bu4", "xiao3", "xin1"],
            "yi2 bu4 xiao3 xin1",
        );
        check("统一", &["tong3", "yi1"], "tong3 yi1");
        check("一步一步", &["yi1", "bu4", "yi1", "bu4"], "yi2 bu4 yi2 bu4");
    }
}
