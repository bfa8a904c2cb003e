//! The lexicon's binary layout, and its builder from `lexicon.txt`.
//!
//! Shared, source for source, by `lipcore/build.rs` (which builds the embedded table at compile
//! time, so no start-up parses the 168,000 lines) and by [`PhraseDictionary::parse`] (which
//! builds the same bytes at run time from any text, for tests). Plain `std`, no crate
//! dependencies, so the build script can `#[path]`-include it.
//!
//! [`PhraseDictionary::parse`]: super::polyphone::PhraseDictionary
//!
//! # Layout (all little-endian)
//! - header, [`HEADER`] bytes: `LEX1`, u32 entries `n`, u32 reading slots `r`, u32 bytes of
//!   word text `w`, u32 bytes of syllable text `s`, u64 total count, u32 longest word in
//!   characters, u32 rejected lines, u32 first characters `f`;
//! - `f` pairs of u32 (a first character, the index of its first entry), ascending: the
//!   entries of the words that start with a character are those from its index to the next's;
//! - `n` u64 keys ([`key3`] of each word), ascending with the words;
//! - `n` entries of [`ENTRY`] bytes: u32 byte offset of the word in the word text, u32 count,
//!   u32 first reading slot, u8 word length in bytes, u8 reading length in syllables (0: the
//!   characters' defaults), u8 1 if the word is in the phrase dictionary, u8 0;
//! - `r` u16 reading slots, each an index into the syllables;
//! - `w` bytes of word text (the words, concatenated);
//! - `s` bytes of syllable text: the distinct tone-numbered syllables, `\n`-separated.

/// Bytes of the header.
pub const HEADER: usize = 40;
/// Bytes of one entry.
pub const ENTRY: usize = 16;
/// The magic number.
pub const MAGIC: &[u8; 4] = b"LEX1";

/// The first three characters of `word` packed into 21 bits each, first character highest, a
/// missing character 0: for any two words, the order of their keys is the order of their first
/// three characters.
pub fn key3(word: &str) -> u64 {
    let mut chars = word.chars().map(|c| u64::from(u32::from(c)));
    let mut key = 0;
    for _ in 0..3 {
        key = (key << 21) | chars.next().unwrap_or(0);
    }
    key
}

/// Builds the table of `data` (lines `WORD<TAB>COUNT[<TAB>=|READING …]` after a `TOTAL<TAB>N`
/// line; `#` comments; format in `build_lexicon.py`). A line that does not parse, or that is not
/// after the previous word in order, is left out and counted as rejected. `syllable_ok` says
/// whether a tone-numbered syllable is one.
pub fn build(data: &str, syllable_ok: &dyn Fn(&str) -> bool) -> Vec<u8> {
    let mut lines = data
        .split('\n')
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    let mut rejected: u32 = 0;
    let total = match lines
        .next()
        .and_then(|l| l.strip_prefix("TOTAL\t"))
        .and_then(|t| t.parse::<u64>().ok())
        .filter(|&t| t > 0)
    {
        Some(t) => t,
        None => {
            // Without a total no count means anything: every word keeps count 1 of 1.
            rejected += 1;
            1
        }
    };
    let mut keys: Vec<u64> = Vec::new();
    let mut entries: Vec<u8> = Vec::new();
    let mut slots: Vec<u16> = Vec::new();
    let mut words = String::new();
    let mut syllables: Vec<&str> = Vec::new();
    let mut syllable_ids: std::collections::HashMap<&str, u16> = std::collections::HashMap::new();
    let mut previous: Option<(u64, &str)> = None;
    let mut max_chars: u32 = 1;
    for line in lines {
        let Some((word, count, reading)) = parse_line(line) else {
            rejected += 1;
            continue;
        };
        let key = key3(word);
        let chars = word.chars().count();
        let increasing = previous.is_none_or(|(k, p)| k < key || (k == key && p < word));
        let mut ids = Vec::new();
        let ok_reading = match reading {
            Some(r) if r != "=" => {
                let parts: Vec<&str> = r.split(' ').collect();
                chars >= 2
                    && parts.len() == chars
                    && parts.iter().all(|p| {
                        if !syllable_ok(p) {
                            return false;
                        }
                        let next = syllables.len();
                        let id = *syllable_ids.entry(p).or_insert_with(|| {
                            syllables.push(p);
                            next as u16
                        });
                        ids.push(id);
                        true
                    })
            }
            _ => true,
        };
        let (Ok(word_len), Ok(reading_len), Ok(start), Ok(slot)) = (
            u8::try_from(word.len()),
            u8::try_from(ids.len()),
            u32::try_from(words.len()),
            u32::try_from(slots.len()),
        ) else {
            rejected += 1;
            continue;
        };
        if !increasing || !ok_reading {
            rejected += 1;
            continue;
        }
        previous = Some((key, word));
        max_chars = max_chars.max(chars as u32);
        keys.push(key);
        entries.extend_from_slice(&start.to_le_bytes());
        entries.extend_from_slice(&count.to_le_bytes());
        entries.extend_from_slice(&slot.to_le_bytes());
        entries.extend_from_slice(&[word_len, reading_len, u8::from(reading.is_some()), 0]);
        slots.extend_from_slice(&ids);
        words.push_str(word);
    }
    let syllable_text = syllables.join("\n");
    let mut firsts: Vec<(u32, u32)> = Vec::new();
    for (i, &k) in keys.iter().enumerate() {
        let c = (k >> 42) as u32;
        if firsts.last().is_none_or(|&(f, _)| f != c) {
            firsts.push((c, i as u32));
        }
    }
    let mut out = Vec::with_capacity(
        HEADER + keys.len() * (8 + ENTRY) + slots.len() * 2 + words.len() + syllable_text.len(),
    );
    out.extend_from_slice(MAGIC);
    for n in [keys.len(), slots.len(), words.len(), syllable_text.len()] {
        out.extend_from_slice(&(n as u32).to_le_bytes());
    }
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&max_chars.to_le_bytes());
    out.extend_from_slice(&rejected.to_le_bytes());
    out.extend_from_slice(&(firsts.len() as u32).to_le_bytes());
    for (c, i) in &firsts {
        out.extend_from_slice(&c.to_le_bytes());
        out.extend_from_slice(&i.to_le_bytes());
    }
    for k in &keys {
        out.extend_from_slice(&k.to_le_bytes());
    }
    out.extend_from_slice(&entries);
    for s in &slots {
        out.extend_from_slice(&s.to_le_bytes());
    }
    out.extend_from_slice(words.as_bytes());
    out.extend_from_slice(syllable_text.as_bytes());
    out
}

/// One line: the word, its count, and its reading field (`=` or syllables), if any.
fn parse_line(line: &str) -> Option<(&str, u32, Option<&str>)> {
    let mut fields = line.split('\t');
    let word = fields.next().filter(|w| !w.is_empty())?;
    let count = fields.next()?;
    let reading = fields.next();
    if fields.next().is_some() {
        return None;
    }
    // `~` marks an imputed count.
    let digits = count.strip_prefix('~').unwrap_or(count);
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let count = digits.parse::<u32>().ok().filter(|&c| c > 0)?;
    if reading.is_some_and(str::is_empty) {
        return None;
    }
    Some((word, count, reading))
}
