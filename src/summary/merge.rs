//! Putting shards back together: the summaries of the shards of one suite (from several CI
//! jobs or machines) → the summary one unsharded run of the suite writes.

use std::fmt;

use super::{SUMMARY_VERSION, Summary};
use crate::suite::Shard;

/// Why summaries cannot be merged: every problem found, each naming the summaries involved.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MergeError {
    /// One line per problem.
    pub problems: Vec<String>,
}

impl fmt::Display for MergeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot merge: {}", self.problems.join("; "))
    }
}

impl std::error::Error for MergeError {}

/// Merges the summaries `parts` (each with the name it is reported by: its file) of the
/// shards of one suite. They must be of one suite (the same scenario list, `--ablation` and
/// `--method`), every shard `K/N` of one `N` exactly once, and each must hold the runs its
/// shard owns; the merged runs are in suite order and the merged summary is shard `1/1`.
pub fn merge(parts: &[(String, Summary)]) -> Result<Summary, MergeError> {
    let mut problems = Vec::new();
    let Some((first_name, first)) = parts.first() else {
        return Err(MergeError {
            problems: vec!["no summaries given".to_string()],
        });
    };
    let mut shards = Vec::new();
    for (name, part) in parts {
        if part.version != SUMMARY_VERSION {
            problems.push(format!(
                "{name}: summary version {} (this lipbench reads version {SUMMARY_VERSION})",
                part.version
            ));
        }
        let suite = &part.suite;
        let same_suite = suite.scenarios == first.suite.scenarios
            && suite.ablation == first.suite.ablation
            && suite.method == first.suite.method;
        if !same_suite {
            problems.push(format!(
                "{name} is not of the same suite as {first_name} (its scenario list, \
                 --ablation or --method differ)"
            ));
        }
        match suite.shard() {
            Ok(shard) => shards.push((name, shard, part)),
            Err(e) => problems.push(format!("{name}: shard {e}")),
        }
    }
    if !problems.is_empty() {
        return Err(MergeError { problems });
    }
    check_coverage(&shards, &first.suite.scenarios, &mut problems);
    if !problems.is_empty() {
        return Err(MergeError { problems });
    }
    shards.sort_by_key(|(_, shard, _)| shard.index);
    let mut runs: Vec<_> = (shards.iter())
        .flat_map(|(_, _, part)| part.runs.iter().cloned())
        .collect();
    // Stable: within a scenario, runs keep their method order.
    runs.sort_by_key(|r| r.suite_index);
    let mut suite = first.suite.clone();
    suite.shard = Shard::ALL.to_string();
    suite.merged_from = shards.iter().map(|(name, _, _)| name.to_string()).collect();
    Ok(Summary {
        version: SUMMARY_VERSION,
        suite,
        runs,
    })
}

/// Every shard of one count exactly once, each holding the runs of its own scenarios.
fn check_coverage(
    shards: &[(&String, Shard, &Summary)],
    scenarios: &[String],
    problems: &mut Vec<String>,
) {
    let counts: Vec<usize> = {
        let mut c: Vec<usize> = shards.iter().map(|(_, s, _)| s.count).collect();
        c.sort_unstable();
        c.dedup();
        c
    };
    let [count] = counts[..] else {
        let all: Vec<String> = (shards.iter())
            .map(|(name, shard, _)| format!("{name} is shard {shard}"))
            .collect();
        problems.push(format!(
            "the shards split the suite in different ways: {}",
            all.join(", ")
        ));
        return;
    };
    for index in 1..=count {
        let shard = Shard { index, count };
        let holders: Vec<&str> = (shards.iter())
            .filter(|(_, s, _)| *s == shard)
            .map(|(name, _, _)| name.as_str())
            .collect();
        match holders.len() {
            0 => problems.push(format!("shard {shard} is missing")),
            1 => {}
            _ => problems.push(format!(
                "shard {shard} is given more than once: {}",
                holders.join(", ")
            )),
        }
    }
    let indexed: Vec<usize> = (0..scenarios.len()).collect();
    for (name, shard, part) in shards {
        let owned = shard.select(indexed.clone());
        let mut held: Vec<usize> = part.runs.iter().map(|r| r.suite_index).collect();
        held.dedup();
        let misplaced = (part.runs.iter()).find(|r| scenarios.get(r.suite_index) != Some(&r.file));
        if held != owned || misplaced.is_some() {
            let names = |ix: &[usize]| -> String {
                let list: Vec<&str> = ix
                    .iter()
                    .filter_map(|i| scenarios.get(*i).map(String::as_str))
                    .collect();
                if list.is_empty() {
                    "none".to_string()
                } else {
                    list.join(", ")
                }
            };
            problems.push(format!(
                "{name}: shard {shard} should hold the runs of {} but holds those of {}",
                names(&owned),
                names(&held)
            ));
        }
    }
}
