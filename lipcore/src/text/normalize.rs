//! Text normalisation: what a Mandarin TTS front end says for digits, symbols and units.
//!
//! Before reading, full-width ASCII forms (U+FF01–U+FF5E: `３：４５`, `ＷｉＦｉ`, `＋`) are
//! folded to ASCII ([`fold_width`]); syllables keep the text as written. Then, wherever a
//! number, a currency sign or a symbol starts, the first of these rules that matches is said
//! (each syllable of the span has the whole span as its `text` and its start as `position`):
//!
//! | rule | written | said |
//! |---|---|---|
//! | date, ISO or with `/` `.` | `2024-12-16`, `2024/12/16`, `2024.12.16` | 二零二四年十二月十六日 |
//! | year and month | `2024-12` | 二零二四年十二月 |
//! | month/day (day 13–31) | `12/16` | 十二月十六日 |
//! | time h:mm[:ss] (h ≤ 24) | `3:45`, `9:30`, `15:00`, `9:05`, `10:30:15` | 三点四十五, 九点三十, 十五点, 九点零五, 十点三十分十五秒 |
//! | time with am/pm | `9:30am`, `3:45 PM` | 上午九点三十, 下午三点四十五 |
//! | score or ratio (after 比分 比 胜 负 赢 输 战 平, or minutes not two digits) | `比分是3:2`, `1:100` | 三比二, 一比一百 |
//! | fraction (not a date) | `1/2`, `3/4` | 二分之一, 四分之三 |
//! | range `-` `~` `～` `〜` `–` `—` (a score with `-` in a score context: `比分3-2` 三比二) | `3-5天`, `3~5`, `9:00-17:00`, `2020-2024年` | 三到五天, 三到五, 九点到十七点, 二零二零到二零二四年 |
//! | subtraction (a range followed by `=`) | `5-3=2` | 五减三等于二 |
//! | multiplication | `3x4`, `3×4`, `3*4` | 三乘四 |
//! | currency before a number (trailing zeros of an amount unsaid) | `¥12.5`, `$5`, `€20`, `£3`, `¥99.00`, `12.50元` | 十二点五元, 五美元, 二十欧元, 三英镑, 九十九元, 十二点五元 |
//! | range sign between words | `8点-9点`, `周一~周五` | 八点到九点, 周一到周五 |
//! | unit after a number (table [`UNITS`]) | `3km`, `5kg`, `36.5℃`, `20m²`, `60km/h` | 三公里, 五公斤, 三十六点五摄氏度, 二十平方米, 六十公里每小时 |
//! | English ordinal | `1st`, `3rd` | 第一, 第三 |
//! | phone with country code | `+86 138 0013 8000` | 加八六幺三八零零幺三八零零零 |
//! | digit groups of a code | `400-820-8820`, `010-12345678` | one code, digit by digit |
//! | a plain number | (the rules of [`super::numerals`]) | cardinal, code, year, decimal, percent, negative |
//! | symbols (table [`SYMBOLS`]) | `+ = @ & # * < > ≤ ≥ ± ≈ ° ‰ × ÷ ℃ ℉` | 加 等于 艾特 和 井号 星号 小于 大于 … |
//! | terminal escape sequences | `ESC [ 31 m` | nothing, with a diagnostic |
//!
//! **Ambiguities**, decided as TTS front ends decide them, with a diagnostic naming the choice:
//! a four-digit number from 1000 to 2099 without a year context (年 款 届 …) is a quantity
//! (`2024` 两千零二十四); `a/b` with both at most 12 is a fraction (`3/4` 四分之三), not a
//! date.

use super::numerals::{self, NumberToken, Style};
use super::{Output, TextConfig};

/// Folds a full-width ASCII form (U+FF01–U+FF5E) to ASCII and U+2212 MINUS SIGN to `-`; other
/// characters are returned as they are.
pub fn fold_width(c: char) -> char {
    match c {
        '\u{FF01}'..='\u{FF5E}' => char::from_u32(u32::from(c) - 0xFEE0).unwrap_or(c),
        '−' => '-',
        _ => c,
    }
}

