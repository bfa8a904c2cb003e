//! The dynamic programme that chooses the boundaries among the candidates.

use super::candidates::{Candidate, Evidence};
use super::{NextOnset, Placement, SegmentationConfig, SyllablePlan, placement};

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

/// The swallow penalties: a syllable between candidates q < c swallows every place strictly
/// between them (the two readings of one gap are one place).
struct Swallowed {
    /// The place (group) of each candidate.
    group: Vec<usize>,
    /// Prefix sums of the places' penalties.
    prefix: Vec<f64>,
}

impl Swallowed {
    fn new(cands: &[Candidate]) -> Swallowed {
        let mut group = Vec::with_capacity(cands.len());
        let mut prefix = vec![0.0];
        let mut acc = 0.0;
        let mut last_at = f64::NAN;
        for c in cands {
            if c.at_s != last_at {
                acc += c.swallow_penalty;
                prefix.push(acc);
                last_at = c.at_s;
            }
            group.push(prefix.len() - 2);
        }
        Swallowed { group, prefix }
    }

    /// The penalty of a syllable from candidate `q` to candidate `c`; `None` stands for the
    /// speech's edges.
    fn between(&self, q: Option<usize>, c: Option<usize>) -> f64 {
        let n_groups = self.prefix.len() - 1;
        let from = q.and_then(|q| self.group.get(q)).map_or(0, |g| g + 1);
        let to = c
            .and_then(|c| self.group.get(c).copied())
            .unwrap_or(n_groups);
        match (self.prefix.get(from), self.prefix.get(to)) {
            (Some(x), Some(y)) if to > from => y - x,
            _ => 0.0,
        }
    }
}

/// The states: for each candidate, the boundary indices `lo..hi` it may serve (a band around
/// where the mean rate puts it), laid out contiguously in flat arrays.
struct States {
    bands: Vec<(usize, usize)>,
    offsets: Vec<usize>,
}

impl States {
    fn new(problem: &Problem<'_>, n: usize, nb: usize) -> States {
        let config = problem.config;
        let band = (config.band_fraction * n as f64)
            .max(config.band_min_syllables)
            .ceil() as usize;
        let speech_s = (problem.mean_s * n as f64).max(f64::MIN_POSITIVE);
        let mut silence_before = 0.0;
        let mut bands: Vec<(usize, usize)> = Vec::with_capacity(problem.cands.len());
        for c in problem.cands {
            let elapsed = (c.at_s - problem.start_s - silence_before).max(0.0);
            let expected = (elapsed / speech_s * n as f64) as usize;
            let lo = expected.saturating_sub(band + 1);
            let hi = (expected + band + 1).min(nb);
            bands.push((lo, hi.max(lo)));
            let gap = c.gap_end_s - c.end_s;
            // (once per gap: its pause reading)
            if c.evidence == (Evidence::Gap { as_pause: true }) && gap >= config.pause_min_s {
                silence_before += gap;
            }
        }
        let mut offsets = Vec::with_capacity(bands.len() + 1);
        let mut total = 0usize;
        offsets.push(0);
        for &(lo, hi) in &bands {
            total += hi - lo;
            offsets.push(total);
        }
        States { bands, offsets }
    }

    fn total(&self) -> usize {
        self.offsets.last().copied().unwrap_or(0)
    }

    /// The flat index of state (boundary `j`, candidate `c`).
    fn slot(&self, c: usize, j: usize) -> Option<usize> {
        let &(lo, hi) = self.bands.get(c)?;
        (j >= lo && j < hi).then(|| self.offsets.get(c).map(|o| o + j - lo))?
    }
}

/// The programme's working state: costs and back-pointers of every state.
struct Tables {
    cost: Vec<f64>,
    back: Vec<usize>,
}

