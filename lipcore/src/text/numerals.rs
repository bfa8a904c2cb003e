//! Digit strings read as Chinese numerals.
//!
//! A number token is a run of digits (ASCII `0-9`; full-width `０-９` are folded to ASCII
//! before reading), optionally with `,` thousands groups (`1,000,000`: 1–3 digits, then groups
//! of exactly 3), one decimal part (`.` or `．` followed by digits), a trailing `%`/`％` or
//! `‰`, and a leading `-`/`－`/`−` (when not after a digit or letter). It is read by these
//! rules, first match wins (times, dates, ranges, scores, units and the like around numbers
//! are [`super::normalize`]'s):
//!
//! 1. **Years**, read digit by digit with 一 for 1 and 零 for 0: exactly four digits followed
//!    by 年 (`1998年` 一九九八年, `2008年` 二零零八年) or by 款 届 级 版 赛季 (`2024款`
//!    二零二四款, `2023届`), and two digits followed by 年 and a month (`86年8月` 八六年八月).
//! 2. **Codes**, read digit by digit with 幺 (yāo) for 1 (or 一 if
//!    [`NumeralConfig::one_as_yao_in_codes`] is off) and 零 for 0:
//!    - a leading zero (`007`, `0571`; not `0` alone or `0.5`);
//!    - more than [`NumeralConfig::max_place_value_digits`] digits (default 9: `13812345678`);
//!    - three or more digits followed by 号 室 路 房 (room, house and route numbers:
//!      `302室` 三零二室, `101路`);
//!    - three or more digits right after a capital Latin letter (flight and train numbers:
//!      `CA1234` … 幺二三四, `G1234`);
//!    - three or more digits right after a word naming a code (with an optional 是/为/：between): 电话
//!      号码 手机 编号 尾号 账号 密码 邮编 车牌 工号 学号 房间 航班 车次 验证码 分机 区号
//!      热线 拨打 致电 呼叫 座位 门牌 身份证 单号 订单 客服 — or any word ending in 号 (房间号,
//!      型号, QQ号): `电话是12345678`, `请拨打110` 幺幺零, `房间号是302` 三零二.
//! 3. **Quantities** otherwise, by place value up to 亿 (10⁸): `12` 十二, `105` 一百零五, `110`
//!    一百一十, `1005` 一千零五, `10010` 一万零一十, `200000` 二十万, `100000000` 一亿. A
//!    leading 1 before 十 is dropped (`15` 十五, `150000` 十五万). A leading 2 before 百 千 万
//!    亿 is 两 (`200` 两百, `2000` 两千, `22000` 两万二千) when
//!    [`NumeralConfig::two_as_liang`] is on, 二 elsewhere (`12` 十二, `1200` 一千二百).
//!    一 before 百 千 takes yì and before 万 亿 yí when tone sandhi is on. A four-digit
//!    number from 1000 to 2099 without a year context is read as a quantity, as TTS front ends
//!    do, with a diagnostic that it could be a year ([`super::normalize`] reports it).
//! 4. A **decimal part** is read digit by digit after 点 (`3.14` 三点一四, `0.5` 零点五); the
//!    integer part follows rules 2–3.
//! 5. **Percent** and **per mille**: 百分之 / 千分之 before the number (`50%` 百分之五十,
//!    `3.5%` 百分之三点五, `5‰` 千分之五).
//! 6. **Negative**: 负 before the number (`-5` 负五, `-2.3%` 负百分之二点三); a negative
//!    temperature is 零下 ([`super::normalize`]: `-5℃` 零下五摄氏度).

use serde::{Deserialize, Serialize};

use super::Reading;
use crate::phonology::{PlainSyllable, Tone};

/// How digit strings are read.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NumeralConfig {
    /// Integer parts with more digits than this (at most 12, the reach of 千亿) are read digit
    /// by digit as codes. Default 9:
    /// place value reaches 九亿九千九百九十九万… (just under 10⁹), and longer strings in
    /// everyday text are phone numbers, IDs and codes (mobile numbers have 11 digits).
    pub max_place_value_digits: usize,
    /// Read 1 as 幺 (yāo) in codes. Default `true`: the mainland convention for phone, room and
    /// route numbers, where yī would be confused with qī.
    pub one_as_yao_in_codes: bool,
    /// Read a leading 2 before 百 千 万 亿 as 两. Default `true`: 两千 and 两万 are what
    /// speakers say; 二千 is formal or regional.
    pub two_as_liang: bool,
}

impl Default for NumeralConfig {
    fn default() -> Self {
        NumeralConfig {
            max_place_value_digits: 9,
            one_as_yao_in_codes: true,
            two_as_liang: true,
        }
    }
}

