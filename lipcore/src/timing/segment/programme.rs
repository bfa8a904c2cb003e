//! The dynamic programme that chooses the boundaries among the candidates.

use super::candidates::{Candidate, Evidence};
use super::{Placement, SegmentationConfig, SyllablePlan, placement};

/// The boundary after each syllable: `Some(candidate index)` for all but the last, `None` for
/// the last (it ends with the speech).
pub(super) type Boundaries = Vec<Option<usize>>;

/// The dynamic programme's inputs.
pub(super) struct Problem<'a> {
    pub cands: &'a [Candidate],
    pub plan: &'a [SyllablePlan],
    pub expected_ln: &'a [f64],
    pub start_s: f64,
    pub end_s: f64,
    pub mean_s: f64,
    pub config: &'a SegmentationConfig,
}

impl Problem<'_> {
    /// Chooses the boundaries; `None` when no assignment is feasible.
    ///
    /// States are (boundary `j`, candidate `c`); a transition from `(j − 1, q)` to `(j, c)`
    /// adds syllable `j`'s duration cost, the penalties of the candidates it swallows and the
    /// boundary's own cost. Boundary `j` may only use candidates whose position in the speech
    /// is within a band of syllables around where the mean rate puts it, and a predecessor
    /// only within the longest syllable: the work is about candidates × window × band.
    pub(super) fn solve(&self) -> Option<Boundaries> {
        let n = self.plan.len();
        let cands = self.cands;
        let cc = cands.len();
        let nb = n.checked_sub(1)?;
        if nb == 0 {
            return Some(vec![None]);
        }
        let config = self.config;
        let min_d = config.min_duration_fraction * self.mean_s;
        let max_d = config.max_duration_factor * self.mean_s;

        // The placement kind of boundary j: bit 0 = ends a nasal coda before a sonorant
        // onset, bit 1 = punctuation after syllable j.
        let kinds: Vec<usize> = (0..nb)
            .map(|j| {
                let p = self.plan.get(j);
                let coda = p.is_some_and(|p| p.nasal_coda)
                    && self.plan.get(j + 1).is_some_and(|q| q.sonorant_onset);
                usize::from(coda) | (usize::from(p.is_some_and(|p| p.pause_after)) << 1)
            })
            .collect();
        let kind_plan = |k: usize| SyllablePlan {
            weight: 1.0,
            nasal_coda: k & 1 != 0,
            sonorant_onset: false,
            pause_after: k & 2 != 0,
        };
        let places: Vec<[Placement; 4]> = cands
            .iter()
            .map(|c| [0, 1, 2, 3].map(|k| placement(c, &kind_plan(k), k & 1 != 0, config)))
            .collect();

        // Swallow penalties: a syllable between candidates q < c swallows every place strictly
        // between them (the two readings of one gap are one place).
        let mut group = Vec::with_capacity(cc);
        let mut group_prefix = vec![0.0];
        let mut last_at = f64::NAN;
        for c in cands {
            if c.at_s != last_at {
                let acc = group_prefix.last().copied().unwrap_or(0.0);
                group_prefix.push(acc + c.swallow_penalty);
                last_at = c.at_s;
            }
            group.push(group_prefix.len() - 2);
        }
        let n_groups = group_prefix.len() - 1;
        // Places strictly between groups a and b (a < b); `None` stands for the speech's edges.
        let between = |a: Option<usize>, b: Option<usize>| -> f64 {
            let from = a.map_or(0, |g| g + 1);
            let to = b.unwrap_or(n_groups);
            match (group_prefix.get(from), group_prefix.get(to)) {
                (Some(x), Some(y)) if to > from => y - x,
                _ => 0.0,
            }
        };
        let swallowed = |q: Option<usize>, c: Option<usize>| {
            between(
                q.and_then(|q| group.get(q).copied()),
                c.and_then(|c| group.get(c).copied()),
            )
        };

        // Bands: the boundary index the mean rate expects at each candidate, ± a margin.
        let band = (config.band_fraction * n as f64)
            .max(config.band_min_syllables)
            .ceil() as usize;
        let speech_s = (self.mean_s * n as f64).max(f64::MIN_POSITIVE);
        let mut silence_before = 0.0;
        let mut bands: Vec<(usize, usize)> = Vec::with_capacity(cc);
        for c in cands {
            let elapsed = (c.at_s - self.start_s - silence_before).max(0.0);
            let expected = (elapsed / speech_s * n as f64) as usize;
            let lo = expected.saturating_sub(band + 1);
            let hi = (expected + band + 1).min(nb);
            bands.push((lo, hi.max(lo)));
            let gap = c.gap_end_s - c.end_s;
            if matches!(c.evidence, Evidence::Gap { .. }) && gap >= config.pause_min_s {
                silence_before += gap;
            }
        }
        let mut offsets = Vec::with_capacity(cc + 1);
        let mut total = 0usize;
        offsets.push(0);
        for &(lo, hi) in &bands {
            total += hi - lo;
            offsets.push(total);
        }
        let slot = |c: usize, j: usize| -> Option<usize> {
            let &(lo, hi) = bands.get(c)?;
            (j >= lo && j < hi).then(|| offsets.get(c).map(|o| o + j - lo))?
        };
        let mut cost = vec![f64::INFINITY; total];
        let mut back = vec![usize::MAX; total];

        // Predecessor windows: q must be able to start syllable j within max_d of c's end.
        let latest_start: Vec<f64> = cands
            .iter()
            .map(|c| c.end_s.max(c.coda_end_s).max(c.gap_end_s))
            .collect();
        let mut running = f64::NEG_INFINITY;
        let prefix_max: Vec<f64> = latest_start
            .iter()
            .map(|&t| {
                running = running.max(t);
                running
            })
            .collect();

        let duration = |j: usize, ln_d: f64| -> f64 {
            let Some(&e) = self.expected_ln.get(j) else {
                return f64::INFINITY;
            };
            let r = ln_d - e;
            config.duration_weight * r * r
        };
        let ln_or_inf = |d: f64| {
            if d >= min_d && d <= max_d {
                d.ln()
            } else {
                f64::NAN
            }
        };

        for ci in 0..cc {
            let Some(&(lo, hi)) = bands.get(ci) else {
                break;
            };
            let Some(pc) = places.get(ci) else { break };
            // j = 0: the first syllable starts with the speech.
            if lo == 0 && hi > 0 {
                let place = pick(pc, kinds.first().copied().unwrap_or(0));
                let ln_d = ln_or_inf(place.end_s - self.start_s);
                if !ln_d.is_nan()
                    && let Some(k) = slot(ci, 0)
                    && let Some(entry) = cost.get_mut(k)
                {
                    *entry = duration(0, ln_d) + swallowed(None, Some(ci)) + place.cost;
                }
            }
            let Some(c) = cands.get(ci) else { break };
            let threshold = c.end_s.min(c.coda_end_s) - max_d;
            let from = prefix_max.partition_point(|&t| t < threshold);
            for qi in from..ci {
                let (Some(&(qlo, qhi)), Some(pq)) = (bands.get(qi), places.get(qi)) else {
                    continue;
                };
                let j_from = lo.max(qlo + 1).max(1);
                let j_to = hi.min(qhi + 1);
                if j_from >= j_to {
                    continue;
                }
                let sw = swallowed(Some(qi), Some(ci));
                // ln of the duration for the 4 × 4 kind pairs, computed once per pair.
                let mut ln_table = [[f64::NAN; 4]; 4];
                for (row, q) in ln_table.iter_mut().zip(pq) {
                    for (cell, c) in row.iter_mut().zip(pc) {
                        *cell = ln_or_inf(c.end_s - q.next_start_s);
                    }
                }
                // States (j − 1, q) and (j, c) for j in j_from..j_to are contiguous runs of
                // the flat arrays, q's before c's (q < c).
                let (Some(q_first), Some(c_first)) = (slot(qi, j_from - 1), slot(ci, j_from))
                else {
                    continue;
                };
                let len = j_to - j_from;
                let (before, from_c) = cost.split_at_mut(c_first);
                let (
                    Some(prev_costs),
                    Some(costs),
                    Some(backs),
                    Some(kq_run),
                    Some(kc_run),
                    Some(e_run),
                ) = (
                    before.get(q_first..q_first + len),
                    from_c.get_mut(..len),
                    back.get_mut(c_first..c_first + len),
                    kinds.get(j_from - 1..j_to - 1),
                    kinds.get(j_from..j_to),
                    self.expected_ln.get(j_from..j_to),
                )
                else {
                    continue;
                };
                let runs = prev_costs
                    .iter()
                    .zip(costs)
                    .zip(backs)
                    .zip(kq_run)
                    .zip(kc_run)
                    .zip(e_run);
                for (((((&prev, entry), bp), &kq), &kc), &e) in runs {
                    let ln_d = pick(&pick(&ln_table, kq), kc);
                    // NaN (duration out of range) and infinite predecessors fail the test.
                    let r = ln_d - e;
                    let candidate = prev + config.duration_weight * r * r + sw + pick(pc, kc).cost;
                    if candidate < *entry {
                        *entry = candidate;
                        *bp = qi;
                    }
                }
            }
        }

        // The last syllable ends with the speech.
        let last_kind = kinds.get(nb - 1).copied().unwrap_or(0);
        let (mut best, mut best_q) = (f64::INFINITY, usize::MAX);
        for qi in 0..cc {
            let (Some(k), Some(pq)) = (slot(qi, nb - 1), places.get(qi)) else {
                continue;
            };
            let Some(&prev) = cost.get(k) else { continue };
            let ln_d = ln_or_inf(self.end_s - pick(pq, last_kind).next_start_s);
            if !prev.is_finite() || ln_d.is_nan() {
                continue;
            }
            let total = prev + duration(n - 1, ln_d) + swallowed(Some(qi), None);
            if total < best {
                (best, best_q) = (total, qi);
            }
        }
        if !best.is_finite() {
            return None;
        }
        let mut chosen: Boundaries = vec![None; n];
        let mut c = best_q;
        for j in (0..nb).rev() {
            if let Some(entry) = chosen.get_mut(j) {
                *entry = Some(c);
            }
            c = slot(c, j)
                .and_then(|k| back.get(k).copied())
                .unwrap_or(usize::MAX);
        }
        Some(chosen)
    }
}

/// Element `k` (taken modulo 4) of a placement-kind table.
fn pick<T: Copy>(table: &[T; 4], k: usize) -> T {
    let [a, b, c, d] = *table;
    match k & 3 {
        0 => a,
        1 => b,
        2 => c,
        _ => d,
    }
}

