//! The head-model fuzz corpus (`fuzz/corpus/model_toml/`, minimised with `cargo fuzz cmin`) and
//! the inputs that once failed (`fuzz/regressions/model_toml/`), fed through
//! [`HeadModel::from_toml_str`] as the fuzz target `fuzz/fuzz_targets/model_toml.rs` does: a
//! bounded, deterministic run of the fuzzer in every `cargo test`. A missing directory is
//! skipped with a printed reason.

use std::path::Path;

use sim::model::HeadModel;

#[test]
fn model_toml_corpus() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let mut inputs = Vec::new();
    for dir in ["corpus", "regressions"] {
        let dir = root.join(dir).join("model_toml");
        let Ok(entries) = std::fs::read_dir(&dir) else {
            println!("skipped {}: no such directory", dir.display());
            continue;
        };
        for entry in entries {
            let path = entry.expect("directory entry").path();
            if path.is_file() {
                inputs.push(path);
            }
        }
    }
    inputs.sort();
    println!("model_toml: {} inputs", inputs.len());
    for path in inputs {
        let bytes = std::fs::read(&path).expect("readable corpus file");
        let Ok(text) = std::str::from_utf8(&bytes) else {
            continue;
        };
        let outcome = std::panic::catch_unwind(|| HeadModel::from_toml_str("fuzz.toml", text));
        assert!(outcome.is_ok(), "model_toml: {} panicked", path.display());
    }
}