impl Problem<'_> {
    /// Chooses the boundaries; `None` when no assignment is feasible.
    ///
    /// States are (boundary `j`, candidate `c`); a transition from `(j − 1, q)` to `(j, c)`
    /// adds syllable `j`'s duration cost, the penalties of the candidates it swallows and the
    /// boundary's own cost. Boundary `j` may only use candidates whose position in the speech
    /// is within a band of syllables around where the mean rate puts it, and a predecessor
    /// only within the longest syllable: the work is about candidates × window × band.
    ///
    /// Phases: the placement kinds of each boundary and the placements of each candidate;
    /// the swallow penalties; the states; the forward pass (first syllables, then every
    /// transition); the last syllable and the way back.
    pub(super) fn solve(&self) -> Option<Boundaries> {
        let n = self.plan.len();
        let nb = n.checked_sub(1)?;
        if nb == 0 {
            return Some(vec![None]);
        }
        let kinds = self.kinds(nb);
        let places = self.places();
        let swallowed = Swallowed::new(self.cands);
        let states = States::new(self, n, nb);
        let mut tables = Tables {
            cost: vec![f64::INFINITY; states.total()],
            back: vec![usize::MAX; states.total()],
        };
        let prefix_max = self.latest_starts();
        let max_d = self.config.max_duration_factor * self.mean_s;
        for ci in 0..self.cands.len() {
            self.first_syllable(ci, &kinds, &places, &swallowed, &states, &mut tables);
            let Some(c) = self.cands.get(ci) else { break };
            let threshold = c.end_s.min(c.coda_end_s) - max_d;
            let from = prefix_max.partition_point(|&t| t < threshold);
            for qi in from..ci {
                let step = Step { qi, ci };
                self.relax(step, &kinds, &places, &swallowed, &states, &mut tables);
            }
        }
        self.finish(n, &kinds, &places, &swallowed, &states, &tables)
    }

    /// The placement kind of each boundary j (see [`KINDS`]).
    fn kinds(&self, nb: usize) -> Vec<usize> {
        (0..nb)
            .map(|j| {
                let p = self.plan.get(j);
                let next = self.plan.get(j + 1);
                let coda =
                    p.is_some_and(|p| p.nasal_coda) && next.is_some_and(|q| q.sonorant_onset);
                // Bit 2 says "obstruent" without a coda and "nasal or liquid" with one (after
                // a coda before a sonorant the onset is no obstruent).
                let bit2 = if coda {
                    next.is_some_and(|q| q.sonorant_consonant_onset)
                } else {
                    next.is_some_and(|q| q.obstruent_onset)
                };
                usize::from(coda)
                    | if p.is_some_and(|p| p.within_word) {
                        WITHIN_WORD
                    } else {
                        0
                    }
                    | (usize::from(p.is_some_and(|p| p.pause_after)) << 1)
                    | (usize::from(bit2) << 2)
                    | (usize::from(next.is_some_and(|q| q.sonorant_consonant_onset)) << 3)
            })
            .collect()
    }

    /// Each candidate's placement for each of the [`KINDS`] kinds.
    fn places(&self) -> Vec<[Placement; KINDS]> {
        let kind_plan = |k: usize| SyllablePlan {
            weight: 1.0,
            nasal_coda: k & 1 != 0,
            sonorant_onset: false,
            sonorant_consonant_onset: false,
            obstruent_onset: false,
            pause_after: k & 2 != 0,
            within_word: false,
        };
        let next = |k: usize| NextOnset {
            sonorant: k & 1 != 0,
            obstruent: k & 4 != 0 && k & 1 == 0,
            consonant: k & 4 != 0 && k & 1 != 0,
        };
        self.cands
            .iter()
            .map(|c| std::array::from_fn(|k| placement(c, &kind_plan(k), next(k), self.config)))
            .collect()
    }

    /// Running maximum of where a syllable after each candidate may start at the latest:
    /// predecessors of c are those whose latest start is within the longest syllable.
    fn latest_starts(&self) -> Vec<f64> {
        let mut running = f64::NEG_INFINITY;
        self.cands
            .iter()
            .map(|c| {
                running = running.max(c.end_s.max(c.coda_end_s).max(c.gap_end_s));
                running
            })
            .collect()
    }

    /// ln of a duration in the allowed range, NaN outside it.
    fn ln_duration(&self, d: f64) -> f64 {
        let min_d = self.config.min_duration_fraction * self.mean_s;
        let max_d = self.config.max_duration_factor * self.mean_s;
        if d >= min_d && d <= max_d {
            d.ln()
        } else {
            f64::NAN
        }
    }

    /// The cost of a boundary of `kind` placed as `place`: its own, and a pause inside a word
    /// costs [`SegmentationConfig::within_word_pause_cost`] more.
    fn boundary_cost(&self, place: Placement, kind: usize) -> f64 {
        if place.pause && kind & WITHIN_WORD != 0 {
            place.cost + self.config.within_word_pause_cost
        } else {
            place.cost
        }
    }

    /// The duration cost of syllable `j` lasting `exp(ln_d)`.
    fn duration_cost(&self, j: usize, ln_d: f64) -> f64 {
        let Some(&e) = self.expected_ln.get(j) else {
            return f64::INFINITY;
        };
        let r = ln_d - e;
        self.config.duration_weight * r * r
    }

    /// State (0, ci): the first syllable starts with the speech and ends at candidate ci.
    fn first_syllable(
        &self,
        ci: usize,
        kinds: &[usize],
        places: &[[Placement; KINDS]],
        swallowed: &Swallowed,
        states: &States,
        tables: &mut Tables,
    ) {
        let (Some(&(lo, hi)), Some(pc)) = (states.bands.get(ci), places.get(ci)) else {
            return;
        };
        if lo != 0 || hi == 0 {
            return;
        }
        let kind = kinds.first().copied().unwrap_or(0);
        if !usable(self.cands.get(ci), kind) {
            return;
        }
        let place = pick(pc, kind);
        let ln_d = self.ln_duration(place.end_s - self.start_s);
        if !ln_d.is_nan()
            && let Some(k) = states.slot(ci, 0)
            && let Some(entry) = tables.cost.get_mut(k)
        {
            *entry = self.duration_cost(0, ln_d)
                + swallowed.between(None, Some(ci))
                + self.boundary_cost(place, kind);
        }
    }

    /// Every transition from (j − 1, qi) to (j, ci) for the boundaries both may serve.
    fn relax(
        &self,
        step: Step,
        kinds: &[usize],
        places: &[[Placement; KINDS]],
        swallowed: &Swallowed,
        states: &States,
        tables: &mut Tables,
    ) {
        let Step { qi, ci } = step;
        let (Some(&(lo, hi)), Some(pc)) = (states.bands.get(ci), places.get(ci)) else {
            return;
        };
        let (Some(&(qlo, qhi)), Some(pq)) = (states.bands.get(qi), places.get(qi)) else {
            return;
        };
        let j_from = lo.max(qlo + 1).max(1);
        let j_to = hi.min(qhi + 1);
        if j_from >= j_to {
            return;
        }
        let sonorant_fall = self.cands.get(ci).is_some_and(is_sonorant_fall);
        if !kinds
            .get(j_from..j_to)
            .unwrap_or_default()
            .iter()
            .any(|&k| serves(sonorant_fall, k))
        {
            return;
        }
        let sw = swallowed.between(Some(qi), Some(ci));
        // ln of the duration for each pair of kinds, computed when first needed.
        let mut ln_table = [[None::<f64>; KINDS]; KINDS];
        // States (j − 1, q) and (j, c) for j in j_from..j_to are contiguous runs of the flat
        // arrays, q's before c's (q < c).
        let (Some(q_first), Some(c_first)) = (states.slot(qi, j_from - 1), states.slot(ci, j_from))
        else {
            return;
        };
        let len = j_to - j_from;
        let (before, from_c) = tables.cost.split_at_mut(c_first);
        let (Some(prev_costs), Some(costs), Some(backs), Some(kq_run), Some(kc_run), Some(e_run)) = (
            before.get(q_first..q_first + len),
            from_c.get_mut(..len),
            tables.back.get_mut(c_first..c_first + len),
            kinds.get(j_from - 1..j_to - 1),
            kinds.get(j_from..j_to),
            self.expected_ln.get(j_from..j_to),
        ) else {
            return;
        };
        let weight = self.config.duration_weight;
        let runs = prev_costs
            .iter()
            .zip(costs)
            .zip(backs)
            .zip(kq_run)
            .zip(kc_run)
            .zip(e_run);
        for (((((&prev, entry), bp), &kq), &kc), &e) in runs {
            // An unreachable predecessor gives an infinite candidate, which never improves
            // on an entry (nor does NaN): skip its arithmetic.
            if prev == f64::INFINITY || !serves(sonorant_fall, kc) {
                continue;
            }
            let ln_d = match ln_table
                .get_mut(kq % KINDS)
                .and_then(|row| row.get_mut(kc % KINDS))
            {
                Some(Some(v)) => *v,
                Some(cell) => {
                    let v = self.ln_duration(pick(pc, kc).end_s - pick(pq, kq).next_start_s);
                    *cell = Some(v);
                    v
                }
                None => f64::NAN,
            };
            // NaN (duration out of range) and infinite predecessors fail the test.
            let r = ln_d - e;
            let candidate = prev + weight * r * r + sw + self.boundary_cost(pick(pc, kc), kc);
            if candidate < *entry {
                *entry = candidate;
                *bp = qi;
            }
        }
    }

    /// The last syllable ends with the speech: the best final state, and the way back.
    fn finish(
        &self,
        n: usize,
        kinds: &[usize],
        places: &[[Placement; KINDS]],
        swallowed: &Swallowed,
        states: &States,
        tables: &Tables,
    ) -> Option<Boundaries> {
        let nb = n - 1;
        let last_kind = kinds.get(nb - 1).copied().unwrap_or(0);
        let (mut best, mut best_q) = (f64::INFINITY, usize::MAX);
        for qi in 0..self.cands.len() {
            let (Some(k), Some(pq)) = (states.slot(qi, nb - 1), places.get(qi)) else {
                continue;
            };
            let Some(&prev) = tables.cost.get(k) else {
                continue;
            };
            let ln_d = self.ln_duration(self.end_s - pick(pq, last_kind).next_start_s);
            if !prev.is_finite() || ln_d.is_nan() {
                continue;
            }
            let total = prev + self.duration_cost(n - 1, ln_d) + swallowed.between(Some(qi), None);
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
            c = states
                .slot(c, j)
                .and_then(|k| tables.back.get(k).copied())
                .unwrap_or(usize::MAX);
        }
        Some(chosen)
    }
}