/// A scanned number token.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct NumberToken {
    /// One past its last character.
    pub(crate) end: usize,
    negative: bool,
    /// Integer digits (ASCII), separators removed.
    integer: String,
    /// Fraction digits (ASCII), if any.
    fraction: Option<String>,
    /// 百分之 (`%`) or 千分之 (`‰`) before the number.
    percent: Option<&'static str>,
}

impl NumberToken {
    /// The integer digits (ASCII).
    pub(crate) fn integer(&self) -> &str {
        &self.integer
    }

    /// True for a negative number.
    pub(crate) fn is_negative(&self) -> bool {
        self.negative
    }

    /// True for a plain integer: no sign, fraction or percent.
    pub(crate) fn is_plain_integer(&self) -> bool {
        !self.negative && self.fraction.is_none() && self.percent.is_none()
    }
}

/// The digit value of an ASCII or full-width digit.
pub(crate) fn digit_value(c: char) -> Option<u8> {
    match c {
        '0'..='9' => u8::try_from(u32::from(c) - u32::from('0')).ok(),
        '０'..='９' => u8::try_from(u32::from(c) - u32::from('０')).ok(),
        _ => None,
    }
}

fn ascii_digit(c: char) -> Option<char> {
    digit_value(c).map(|d| char::from(b'0' + d))
}

/// Scans a number token starting at `start` (a digit, or a minus sign before one).
pub(crate) fn scan(chars: &[char], start: usize) -> Option<NumberToken> {
    let at = |i: usize| chars.get(i).copied();
    let mut i = start;
    let negative = matches!(at(i), Some('-' | '－' | '−'));
    if negative {
        i += 1;
    }
    let mut integer = String::new();
    while let Some(d) = at(i).and_then(ascii_digit) {
        integer.push(d);
        i += 1;
    }
    if integer.is_empty() {
        return None;
    }
    // Thousands groups: 1–3 digits, then ",ddd" groups not followed by another digit.
    if integer.len() <= 3 {
        loop {
            let group: Option<String> = (1..=3).map(|k| at(i + k).and_then(ascii_digit)).collect();
            let (Some(','), Some(group)) = (at(i), group) else {
                break;
            };
            if at(i + 4).and_then(ascii_digit).is_some() {
                break;
            }
            integer.push_str(&group);
            i += 4;
        }
    }
    let mut fraction = None;
    if matches!(at(i), Some('.' | '．')) && at(i + 1).and_then(ascii_digit).is_some() {
        let mut f = String::new();
        i += 1;
        while let Some(d) = at(i).and_then(ascii_digit) {
            f.push(d);
            i += 1;
        }
        fraction = Some(f);
    }
    let percent = match at(i) {
        Some('%' | '％') => Some("百分之"),
        Some('‰') => Some("千分之"),
        _ => None,
    };
    if percent.is_some() {
        i += 1;
    }
    Some(NumberToken {
        end: i,
        negative,
        integer,
        fraction,
        percent,
    })
}

/// Place value reaches 千亿 (under 10¹²): longer integers are always codes.
const MAX_PLACE_VALUE_DIGITS: usize = 12;

/// Words after which a number is a code (rule 2).
const CODE_WORDS: &[&str] = &[
    "电话",
    "号码",
    "手机",
    "编号",
    "尾号",
    "账号",
    "密码",
    "邮编",
    "车牌",
    "工号",
    "学号",
    "房间",
    "航班",
    "车次",
    "验证码",
    "分机",
    "区号",
    "热线",
    "拨打",
    "致电",
    "呼叫",
    "座位",
    "门牌",
    "身份证",
    "单号",
    "订单",
    "客服",
    "拨",
];

/// Words after four digits that make them a year (rule 1).
const YEAR_WORDS: &[&str] = &["年", "款", "届", "级", "版", "赛季"];

/// How the integer part is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Style {
    Year,
    Code,
    Quantity,
}