/// Units said after a number: (written, said). Longest first; a unit must not be followed by
/// a Latin letter, and a one-letter unit must follow the number without a space.
pub const UNITS: &[(&str, &str)] = &[
    ("km/h", "公里每小时"),
    ("kcal", "千卡"),
    ("km²", "平方公里"),
    ("cm²", "平方厘米"),
    ("kWh", "千瓦时"),
    ("kwh", "千瓦时"),
    ("mAh", "毫安时"),
    ("kHz", "千赫兹"),
    ("MHz", "兆赫兹"),
    ("GHz", "吉赫兹"),
    ("m/s", "米每秒"),
    ("mph", "英里每小时"),
    ("rpm", "转每分钟"),
    ("min", "分钟"),
    ("lbs", "磅"),
    ("m²", "平方米"),
    ("m³", "立方米"),
    ("°C", "摄氏度"),
    ("°F", "华氏度"),
    ("km", "公里"),
    ("cm", "厘米"),
    ("mm", "毫米"),
    ("nm", "纳米"),
    ("kg", "公斤"),
    ("mg", "毫克"),
    ("ml", "毫升"),
    ("mL", "毫升"),
    ("ms", "毫秒"),
    ("kW", "千瓦"),
    ("kw", "千瓦"),
    ("Hz", "赫兹"),
    ("ft", "英尺"),
    ("lb", "磅"),
    ("oz", "盎司"),
    ("㎡", "平方米"),
    ("㎞", "公里"),
    ("㎏", "公斤"),
    ("℃", "摄氏度"),
    ("℉", "华氏度"),
    ("°", "度"),
    ("m", "米"),
    ("g", "克"),
    ("t", "吨"),
    ("L", "升"),
    ("l", "升"),
    ("h", "小时"),
    ("s", "秒"),
    ("W", "瓦"),
    ("V", "伏"),
];

/// Symbols said as words wherever they stand: (symbol, said). `*` and `x` are 乘 only
/// between numbers; `-` between numbers is a range (or 减 before `=`).
pub const SYMBOLS: &[(char, &str)] = &[
    ('+', "加"),
    ('=', "等于"),
    ('@', "艾特"),
    ('&', "和"),
    ('#', "井号"),
    ('<', "小于"),
    ('>', "大于"),
    ('≤', "小于等于"),
    ('≥', "大于等于"),
    ('≠', "不等于"),
    ('±', "正负"),
    ('≈', "约等于"),
    ('×', "乘"),
    ('÷', "除以"),
    ('℃', "摄氏度"),
    ('℉', "华氏度"),
    ('°', "度"),
    ('‰', "千分之"),
    ('§', "第"),
];

/// Currency signs before a number: (sign, said after the number).
const CURRENCIES: &[(char, &str)] = &[
    ('¥', "元"),
    ('￥', "元"),
    ('$', "美元"),
    ('€', "欧元"),
    ('£', "英镑"),
];

/// Characters before `a:b` (within four) that make it a score (rule "score or ratio"), with
/// 比分 and a 比 right before it.
const SCORE_WORDS: &[char] = &['胜', '负', '赢', '输', '战', '平'];

/// Words after `a:b` that make it a score.
const SCORE_AFTER: &[&str] = &[
    "获胜", "取胜", "胜", "击败", "战胜", "落败", "负", "赢", "输", "平",
];

/// Measure words and units after which a bare 2 is 两 (`2个` 两个, `2公里` 两公里, `2kg`
/// 两公斤), as speakers say it; not after 第 (`第2` 第二) and not before 月 号 楼 层 日 级
/// (names and ordinals: 二月, 二号, 二楼).
const LIANG_BEFORE: &[&str] = &[
    "个", "位", "只", "条", "张", "次", "天", "年", "周", "本", "件", "块", "元", "岁", "斤",
    "公斤", "公里", "千米", "米", "小时", "分钟", "秒", "种", "台", "辆", "部", "杯", "瓶", "碗",
    "份", "家", "名", "人", "双", "对", "套", "间", "节", "首", "支", "把", "颗", "盒", "箱", "包",
    "袋", "片", "页", "遍", "趟", "倍", "样", "句", "分", "刻", "点", "下", "场", "克", "吨", "升",
    "亿", "万", "千", "百",
];

