//! Where the bytes of a `.rrd` go: bytes on disk per entity, and per group (scalars by source,
//! each mouth entity, events, blueprint, …), as the file holds them (LZ4-compressed Arrow).
//!
//! ```text
//! cargo run --example rrd_bytes -- OUT/passage/recording.rrd [--entities]
//! ```
//!
//! Each message is charged the bytes the decoder consumed for it (its frame header, the
//! compressed payload and, for the message after it, nothing else); what follows the last
//! message is the stream footer with its chunk manifest. Rows are data rows (static rows are
//! counted apart), so bytes/row is the cost of one more frame of that entity.

use std::collections::BTreeMap;
use std::io::BufReader;
use std::process::ExitCode;

use lipbench::record::rrd::TIMELINE;
use re_log_encoding::DecoderApp;
use rerun::StoreKind;
use rerun::log::{Chunk, LogMsg};

#[derive(Default, Clone, Copy)]
struct Cost {
    bytes: u64,
    chunks: u64,
    rows: u64,
    static_bytes: u64,
}

impl Cost {
    fn add(&mut self, other: &Cost) {
        self.bytes += other.bytes;
        self.chunks += other.chunks;
        self.rows += other.rows;
        self.static_bytes += other.static_bytes;
    }
}

/// The group an entity is reported under.
fn group(path: &str) -> String {
    if path.starts_with('(') {
        return path.to_string();
    }
    // Each source of series is one entity (`/blendshapes/generated`, `/actuators/torque`):
    // its own group; so is each mouth entity.
    let parts: Vec<&str> = path.trim_start_matches('/').split('/').collect();
    match parts.as_slice() {
        ["blendshapes" | "actuators" | "mouth" | "audio", ..] => path.to_string(),
        [first, ..] => format!("/{first}"),
        [] => "/".to_string(),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.iter().find(|a| !a.starts_with("--")) else {
        eprintln!("usage: rrd_bytes FILE.rrd [--entities]");
        return ExitCode::from(2);
    };
    let per_entity = args.iter().any(|a| a == "--entities");
    let file = match std::fs::File::open(path) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("{path}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let total = file.metadata().map(|m| m.len()).unwrap_or(0);
    let mut entities: BTreeMap<String, Cost> = BTreeMap::new();
    let mut other = Cost::default();
    let mut it = DecoderApp::decode_lazy(BufReader::new(file));
    let mut consumed = 0u64;
    let mut max_time_ns = 0i64;
    while let Some(msg) = it.next() {
        let msg = match msg {
            Ok(m) => m,
            Err(e) => {
                eprintln!("{path}: {e}");
                return ExitCode::FAILURE;
            }
        };
        let now = it.num_bytes_processed();
        let bytes = now - consumed;
        consumed = now;
        let LogMsg::ArrowMsg(store_id, arrow) = msg else {
            other.bytes += bytes;
            continue;
        };
        let chunk = match Chunk::from_arrow_msg(&arrow) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("{path}: {e}");
                return ExitCode::FAILURE;
            }
        };
        let key = if store_id.kind() == StoreKind::Blueprint {
            "(blueprint)".to_string()
        } else {
            chunk.entity_path().to_string()
        };
        let cost = entities.entry(key).or_default();
        cost.chunks += 1;
        if chunk.is_static() {
            cost.static_bytes += bytes;
        } else {
            cost.bytes += bytes;
            cost.rows += chunk.num_rows() as u64;
        }
        if let Some(time) = chunk.timelines().get(&rerun::TimelineName::from(TIMELINE))
            && let Some(&last) = time.times_raw().iter().max()
        {
            max_time_ns = max_time_ns.max(last);
        }
    }
    let footer = total.saturating_sub(consumed);
    let minutes = max_time_ns as f64 / 60e9;

    let mut groups: BTreeMap<String, (usize, Cost)> = BTreeMap::new();
    for (path, cost) in &entities {
        let g = groups.entry(group(path)).or_default();
        g.0 += 1;
        g.1.add(cost);
    }
    let row = |name: &str, n: usize, c: &Cost| {
        let all = c.bytes + c.static_bytes;
        println!(
            "| {name:<34} | {n:>4} | {:>9} | {:>9} | {:>8} | {:>7.1} | {:>6.2} | {:>5.1} % |",
            c.bytes,
            c.static_bytes,
            c.rows,
            if c.rows > 0 {
                c.bytes as f64 / c.rows as f64
            } else {
                0.0
            },
            if minutes > 0.0 {
                all as f64 / 1e6 / minutes
            } else {
                0.0
            },
            100.0 * all as f64 / total.max(1) as f64
        );
    };
    println!(
        "{path}: {total} bytes, {:.1} s of timeline, {:.2} MB/min",
        max_time_ns as f64 / 1e9,
        total as f64 / 1e6 / minutes.max(f64::MIN_POSITIVE)
    );
    println!();
    println!(
        "| group                              | ents |  temporal |    static |     rows | B/row   | MB/min | share   |"
    );
    println!(
        "|------------------------------------|-----:|----------:|----------:|---------:|--------:|-------:|--------:|"
    );
    let mut sorted: Vec<_> = groups.iter().collect();
    sorted.sort_by_key(|(_, (_, c))| std::cmp::Reverse(c.bytes + c.static_bytes));
    for (name, (n, cost)) in sorted {
        row(name, *n, cost);
    }
    row(
        "(store info, blueprint activation)",
        0,
        &Cost {
            static_bytes: other.bytes,
            ..Cost::default()
        },
    );
    row(
        "(footer: manifest)",
        0,
        &Cost {
            static_bytes: footer,
            ..Cost::default()
        },
    );
    if per_entity {
        println!();
        for (path, cost) in &entities {
            row(path, 1, cost);
        }
    }
    ExitCode::SUCCESS
}
