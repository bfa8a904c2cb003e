//! Praat TextGrid files, in the long ("ooTextFile" with `xmin = …` labels) or short (values
//! only) text format, as Praat and the Montreal Forced Aligner write them.
//!
//! Both formats are the same sequence of values; the long one adds labels. So the reader
//! tokenises the file into numbers, quoted strings (`""` is an escaped quote) and `<flags>`,
//! skipping labels, `[index]` brackets and `!` comments, and then reads the values in order:
//! the header strings `ooTextFile` / `TextGrid`, the grid's xmin and xmax, `<exists>`, the tier
//! count, and per tier its class, name, xmin, xmax and items (intervals: xmin, xmax, text;
//! points of a `TextTier`: time, mark — skipped). Errors name the line of the offending value.
//!
//! The tier read is the one asked for, else the tier named `words` (or `<speaker> - words`),
//! else the first interval tier. Empty intervals and `sil`/`sp`/`<eps>` are silence (see
//! [`TimingEntry::is_silence`]).

use super::{EntryLocation, TimingEntry, TimingError};

#[derive(Debug, Clone, PartialEq)]
enum Token {
    Number(f64),
    Text(String),
    Flag(String),
}

#[derive(Debug, Clone)]
struct Located {
    token: Token,
    line: usize,
}

fn tokenize(source_name: &str, text: &str) -> Result<Vec<Located>, TimingError> {
    let error = |line: usize, message: String| TimingError::TextGrid {
        source_name: source_name.to_string(),
        line,
        message,
    };
    let mut tokens = Vec::new();
    let mut line = 1;
    let mut chars = text.chars().peekable();
    // After `=` comes a value: a number, a string or a flag. A bare word there (`xmin = NaN`)
    // is an error on its own line, not a label to skip (which reported the next value's line).
    let mut expect_value = false;
    while let Some(c) = chars.next() {
        let was_expecting = std::mem::take(&mut expect_value);
        match c {
            '\n' => line += 1,
            '=' => expect_value = true,
            ' ' | '\t' | '\r' => expect_value = was_expecting,
            c if was_expecting && c.is_alphabetic() => {
                let mut word = String::from(c);
                while let Some(&next) = chars.peek().filter(|n| !n.is_whitespace()) {
                    word.push(next);
                    chars.next();
                }
                return Err(error(
                    line,
                    format!("`{word}` is not a value (expected a number or a quoted string)"),
                ));
            }
            '"' => {
                let start_line = line;
                let text = quoted(&mut chars, &mut line)
                    .ok_or_else(|| error(start_line, "unterminated string".to_string()))?;
                tokens.push(Located {
                    token: Token::Text(text),
                    line: start_line,
                });
            }
            '!' => {
                for c in chars.by_ref() {
                    if c == '\n' {
                        line += 1;
                        break;
                    }
                }
            }
            '[' => {
                for c in chars.by_ref() {
                    match c {
                        ']' => break,
                        '\n' => line += 1,
                        _ => {}
                    }
                }
            }
            '<' => {
                let mut flag = String::new();
                for c in chars.by_ref() {
                    if c == '>' {
                        break;
                    }
                    if c == '\n' {
                        return Err(error(line, format!("unterminated flag `<{flag}`")));
                    }
                    flag.push(c);
                }
                tokens.push(Located {
                    token: Token::Flag(flag),
                    line,
                });
            }
            c if c.is_ascii_digit() || matches!(c, '-' | '+' | '.') => {
                let value = number(c, &mut chars)
                    .map_err(|word| error(line, format!("`{word}` is not a number")))?;
                tokens.push(Located {
                    token: Token::Number(value),
                    line,
                });
            }
            // Labels (`xmin =`, `item`, `intervals:`, `class =`, …) and spacing.
            _ => {}
        }
    }
    Ok(tokens)
}

/// The rest of a quoted string after its opening `"` (`""` is a quote), counting the lines it
/// spans into `line`; `None` when it never ends.
fn quoted(
    chars: &mut std::iter::Peekable<std::str::Chars<'_>>,
    line: &mut usize,
) -> Option<String> {
    let mut s = String::new();
    loop {
        match chars.next()? {
            '"' if chars.peek() == Some(&'"') => {
                chars.next();
                s.push('"');
            }
            '"' => return Some(s),
            c => {
                if c == '\n' {
                    *line += 1;
                }
                s.push(c);
            }
        }
    }
}