/// Range separators between two numbers.
fn is_range_sep(c: char) -> bool {
    matches!(c, '-' | '~' | '〜' | '–' | '—')
}

const ESC: char = '\u{1B}';

fn digit(chars: &[char], i: usize) -> bool {
    chars.get(i).is_some_and(char::is_ascii_digit)
}

/// True if a minus or plus sign at `i` is a sign (a digit follows, no digit or letter
/// precedes).
fn is_sign(chars: &[char], i: usize) -> bool {
    let after_word = i
        .checked_sub(1)
        .and_then(|j| chars.get(j))
        .is_some_and(|p| p.is_ascii_alphanumeric());
    chars.get(i).is_some_and(|&c| matches!(c, '-' | '+')) && !after_word && digit(chars, i + 1)
}

/// True if [`read`] reads something at `i`.
pub(crate) fn starts(chars: &[char], i: usize) -> bool {
    let Some(&c) = chars.get(i) else {
        return false;
    };
    c.is_ascii_digit()
        || c == ESC
        || is_sign(chars, i)
        || (CURRENCIES.iter().any(|&(s, _)| s == c) && digit(chars, i + 1))
        || SYMBOLS.iter().any(|&(s, _)| s == c)
        || (c == '*' && i > 0 && digit(chars, i - 1) && digit(chars, i + 1))
        || is_dot_in_address(chars, i)
        || is_range_between_words(chars, i)
}

/// True for a range sign between words (`8点-9点`, `3天~5天`, `周一~周五`): `~` `～` `〜`
/// between two characters that are not spaces or punctuation, or `-` between a number's
/// measure word (a digit and a Han character before it) and a digit. It is said 到.
fn is_range_between_words(chars: &[char], i: usize) -> bool {
    let word = |j: Option<usize>| {
        j.and_then(|j| chars.get(j)).is_some_and(|&c| {
            !c.is_whitespace() && (c.is_alphanumeric() || super::hanzi::is_han(c))
        })
    };
    match chars.get(i) {
        Some('~' | '〜') => word(i.checked_sub(1)) && word(Some(i + 1)),
        Some('-') => {
            i >= 2
                && chars.get(i - 1).is_some_and(|&c| super::hanzi::is_han(c))
                && digit(chars, i - 2)
                && digit(chars, i + 1)
        }
        _ => false,
    }
}

/// True for a `.` inside an e-mail or web address (`qq.com`, `www.baidu.com`): a Latin letter
/// or digit before it and a Latin letter after it. It is said 点.
fn is_dot_in_address(chars: &[char], i: usize) -> bool {
    chars.get(i) == Some(&'.')
        && i > 0
        && chars.get(i - 1).is_some_and(char::is_ascii_alphanumeric)
        && chars.get(i + 1).is_some_and(char::is_ascii_alphabetic)
}

/// What a span says: pieces of Han text, each with whether 一's tone sandhi applies to it.
#[derive(Default)]
struct Said {
    pieces: Vec<(String, bool)>,
    notes: Vec<String>,
}

impl Said {
    fn plain(&mut self, s: &str) {
        self.pieces.push((s.to_string(), false));
    }
    fn quantity(&mut self, s: String) {
        self.pieces.push((s, true));
    }
}

/// Reads what starts at `i` (see [`starts`]); returns the index after it, or `None` when
/// nothing there is this module's.
pub(crate) fn read(
    chars: &[char],
    i: usize,
    config: &TextConfig,
    out: &mut Output,
) -> Option<usize> {
    let &c = chars.get(i)?;
    if c == ESC {
        return Some(escape(chars, i, out));
    }
    if !starts(chars, i) {
        return None;
    }
    let mut said = Said::default();
    let end = span(chars, i, config, &mut said);
    let text: String = chars.get(i..end).unwrap_or_default().iter().collect();
    for note in said.notes {
        out.diagnostic(i, note);
    }
    let sandhi = config.tone_sandhi;
    for (hanzi, quantity) in said.pieces {
        for reading in numerals::readings(&hanzi, quantity && sandhi) {
            out.syllable(text.clone(), i, reading);
        }
    }
    Some(end.max(i + 1))
}

