//! The application's layering rule (see `src/lib.rs`): every module of `src/` imports only
//! modules of lower layers, so the import graph has no cycle, nothing outside `cmd/` uses
//! `crate::cmd`, and no subcommand imports another.
//!
//! The graph is read from the source: every `crate::NAME` path (in `use` items, expressions
//! and doc links alike, `crate::{a, b}` groups included) outside `#[cfg(test)]` test modules is
//! an edge from the file's module to `NAME`.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

/// The layers, lowest first, as `src/lib.rs` documents them.
const LAYERS: &[&[&str]] = &[
    &["io", "plot", "suite"],
    &["config", "record"],
    &["pipeline"],
    &["results"],
    &["load", "run_record", "check"],
    &["run_dir", "scenario", "summary"],
    &["report"],
    &["job"],
    &["cmd"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|layer| layer.contains(&module))
}

/// Every `.rs` file under `dir`, recursively, in a fixed order.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut entries: Vec<PathBuf> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            out.extend(rust_files(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
    out
}

/// The top-level module a file of `src/` belongs to (`src/record/rrd.rs` → `record`); `None`
/// for the crate roots.
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let relative = file.strip_prefix(src).ok()?;
    let first = relative.components().next()?.as_os_str().to_str()?;
    let name = first.strip_suffix(".rs").unwrap_or(first);
    (!matches!(name, "lib" | "main")).then(|| name.to_string())
}

/// `text` without its `#[cfg(test)] mod … { … }` blocks (test code may import anything).
fn without_test_modules(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        let after = &rest[at..];
        let Some(open) = after.find('{') else {
            return out;
        };
        let is_module = after[..open].contains("mod ");
        if !is_module {
            out.push_str("#[cfg(test)]");
            rest = &after["#[cfg(test)]".len()..];
            continue;
        }
        let mut depth = 0usize;
        let mut end = after.len();
        for (i, c) in after.char_indices().skip(open) {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = i + 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        rest = &after[end..];
    }
    out.push_str(rest);
    out
}

fn identifier_at(text: &str) -> String {
    text.chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect()
}

/// Every path `crate::A::B…` in `text`, as its segments after `crate` (groups expanded one
/// level: `crate::{a, b::c}` gives `[a]` and `[b, c]`).
fn crate_paths(text: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for (at, _) in text.match_indices("crate::") {
        let before = text[..at].chars().next_back();
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue; // `mycrate::`
        }
        let rest = &text[at + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            // Split the group at its top-level commas: `a, b::{c, d}` → `a`, `b::{c, d}`.
            let (mut depth, mut start) = (0usize, 0usize);
            let mut items = Vec::new();
            for (i, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => {
                        items.push(&group[start..i]);
                        break;
                    }
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        items.push(&group[start..i]);
                        start = i + 1;
                    }
                    _ => {}
                }
            }
            for item in items {
                let segments: Vec<String> = item
                    .trim()
                    .split("::")
                    .map(identifier_at)
                    .take_while(|s| !s.is_empty())
                    .take(2)
                    .collect();
                if !segments.is_empty() {
                    out.push(segments);
                }
            }
        } else {
            let segments: Vec<String> = rest
                .split("::")
                .map(identifier_at)
                .take_while(|s| !s.is_empty())
                .take(2)
                .collect();
            out.push(segments);
        }
    }
    out
}

#[test]
fn every_module_imports_only_lower_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let subcommands: Vec<String> = rust_files(&src.join("cmd"))
        .iter()
        .filter_map(|f| f.file_stem()?.to_str().map(str::to_string))
        .filter(|n| n != "mod")
        .collect();
    let mut problems = Vec::new();
    let mut edges: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for file in rust_files(&src) {
        let Some(module) = module_of(&src, &file) else {
            continue;
        };
        let shown = file.strip_prefix(&src).unwrap().display().to_string();
        let Some(own) = layer_of(&module) else {
            problems.push(format!(
                "{shown}: module `{module}` is in no layer; add it to LAYERS here and to the \
                 table in src/lib.rs"
            ));
            continue;
        };
        let text = without_test_modules(&fs::read_to_string(&file).unwrap());
        for path in crate_paths(&text) {
            let Some(target) = path.first() else { continue };
            if *target == module {
                // Within a module; for `cmd`, a subcommand must not use another.
                if module == "cmd"
                    && let Some(sub) = path.get(1)
                    && subcommands.contains(sub)
                    && file.file_stem().and_then(|s| s.to_str()) != Some(sub.as_str())
                {
                    problems.push(format!("{shown}: subcommand imports `crate::cmd::{sub}`"));
                }
                continue;
            }
            edges
                .entry(module.clone())
                .or_default()
                .push(target.clone());
            match layer_of(target) {
                Some(layer) if layer < own => {}
                Some(layer) => problems.push(format!(
                    "{shown}: `{module}` (layer {own}) imports `crate::{target}` (layer {layer})"
                )),
                None => problems.push(format!("{shown}: `crate::{target}` is in no layer")),
            }
        }
    }
    assert!(
        problems.is_empty(),
        "layering broken:\n  {}",
        problems.join("\n  ")
    );
    // The rule must have seen the real graph, not an empty one.
    assert!(
        edges
            .get("job")
            .is_some_and(|e| e.iter().any(|t| t == "run_dir"))
    );
    assert!(edges.get("cmd").is_some_and(|e| e.len() > 5));
}

#[test]
fn the_reader_sees_groups_and_ignores_test_modules() {
    let text = "use crate::{io, run_dir::{self, OutputFile}};\nfn f() { crate::plot::render(); }\n\
                #[cfg(test)]\nmod tests {\n    use crate::cmd::run;\n    fn g() { {} }\n}\n\
                fn h() { othercrate::x(); }\n";
    let paths = crate_paths(&without_test_modules(text));
    let firsts: Vec<&str> = paths.iter().map(|p| p[0].as_str()).collect();
    assert_eq!(firsts, ["io", "run_dir", "plot"]);
}