/// A transition between two candidates, `qi < ci`.
#[derive(Debug, Clone, Copy)]
struct Step {
    qi: usize,
    ci: usize,
}

/// The placement kinds of a boundary: bit 0, a nasal coda before a sonorant onset; bit 1,
/// punctuation after the syllable; bit 2, the next syllable starts with an obstruent (bit 0
/// clear) or with a nasal or a liquid (bit 0 set). A boundary's kind may also carry
/// [`NASAL_OR_LIQUID_NEXT`], which says who may use it, and [`WITHIN_WORD`], which says what
/// a pause there costs; neither says how it is placed.
const KINDS: usize = 8;

/// Bit 4 of a boundary's kind: the boundary lies inside a word ([`SyllablePlan::within_word`]);
/// like [`NASAL_OR_LIQUID_NEXT`], it says what a placement costs, not how it is placed.
const WITHIN_WORD: usize = 16;

/// Bit 3 of a boundary's kind: the next syllable starts with a nasal or a liquid (m n l r),
/// so the boundary may use an [`Evidence::SonorantFall`] candidate.
const NASAL_OR_LIQUID_NEXT: usize = 8;

/// Whether a boundary of `kind` may use candidate `c`: a sonorant fall only before a nasal or
/// a liquid.
fn usable(c: Option<&Candidate>, kind: usize) -> bool {
    c.is_some_and(|c| serves(is_sonorant_fall(c), kind))
}