/// Skips a terminal escape sequence (CSI `ESC [ … final`, OSC `ESC ] … BEL/ST`, or `ESC` and
/// one character) with a diagnostic; returns the index after it.
fn escape(chars: &[char], i: usize, out: &mut Output) -> usize {
    let mut end = i + 1;
    match chars.get(end) {
        Some('[') => {
            end += 1;
            while chars
                .get(end)
                .is_some_and(|&c| ('\u{20}'..='\u{3F}').contains(&c))
            {
                end += 1;
            }
            if chars
                .get(end)
                .is_some_and(|&c| ('\u{40}'..='\u{7E}').contains(&c))
            {
                end += 1;
            }
        }
        Some(']') => {
            while let Some(&c) = chars.get(end) {
                end += 1;
                if c == '\u{7}' {
                    break;
                }
                if c == ESC && chars.get(end) == Some(&'\\') {
                    end += 1;
                    break;
                }
            }
        }
        Some(_) => end += 1,
        None => {}
    }
    let shown: String = chars
        .get(i..end)
        .unwrap_or_default()
        .iter()
        .map(|&c| if c == ESC { '␛' } else { c })
        .collect();
    out.diagnostic(
        i,
        format!(
            "skipped the terminal escape sequence {shown:?} at characters {i}–{}: control \
             codes are not text",
            end - 1
        ),
    );
    end
}

/// Says the span at `i`; returns its end.
fn span(chars: &[char], i: usize, config: &TextConfig, said: &mut Said) -> usize {
    let &c = chars.get(i).unwrap_or(&' ');
    if is_range_between_words(chars, i) {
        said.plain("到");
        return i + 1;
    }
    // Currency before a number.
    if let Some(&(_, word)) = CURRENCIES.iter().find(|&&(s, _)| s == c) {
        let end = number_with_range(chars, i + 1, config, said);
        said.plain(word);
        return end;
    }
    // + with a country code: +86 138…
    if c == '+' && is_sign(chars, i) {
        let digits_end = run_end(chars, i + 1);
        if digits_end - (i + 1) <= 3
            && chars.get(digits_end).is_some_and(|&c| c == ' ' || c == '-')
            && digit(chars, digits_end + 1)
        {
            said.plain("加");
            return code_groups(chars, i + 1, config, said);
        }
    }
    if c == '+' && is_sign(chars, i) {
        said.plain("正");
        return number_with_range(chars, i + 1, config, said);
    }
    if c.is_ascii_digit() || is_sign(chars, i) {
        return number_with_range(chars, i, config, said);
    }
    if c == '*' {
        said.plain("乘");
        return i + 1;
    }
    if is_dot_in_address(chars, i) {
        said.plain("点");
        return i + 1;
    }

    if let Some(&(_, word)) = SYMBOLS.iter().find(|&&(s, _)| s == c) {
        said.plain(word);
    }
    i + 1
}

/// One past the run of ASCII digits at `i`.
fn run_end(chars: &[char], i: usize) -> usize {
    let mut j = i;
    while digit(chars, j) {
        j += 1;
    }
    j
}

/// The integer value of the ASCII digits `chars[a..b]` (saturating).
fn value(chars: &[char], a: usize, b: usize) -> u64 {
    chars
        .get(a..b)
        .unwrap_or_default()
        .iter()
        .filter_map(|c| c.to_digit(10))
        .fold(0u64, |v, d| {
            v.saturating_mul(10).saturating_add(u64::from(d))
        })
}

fn cardinal(n: u64, config: &TextConfig) -> String {
    numerals::place_value(n, config.numerals.two_as_liang).unwrap_or_default()
}

fn digits_said(chars: &[char], a: usize, b: usize, yao: bool) -> String {
    chars
        .get(a..b)
        .unwrap_or_default()
        .iter()
        .map(|&d| numerals::digit_hanzi(d, yao))
        .collect()
}