/// The number that starts with `first`; `Err` with the word as written when it is none
/// (`1.2.3`, or letters glued to it: `0.69x8776`).
fn number(
    first: char,
    chars: &mut std::iter::Peekable<std::str::Chars<'_>>,
) -> Result<f64, String> {
    let mut number = String::from(first);
    while let Some(&next) = chars.peek() {
        if next.is_ascii_digit() || matches!(next, '.' | 'e' | 'E' | '-' | '+') {
            number.push(next);
            chars.next();
        } else {
            break;
        }
    }
    if chars
        .peek()
        .is_some_and(|n| n.is_alphanumeric() || *n == '_')
    {
        while let Some(&next) = chars.peek().filter(|n| !n.is_whitespace()) {
            number.push(next);
            chars.next();
        }
        return Err(number);
    }
    number.parse().map_err(|_| number)
}

/// A cursor over the tokens, with errors that say what was expected.
struct Reader<'a> {
    source_name: &'a str,
    tokens: &'a [Located],
    next: usize,
    /// The file's last line, where an unexpected end is reported.
    end_line: usize,
}

impl Reader<'_> {
    fn error(&self, line: usize, message: String) -> TimingError {
        TimingError::TextGrid {
            source_name: self.source_name.to_string(),
            line,
            message,
        }
    }

    fn take(&mut self, what: &str) -> Result<&Located, TimingError> {
        let Some(token) = self.tokens.get(self.next) else {
            return Err(self.error(
                self.end_line,
                format!("the file ends where {what} was expected (truncated?)"),
            ));
        };
        self.next += 1;
        Ok(token)
    }

    fn number(&mut self, what: &str) -> Result<(f64, usize), TimingError> {
        let located = self.take(what)?.clone();
        match located.token {
            Token::Number(value) => Ok((value, located.line)),
            other => Err(self.error(
                located.line,
                format!("expected {what} (a number), found {}", describe(&other)),
            )),
        }
    }

    fn count(&mut self, what: &str) -> Result<usize, TimingError> {
        let (value, line) = self.number(what)?;
        if value.fract() != 0.0 || !(0.0..=1e9).contains(&value) {
            return Err(self.error(line, format!("{what} {value} is not a count")));
        }
        Ok(value as usize)
    }

    fn text(&mut self, what: &str) -> Result<(String, usize), TimingError> {
        let located = self.take(what)?.clone();
        match located.token {
            Token::Text(s) => Ok((s, located.line)),
            other => Err(self.error(
                located.line,
                format!(
                    "expected {what} (a quoted string), found {}",
                    describe(&other)
                ),
            )),
        }
    }
}

fn describe(token: &Token) -> String {
    match token {
        Token::Number(v) => format!("the number {v}"),
        Token::Text(s) => format!("the string \"{s}\""),
        Token::Flag(f) => format!("<{f}>"),
    }
}

struct Tier {
    name: String,
    entries: Vec<TimingEntry>,
}

pub(crate) fn parse(
    source_name: &str,
    text: &str,
    tier: Option<&str>,
) -> Result<Vec<TimingEntry>, TimingError> {
    if text.starts_with("ooBinaryFile") {
        return Err(TimingError::TextGrid {
            source_name: source_name.to_string(),
            line: 1,
            message: "a binary TextGrid; save it from Praat as a text file".to_string(),
        });
    }
    let tokens = tokenize(source_name, text)?;
    let mut r = Reader {
        source_name,
        tokens: &tokens,
        next: 0,
        end_line: text.lines().count().max(1),
    };
    let (file_type, line) = r.text("the file type \"ooTextFile\"")?;
    if file_type != "ooTextFile" {
        return Err(r.error(
            line,
            format!("file type is \"{file_type}\", not \"ooTextFile\": not a Praat text file"),
        ));
    }
    let (class, line) = r.text("the object class \"TextGrid\"")?;
    if class != "TextGrid" {
        return Err(r.error(
            line,
            format!("object class is \"{class}\", not \"TextGrid\""),
        ));
    }
    r.number("the grid's xmin")?;
    r.number("the grid's xmax")?;
    let located = r.take("<exists>")?.clone();
    let tiers_exist = match &located.token {
        Token::Flag(flag) if flag == "exists" => true,
        Token::Flag(flag) if flag == "absent" => false,
        other => {
            return Err(r.error(
                located.line,
                format!("expected <exists> or <absent>, found {}", describe(other)),
            ));
        }
    };
    let mut tiers = Vec::new();
    if tiers_exist {
        let n_tiers = r.count("the number of tiers")?;
        for _ in 0..n_tiers {
            let (class, class_line) = r.text("a tier class")?;
            if class != "IntervalTier" && class != "TextTier" {
                return Err(r.error(
                    class_line,
                    format!("unknown tier class \"{class}\" (expected IntervalTier or TextTier)"),
                ));
            }
            let (name, _) = r.text("a tier name")?;
            r.number("the tier's xmin")?;
            r.number("the tier's xmax")?;
            match class.as_str() {
                "IntervalTier" => {
                    let n = r.count("the number of intervals")?;
                    let mut entries = Vec::with_capacity(n.min(1 << 16));
                    for k in 0..n {
                        let (start_s, line) = r.number("an interval's xmin")?;
                        let (end_s, _) = r.number("an interval's xmax")?;
                        let (text, _) = r.text("an interval's text")?;
                        entries.push(TimingEntry {
                            text,
                            start_s,
                            end_s,
                            location: EntryLocation::Interval {
                                line,
                                interval: k + 1,
                            },
                        });
                    }
                    tiers.push(Tier { name, entries });
                }
                _ => {
                    let n = r.count("the number of points")?;
                    for _ in 0..n {
                        r.number("a point's time")?;
                        r.text("a point's mark")?;
                    }
                }
            }
        }
    }
    choose_tier(source_name, tiers, tier)
}