fn is_sonorant_fall(c: &Candidate) -> bool {
    c.evidence == Evidence::SonorantFall
}

/// Whether a boundary of `kind` may use a candidate that is (or is not) a sonorant fall: the
/// one rule [`usable`] and the forward pass's inner loop (which knows the candidate) share.
fn serves(sonorant_fall: bool, kind: usize) -> bool {
    !sonorant_fall || kind & NASAL_OR_LIQUID_NEXT != 0
}

/// Element `k` (taken modulo [`KINDS`]) of a placement-kind table.
fn pick<T: Copy>(table: &[T; KINDS], k: usize) -> T {
    let [first, ..] = *table;
    table.get(k % KINDS).copied().unwrap_or(first)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(within_word: bool) -> SyllablePlan {
        SyllablePlan {
            weight: 1.0,
            nasal_coda: false,
            sonorant_onset: false,
            sonorant_consonant_onset: false,
            obstruent_onset: false,
            pause_after: false,
            within_word,
        }
    }

    /// A pause inside a word costs the within-word cost on top of its own; a boundary placed
    /// without a pause costs the same inside a word as between words.
    #[test]
    fn a_pause_inside_a_word_costs_more() {
        let config = SegmentationConfig::default();
        let plan = [plan(true), plan(false), plan(false)];
        let problem = Problem {
            cands: &[],
            plan: &plan,
            expected_ln: &[],
            start_s: 0.0,
            end_s: 1.0,
            mean_s: 0.3,
            config: &config,
        };
        let kinds = problem.kinds(2);
        assert_ne!(kinds[0] & WITHIN_WORD, 0);
        assert_eq!(kinds[1] & WITHIN_WORD, 0);
        let at = |pause: bool| Placement {
            end_s: 0.3,
            next_start_s: 0.5,
            pause,
            cost: 1.5,
        };
        assert_eq!(
            problem.boundary_cost(at(true), kinds[0]),
            1.5 + config.within_word_pause_cost
        );
        assert_eq!(problem.boundary_cost(at(true), kinds[1]), 1.5);
        assert_eq!(problem.boundary_cost(at(false), kinds[0]), 1.5);
        // The bit says what a placement costs, not how it is placed.
        let places = [at(true); KINDS];
        assert_eq!(
            pick(&places, kinds[0]),
            pick(&places, kinds[0] & !WITHIN_WORD)
        );
    }
}