/// A date at `i` (`2024-12-16`, `2024/12/16`, `2024.12.16`, `2024-12`, `12/16`): its end.
fn date(chars: &[char], i: usize, config: &TextConfig, said: &mut Said) -> Option<usize> {
    let a_end = run_end(chars, i);
    let sep = *chars.get(a_end)?;
    if !matches!(sep, '-' | '/' | '.') || !digit(chars, a_end + 1) {
        return None;
    }
    let b_end = run_end(chars, a_end + 1);
    let (a_len, b_len) = (a_end - i, b_end - a_end - 1);
    let a = value(chars, i, a_end);
    let b = value(chars, a_end + 1, b_end);
    if a_len == 4 && b_len <= 2 && (1..=12).contains(&b) {
        let year = digits_said(chars, i, a_end, false);
        if chars.get(b_end) == Some(&sep) && digit(chars, b_end + 1) {
            let c_end = run_end(chars, b_end + 1);
            let d = value(chars, b_end + 1, c_end);
            if c_end - b_end - 1 <= 2 && (1..=31).contains(&d) {
                said.plain(&format!("{year}年"));
                said.quantity(format!(
                    "{}月{}日",
                    cardinal(b, config),
                    cardinal(d, config)
                ));
                return Some(c_end);
            }
            return None;
        }
        // Year-month with - or / only, and a plausible year.
        if sep != '.' && (1900..=2099).contains(&a) && !digit(chars, b_end) {
            said.plain(&format!("{year}年"));
            said.quantity(format!("{}月", cardinal(b, config)));
            return Some(b_end);
        }
        return None;
    }
    if sep == '/' && a_len <= 2 && b_len <= 2 && chars.get(b_end) != Some(&'/') {
        if (1..=12).contains(&a) && (13..=31).contains(&b) {
            said.quantity(format!(
                "{}月{}日",
                cardinal(a, config),
                cardinal(b, config)
            ));
            return Some(b_end);
        }
        if b > 0 {
            if (1..=12).contains(&a) && (1..=12).contains(&b) {
                said.notes.push(format!(
                    "\"{a}/{b}\" could be a date ({a}月{b}日) or a fraction: read as the \
                     fraction {}分之{}; write {a}月{b}日 for the date",
                    cardinal(b, config),
                    cardinal(a, config)
                ));
            }
            said.quantity(format!(
                "{}分之{}",
                cardinal(b, config),
                cardinal(a, config)
            ));
            return Some(b_end);
        }
    }
    None
}

/// True if `a:b` or `a-b` spanning `i..end` is a score by its context: 比分 or one of
/// [`SCORE_WORDS`] within four characters before, 比 right before, or one of [`SCORE_AFTER`]
/// after (`比分是3:2`, `以2-1获胜`).
fn score_context(chars: &[char], i: usize, end: usize) -> bool {
    let before: String = chars
        .get(i.saturating_sub(4)..i)
        .unwrap_or_default()
        .iter()
        .collect();
    before.contains("比分")
        || before.ends_with('比')
        || before.chars().any(|c| SCORE_WORDS.contains(&c))
        || numerals::followed_by_any(chars, end, SCORE_AFTER)
}