fn choose_tier(
    source_name: &str,
    tiers: Vec<Tier>,
    wanted: Option<&str>,
) -> Result<Vec<TimingEntry>, TimingError> {
    let names = || {
        tiers
            .iter()
            .map(|t| format!("`{}`", t.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let index = match wanted {
        Some(wanted) => tiers
            .iter()
            .position(|t| t.name.trim() == wanted.trim())
            .ok_or_else(|| TimingError::Tier {
                source_name: source_name.to_string(),
                message: if tiers.is_empty() {
                    format!("no interval tier `{wanted}`: the file has no interval tiers")
                } else {
                    format!("no interval tier `{wanted}`; interval tiers: {}", names())
                },
            })?,
        None => {
            let is_words = |t: &Tier| {
                let name = t.name.trim().to_lowercase();
                name == "words" || name.ends_with(" - words")
            };
            tiers.iter().position(is_words).unwrap_or(0)
        }
    };
    tiers
        .into_iter()
        .nth(index)
        .map(|t| t.entries)
        .ok_or_else(|| TimingError::Tier {
            source_name: source_name.to_string(),
            message: "the TextGrid has no interval tier".to_string(),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_skip_labels_brackets_and_comments() {
        let tokens = tokenize(
            "t",
            "item [1]:\n  xmin = 0.5 ! comment \"x\"\n text = \"a \"\"b\"\"\"",
        )
        .unwrap();
        let kinds: Vec<Token> = tokens.iter().map(|t| t.token.clone()).collect();
        assert_eq!(
            kinds,
            vec![Token::Number(0.5), Token::Text("a \"b\"".to_string())]
        );
        assert_eq!(tokens[0].line, 2);
        assert_eq!(tokens[1].line, 3);
        assert!(
            tokenize("t", "\"open")
                .unwrap_err()
                .to_string()
                .contains("line 1")
        );
        assert!(
            tokenize("t", "\n1.2.3")
                .unwrap_err()
                .to_string()
                .contains("line 2")
        );
    }

    /// Issue 16: `xmin = NaN` on line 2 was reported at the next value's line as "found the
    /// string"; `0.69x8776` at the next line.
    #[test]
    fn a_bad_value_is_reported_on_its_own_line() {
        let text = "xmin = 0\nxmin = NaN\nxmax = 1.0\ntext = \"好\"\n";
        let message = tokenize("t", text).unwrap_err().to_string();
        assert!(
            message.contains("line 2") && message.contains("`NaN` is not a value"),
            "{message}"
        );
        let message = tokenize("t", "a = 1\nxmin = 0.69x8776\nxmax = 2\n")
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("line 2") && message.contains("`0.69x8776`"),
            "{message}"
        );
        // Labels without `=` and values after it still read.
        let tokens =
            tokenize("t", "tiers? <exists>\nsize = 1\nclass = \"IntervalTier\"\n").unwrap();
        assert_eq!(tokens.len(), 3);
    }
}