/// The token as Han numerals, and the style its integer part was read in.
pub(crate) fn hanzi(
    token: &NumberToken,
    chars: &[char],
    start: usize,
    config: &NumeralConfig,
) -> (String, Style) {
    let next = chars
        .get(token.end..)
        .and_then(|rest| rest.iter().find(|c| !c.is_whitespace()))
        .copied();
    let n = token.integer.len();
    let plain_integer = token.is_plain_integer();
    let after_capital = start
        .checked_sub(1)
        .and_then(|j| chars.get(j))
        .is_some_and(char::is_ascii_uppercase);
    let year = plain_integer
        && ((n == 4 && followed_by_any(chars, token.end, YEAR_WORDS))
            || (n == 2 && two_digit_year(chars, token.end)));
    let style = if year {
        Style::Year
    } else if (n > 1 && token.integer.starts_with('0'))
        || n > config.max_place_value_digits.min(MAX_PLACE_VALUE_DIGITS)
        || (plain_integer && n >= 3 && matches!(next, Some('号' | '室' | '路' | '房')))
        || (plain_integer && n >= 3 && after_capital)
        || (n >= 3 && after_code_word(chars, start))
    {
        Style::Code
    } else {
        Style::Quantity
    };
    let mut hanzi = String::new();
    if token.negative {
        hanzi.push('负');
    }
    if let Some(percent) = token.percent {
        hanzi.push_str(percent);
    }
    match style {
        Style::Year => hanzi.extend(token.integer.chars().map(|d| digit_hanzi(d, false))),
        Style::Code => hanzi.extend(
            token
                .integer
                .chars()
                .map(|d| digit_hanzi(d, config.one_as_yao_in_codes)),
        ),
        Style::Quantity => {
            let value = token.integer.parse::<u64>().unwrap_or(0);
            hanzi.push_str(&place_value(value, config.two_as_liang).unwrap_or_default());
        }
    }
    if let Some(fraction) = &token.fraction {
        hanzi.push('点');
        hanzi.extend(fraction.chars().map(|d| digit_hanzi(d, false)));
    }
    (hanzi, style)
}

fn after_code_word(chars: &[char], start: usize) -> bool {
    let mut end = start;
    // Skip spaces and one linking 是/为/：.
    while end > 0 && chars.get(end - 1).is_some_and(|c| c.is_whitespace()) {
        end -= 1;
    }
    if end > 0 && matches!(chars.get(end - 1), Some('是' | '为' | '：' | ':')) {
        end -= 1;
    }
    while end > 0 && chars.get(end - 1).is_some_and(|c| c.is_whitespace()) {
        end -= 1;
    }
    // A word ending in 号 (房间号, 型号, QQ号), not a number's 号 (3号).
    let hao_word = end >= 2
        && chars.get(end - 1) == Some(&'号')
        && chars
            .get(end - 2)
            .is_some_and(|&c| super::hanzi::is_han(c) || c.is_ascii_alphabetic());
    hao_word
        || CODE_WORDS.iter().any(|word| {
            let n = word.chars().count();
            end >= n
                && chars
                    .get(end - n..end)
                    .is_some_and(|window| window.iter().copied().eq(word.chars()))
        })
}

/// True if 年 at `at` is followed by a month (`86年8月`): two digits before it are a year.
fn two_digit_year(chars: &[char], at: usize) -> bool {
    if chars.get(at) != Some(&'年') {
        return false;
    }
    let mut i = at + 1;
    let digits = chars
        .get(i..)
        .unwrap_or_default()
        .iter()
        .take_while(|c| c.is_ascii_digit())
        .count();
    i += digits;
    (1..=2).contains(&digits) && chars.get(i) == Some(&'月')
}

/// True if the text at `at` (after spaces) starts with one of `words`.
pub(crate) fn followed_by_any(chars: &[char], at: usize, words: &[&str]) -> bool {
    let mut i = at;
    while chars.get(i).is_some_and(|c| c.is_whitespace()) {
        i += 1;
    }
    let rest = chars.get(i..).unwrap_or_default();
    words.iter().any(|w| {
        let mut r = rest.iter();
        w.chars().all(|c| r.next() == Some(&c))
    })
}

/// The Han numeral of an ASCII digit, 1 as 幺 when `one_as_yao` (codes, phone numbers).
pub(crate) fn digit_hanzi(d: char, one_as_yao: bool) -> char {
    match d {
        '0' => '零',
        '1' if one_as_yao => '幺',
        '1' => '一',
        '2' => '二',
        '3' => '三',
        '4' => '四',
        '5' => '五',
        '6' => '六',
        '7' => '七',
        '8' => '八',
        _ => '九',
    }
}

/// The place-value reading of `n` in Han numerals (`105` → 一百零五), for `n` below 10¹²
/// (千亿); `None` above. `two_as_liang` reads a leading 2 before 百 千 万 亿 as 两.
///
/// ```
/// use lipcore::text::numerals::place_value;
/// assert_eq!(place_value(0, true).unwrap(), "零");
/// assert_eq!(place_value(12, true).unwrap(), "十二");
/// assert_eq!(place_value(105, true).unwrap(), "一百零五");
/// assert_eq!(place_value(2000, true).unwrap(), "两千");
/// assert_eq!(place_value(2000, false).unwrap(), "二千");
/// assert_eq!(place_value(100_000_005, true).unwrap(), "一亿零五");
/// ```
pub fn place_value(n: u64, two_as_liang: bool) -> Option<String> {
    if n >= 1_000_000_000_000 {
        return None;
    }
    if n == 0 {
        return Some("零".to_string());
    }
    let groups = [
        (n / 100_000_000, '亿'),
        ((n / 10_000) % 10_000, '万'),
        (n % 10_000, ' '),
    ];
    let mut out = String::new();
    let mut zero_pending = false;
    for (g, unit) in groups {
        if g == 0 {
            if !out.is_empty() {
                zero_pending = true;
            }
            continue;
        }
        if !out.is_empty() && (zero_pending || g < 1000) {
            out.push('零');
        }
        zero_pending = false;
        let leading = out.is_empty();
        write_group(&mut out, g, leading, leading && two_as_liang, unit != ' ');
        if unit != ' ' {
            out.push(unit);
        }
    }
    Some(out)
}