/// A time or score with a colon at `i`: its end.
fn colon(chars: &[char], i: usize, config: &TextConfig, said: &mut Said) -> Option<usize> {
    let a_end = run_end(chars, i);
    if chars.get(a_end) != Some(&':') || !digit(chars, a_end + 1) {
        return None;
    }
    let b_end = run_end(chars, a_end + 1);
    let (a_len, b_len) = (a_end - i, b_end - a_end - 1);
    let a = value(chars, i, a_end);
    let b = value(chars, a_end + 1, b_end);
    let score_context = score_context(chars, i, b_end);
    let is_time = !score_context && a_len <= 2 && b_len == 2 && a <= 24 && b <= 59;
    if !is_time {
        if a_len > 4 || b_len > 4 {
            return None;
        }
        said.quantity(format!("{}比{}", cardinal(a, config), cardinal(b, config)));
        return Some(b_end);
    }
    let mut end = b_end;
    let mut seconds = None;
    if chars.get(b_end) == Some(&':') && run_end(chars, b_end + 1) == b_end + 3 {
        let s = value(chars, b_end + 1, b_end + 3);
        if s <= 59 {
            seconds = Some(s);
            end = b_end + 3;
        }
    }
    // am / pm after the time.
    let mut k = end;
    if chars.get(k) == Some(&' ') {
        k += 1;
    }
    let meridiem: String = chars
        .get(k..k + 2)
        .unwrap_or_default()
        .iter()
        .map(char::to_ascii_lowercase)
        .collect();
    if matches!(meridiem.as_str(), "am" | "pm")
        && !chars.get(k + 2).is_some_and(char::is_ascii_alphabetic)
    {
        said.plain(if meridiem == "am" { "上午" } else { "下午" });
        end = k + 2;
    }
    let hour = if a == 2 {
        "两".to_string()
    } else {
        cardinal(a, config)
    };
    let mut s = format!("{hour}点");
    match (b, seconds) {
        (0, None) => {}
        (m, None) if m < 10 => s.push_str(&format!("零{}", cardinal(m, config))),
        (m, None) => s.push_str(&cardinal(m, config)),
        (m, Some(sec)) => {
            s.push_str(&format!("{}分", cardinal(m, config)));
            if sec > 0 {
                s.push_str(&format!("{}秒", cardinal(sec, config)));
            }
        }
    }
    said.quantity(s);
    Some(end)
}

/// A number (with what may follow it: a unit, a range to another number, an operator) at `i`.
fn number_with_range(chars: &[char], i: usize, config: &TextConfig, said: &mut Said) -> usize {
    let end = item(chars, i, config, said);
    // A range or subtraction to a second item.
    let sep_at = end;
    let Some(&sep) = chars.get(sep_at) else {
        return end;
    };
    if is_range_sep(sep) && end > i && (digit(chars, sep_at + 1) || is_sign(chars, sep_at + 1)) {
        let right = sep_at + 1;
        let mut right_said = Said::default();
        let right_end = item(chars, right, config, &mut right_said);
        if chars.get(right_end) == Some(&'=') {
            said.plain("减");
        } else if sep == '-' && score_context(chars, i, right_end) {
            said.plain("比");
        } else {
            // 2-3天 两到三天: a bare 2 before a range of counted things is 两.
            let counted = numerals::followed_by_any(chars, right_end, LIANG_BEFORE)
                || unit(chars, right_end).is_some();
            if counted
                && config.numerals.two_as_liang
                && chars.get(i..end).is_some_and(|left| left == ['2'])
                && let Some(last) = said.pieces.last_mut()
                && last.0 == "二"
            {
                last.0 = "两".to_string();
            }
            said.plain("到");
        }
        said.pieces.extend(right_said.pieces);
        said.notes.extend(right_said.notes);
        return right_end;
    }
    // Multiplication: 3x4, 3*4 (× is a symbol).
    if matches!(sep, 'x' | 'X' | '*')
        && digit(chars, sep_at + 1)
        && !chars
            .get(run_end(chars, sep_at + 1))
            .is_some_and(char::is_ascii_alphabetic)
    {
        said.plain("乘");
        return number_with_range(chars, sep_at + 1, config, said);
    }
    end
}

