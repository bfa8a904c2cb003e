//! Builds the lexicon table (`src/text/lexicon_table.rs` describes the layout) from
//! `data/lexicon.txt` at compile time, so that no start-up parses its 168,000 lines: the table
//! is embedded with `include_bytes!` and read in place.

#[path = "src/text/lexicon_table.rs"]
#[allow(dead_code)]
mod lexicon_table;

use std::path::PathBuf;

fn main() {
    println!("cargo::rerun-if-changed=data/lexicon.txt");
    println!("cargo::rerun-if-changed=src/text/lexicon_table.rs");
    let data = match std::fs::read_to_string("data/lexicon.txt") {
        Ok(d) => d,
        Err(e) => {
            println!("cargo::error=cannot read data/lexicon.txt: {e}");
            return;
        }
    };
    // The syllables are checked against the phonology when the table is opened (a test checks
    // every one parses); here, a spelling of lower-case letters and a tone digit.
    let syllable_ok = |s: &str| {
        let (body, tone) = s.split_at(s.len().saturating_sub(1));
        !body.is_empty()
            && body.bytes().all(|b| b.is_ascii_lowercase() || b == b':')
            && matches!(tone, "0" | "1" | "2" | "3" | "4" | "5")
    };
    let table = lexicon_table::build(&data, &syllable_ok);
    let Some(out) = std::env::var_os("OUT_DIR").map(PathBuf::from) else {
        println!("cargo::error=OUT_DIR is not set");
        return;
    };
    if let Err(e) = std::fs::write(out.join("lexicon.bin"), table) {
        println!("cargo::error=cannot write lexicon.bin: {e}");
    }
}