/// Writes a group 1..=9999. `leading`: the group starts the number, so a 1 before 十 is
/// dropped. `liang`: a leading 2 before 百 or 千, or a lone leading 2 before the group's unit
/// 万 or 亿 (`has_unit`), is 两.
fn write_group(out: &mut String, g: u64, leading: bool, liang: bool, has_unit: bool) {
    const DIGITS: [char; 10] = ['零', '一', '二', '三', '四', '五', '六', '七', '八', '九'];
    let digits = [(g / 1000) % 10, (g / 100) % 10, (g / 10) % 10, g % 10];
    let units = ['千', '百', '十', ' '];
    let mut started = false;
    let mut zero_pending = false;
    for (&d, unit) in digits.iter().zip(units) {
        if d == 0 {
            if started {
                zero_pending = true;
            }
            continue;
        }
        if zero_pending {
            out.push('零');
            zero_pending = false;
        }
        let first = leading && !started;
        if !(first && d == 1 && unit == '十') {
            let before_unit = matches!(unit, '千' | '百') || (unit == ' ' && has_unit);
            if liang && first && d == 2 && before_unit {
                out.push('两');
            } else {
                out.push(
                    usize::try_from(d)
                        .ok()
                        .and_then(|d| DIGITS.get(d))
                        .copied()
                        .unwrap_or('零'),
                );
            }
        }
        if unit != ' ' {
            out.push(unit);
        }
        started = true;
    }
}

/// Readings of numeral characters; `sandhi` applies 一's tone change before 百 千 万 亿.
/// Other Han characters (units, 点, 到, 比, …) take their default reading.
pub(crate) fn readings(hanzi: &str, sandhi: bool) -> Vec<Reading> {
    let chars: Vec<char> = hanzi.chars().collect();
    let mut out = Vec::with_capacity(chars.len());
    for (i, &c) in chars.iter().enumerate() {
        let (spelling, tone) = match c {
            '零' => ("ling", Tone::Second),
            '一' => match (sandhi, chars.get(i + 1)) {
                (true, Some('百' | '千')) => ("yi", Tone::Fourth),
                (true, Some('万' | '亿')) => ("yi", Tone::Second),
                _ => ("yi", Tone::First),
            },
            '幺' => ("yao", Tone::First),
            '二' => ("er", Tone::Fourth),
            '两' => ("liang", Tone::Third),
            '三' => ("san", Tone::First),
            '四' => ("si", Tone::Fourth),
            '五' => ("wu", Tone::Third),
            '六' => ("liu", Tone::Fourth),
            '七' => ("qi", Tone::First),
            '八' => ("ba", Tone::First),
            '九' => ("jiu", Tone::Third),
            '十' => ("shi", Tone::Second),
            '百' => ("bai", Tone::Third),
            '千' => ("qian", Tone::First),
            '万' => ("wan", Tone::Fourth),
            '亿' => ("yi", Tone::Fourth),
            '点' => ("dian", Tone::Third),
            '负' => ("fu", Tone::Fourth),
            '分' => ("fen", Tone::First),
            '之' => ("zhi", Tone::First),
            other => {
                out.extend(super::polyphone::char_default(other));
                continue;
            }
        };
        if let Ok(syllable) = PlainSyllable::parse(spelling) {
            out.push(Reading {
                syllable,
                tone: Some(tone),
            });
        }
    }
    out
}

/// The Han numerals `digits` is read as under `config` (the rules of this module, without
/// context: no 年 or code word follows or precedes). `None` if `digits` is not a number token.
///
/// ```
/// use lipcore::text::numerals::{to_hanzi, NumeralConfig};
/// let c = NumeralConfig::default();
/// assert_eq!(to_hanzi("3.14", &c).unwrap(), "三点一四");
/// assert_eq!(to_hanzi("50%", &c).unwrap(), "百分之五十");
/// assert_eq!(to_hanzi("0571", &c).unwrap(), "零五七幺");
/// assert_eq!(to_hanzi("-1,200", &c).unwrap(), "负一千二百");
/// ```
pub fn to_hanzi(digits: &str, config: &NumeralConfig) -> Option<String> {
    let chars: Vec<char> = digits.chars().collect();
    let token = scan(&chars, 0)?;
    if token.end != chars.len() {
        return None;
    }
    Some(hanzi(&token, &chars, 0, config).0)
}