/// One item at `i`: a date, time, score, fraction or number with its unit. Returns its end.
fn item(chars: &[char], i: usize, config: &TextConfig, said: &mut Said) -> usize {
    if digit(chars, i) {
        if let Some(end) = date(chars, i, config, said) {
            return end;
        }
        if let Some(end) = colon(chars, i, config, said) {
            return end;
        }
    }
    if let Some(end) = phone_groups(chars, i) {
        return code_groups_to(chars, i, end, config, said);
    }
    let Some(token) = numerals::scan(chars, i) else {
        return i;
    };
    let (mut hanzi, style) = numerals::hanzi(&token, chars, i, &config.numerals);
    let money = numerals::followed_by_any(chars, token.end, &["元", "块"])
        || i.checked_sub(1)
            .and_then(|j| chars.get(j))
            .is_some_and(|c| CURRENCIES.iter().any(|(s, _)| s == c));
    if money && hanzi.contains('点') {
        // ¥99.00 九十九元, 12.50元 十二点五元: trailing zeros of an amount are not said.
        hanzi = hanzi
            .trim_end_matches('零')
            .trim_end_matches('点')
            .to_string();
    }
    let mut end = token.end;
    match style {
        Style::Code => {
            said.plain(&hanzi);
            // More digit groups of the same code: 400-820-8820, 138 0013 8000.
            end = more_groups(chars, end, config, said);
        }
        Style::Year => said.plain(&hanzi),
        Style::Quantity => {
            if let Some(ordinal_end) = ordinal(chars, &token) {
                said.plain("第");
                said.quantity(hanzi);
                return ordinal_end;
            }
            if year_range(chars, &token) {
                said.plain(&digits_said(chars, i, token.end, false));
            } else {
                ambiguous_year(chars, i, &token, &hanzi, said);
                let unit_after = unit(chars, end);
                let mut hanzi = hanzi;
                let degrees = unit_after.is_some_and(|(_, w)| w.ends_with('度'))
                    || numerals::followed_by_any(chars, end, &["度"]);
                if token.is_negative() && degrees {
                    hanzi = hanzi.replacen('负', "零下", 1);
                }
                let after_di = i.checked_sub(1).and_then(|j| chars.get(j)) == Some(&'第');
                if token.integer() == "2"
                    && token.is_plain_integer()
                    && !after_di
                    && config.numerals.two_as_liang
                    && (unit_after.is_some() || numerals::followed_by_any(chars, end, LIANG_BEFORE))
                {
                    hanzi = "两".to_string();
                }
                said.quantity(hanzi);
            }
        }
    }
    if let Some((unit_end, word)) = unit(chars, end) {
        said.plain(word);
        end = unit_end;
    }
    end
}

/// Digit groups continuing a code after `-` or one space.
fn more_groups(chars: &[char], mut end: usize, config: &TextConfig, said: &mut Said) -> usize {
    while chars.get(end).is_some_and(|&c| c == '-' || c == ' ') && digit(chars, end + 1) {
        let group_end = run_end(chars, end + 1);
        if chars
            .get(group_end)
            .is_some_and(|&c| c == '.' || c.is_ascii_alphabetic())
        {
            break;
        }
        said.plain(&digits_said(
            chars,
            end + 1,
            group_end,
            config.numerals.one_as_yao_in_codes,
        ));
        end = group_end;
    }
    end
}

/// The end of a phone number written in `-`-separated digit groups at `i`: three or more
/// groups (`400-820-8820`, `138-0013-8000`), or two with one of five or more digits
/// (`0571-88886666`, `8888-12345`). Two short groups are a range (`3-5`, `2020-2024`).
fn phone_groups(chars: &[char], i: usize) -> Option<usize> {
    let mut groups = Vec::new();
    let mut at = i;
    loop {
        let end = run_end(chars, at);
        if end == at {
            return None;
        }
        groups.push(end - at);
        if chars.get(end) == Some(&'-') && digit(chars, end + 1) {
            at = end + 1;
        } else {
            if chars
                .get(end)
                .is_some_and(|&c| c == '.' || c.is_ascii_alphabetic())
            {
                return None;
            }
            let phone = groups.len() >= 3 || (groups.len() == 2 && groups.iter().any(|&n| n >= 5));
            return (phone && groups.iter().sum::<usize>() >= 7).then_some(end);
        }
    }
}

/// The digits of `chars[i..end]` as one code, separators silent.
fn code_groups_to(
    chars: &[char],
    i: usize,
    end: usize,
    config: &TextConfig,
    said: &mut Said,
) -> usize {
    let yao = config.numerals.one_as_yao_in_codes;
    let digits: String = chars
        .get(i..end)
        .unwrap_or_default()
        .iter()
        .filter(|c| c.is_ascii_digit())
        .collect();
    let ds: Vec<char> = digits.chars().collect();
    said.plain(&digits_said(&ds, 0, ds.len(), yao));
    end
}

/// A code's digits from `i` with its groups.
fn code_groups(chars: &[char], i: usize, config: &TextConfig, said: &mut Said) -> usize {
    let end = run_end(chars, i);
    said.plain(&digits_said(
        chars,
        i,
        end,
        config.numerals.one_as_yao_in_codes,
    ));
    more_groups(chars, end, config, said)
}

/// An English ordinal suffix after a token (`1st`, `22nd`): its end.
fn ordinal(chars: &[char], token: &NumberToken) -> Option<usize> {
    if !token.is_plain_integer() {
        return None;
    }
    let suffix: String = chars
        .get(token.end..token.end + 2)
        .unwrap_or_default()
        .iter()
        .collect();
    let fits = matches!(suffix.as_str(), "st" | "nd" | "rd" | "th")
        && !chars
            .get(token.end + 2)
            .is_some_and(char::is_ascii_alphabetic);
    fits.then_some(token.end + 2)
}

/// True if a four-digit token is the first year of a year range (`2020-2024年`).
fn year_range(chars: &[char], token: &NumberToken) -> bool {
    if !token.is_plain_integer() || token.integer().len() != 4 {
        return false;
    }
    let sep = token.end;
    if !chars
        .get(sep)
        .is_some_and(|&c| is_range_sep(c) || c == '至' || c == '到')
    {
        return false;
    }
    let right_end = run_end(chars, sep + 1);
    right_end == sep + 5 && chars.get(right_end) == Some(&'年')
}

/// Notes a four-digit number 1000–2099 read as a quantity where it could be a year.
fn ambiguous_year(chars: &[char], i: usize, token: &NumberToken, hanzi: &str, said: &mut Said) {
    let digits = token.integer();
    if !token.is_plain_integer() || digits.len() != 4 {
        return;
    }
    let v: u64 = digits.parse().unwrap_or(0);
    if !(1000..=2099).contains(&v) {
        return;
    }
    // A measure word or unit after it makes it a quantity beyond doubt.
    let next = chars.get(token.end).copied();
    let quantity_context = next.is_some_and(|c| {
        is_range_sep(c)
            || c.is_ascii_alphabetic()
            || matches!(c, '*' | '×')
            || (super::hanzi::is_han(c) && !matches!(c, '是' | '的' | '在' | '和' | '与'))
            || c == '%'
    }) || unit(chars, token.end).is_some()
        || i.checked_sub(1)
            .and_then(|j| chars.get(j))
            .is_some_and(|c| matches!(c, '¥' | '￥' | '$' | '€' | '£'));
    if !quantity_context {
        said.notes.push(format!(
            "\"{digits}\" at character {i} could be a year or a quantity: read as the quantity \
             {hanzi}, as TTS front ends do without a year word; write {digits}年 for the year"
        ));
    }
}

/// A unit at `at` (after at most one space for units of two or more characters): its end
/// and what it says.
fn unit(chars: &[char], at: usize) -> Option<(usize, &'static str)> {
    let spaced = chars.get(at) == Some(&' ');
    let start = if spaced { at + 1 } else { at };
    let rest = chars.get(start..)?;
    UNITS.iter().find_map(|&(written, word)| {
        let n = written.chars().count();
        let matches = rest.len() >= n && rest.iter().take(n).copied().eq(written.chars());
        let letter_after = rest.get(n).is_some_and(char::is_ascii_alphabetic);
        let one_letter = n == 1 && written.is_ascii();
        (matches && !letter_after && !(spaced && one_letter)).then_some((start + n, word))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn width_folding() {
        assert_eq!(fold_width('３'), '3');
        assert_eq!(fold_width('Ｗ'), 'W');
        assert_eq!(fold_width('＋'), '+');
        assert_eq!(fold_width('−'), '-');
        assert_eq!(fold_width('中'), '中');
    }

    #[test]
    fn units_are_longest_first() {
        for (k, (a, _)) in UNITS.iter().enumerate() {
            for (b, _) in UNITS.iter().skip(k + 1) {
                assert!(!b.starts_with(a), "{b} after its prefix {a}");
            }
        }
    }
}
