//! The rest segments of a timed plan (alignments, rests between and after
//! the turns) and the options to analyse a calibration log's rests.

use super::allan;
use super::report::{NoiseOptions, Segment};
use super::report_rule::REPORT_MIN_TAU_S;
use crate::plan::Plan;

/// Time trimmed at each end of a plan's rest segments against turn
/// transients (s): [`plan_rests`], the report's Allan section.
pub const PLAN_REST_MARGIN_S: f64 = 0.5;

/// Whether a rest of `duration_s` (before trimming [`PLAN_REST_MARGIN_S`]
/// at both ends) at sample interval `tau0` serves the report rule
/// ([`REPORT_MIN_TAUS`](super::REPORT_MIN_TAUS)): its own octave cluster times, with
/// [`NoiseOptions::min_clusters`] clusters each, reach
/// [`REPORT_MIN_TAU_S`]. At 100 Hz and at 400 Hz that is a trimmed rest of
/// at least 5.1 s (4 clusters of 1.28 s, the first octave at or above
/// 1 s); a shorter one adds only short-τ terms the alignments already hold.
pub fn rest_long_enough(duration_s: f64, tau0: f64) -> bool {
    let trimmed = duration_s - 2.0 * PLAN_REST_MARGIN_S;
    if !(trimmed > 0.0 && tau0 > 0.0) {
        return false;
    }
    let n = (trimmed / tau0).floor() as usize;
    allan::octave_factors(n + 1, 1, NoiseOptions::default().min_clusters)
        .last()
        .is_some_and(|&m| m as f64 * tau0 >= REPORT_MIN_TAU_S)
}

/// Rest segments of a timed plan: per operation the alignment together
/// with the rest before its first turn ([start, turn_start]), every rest
/// between two turns that is [`rest_long_enough`] at the plan's sample
/// rate, and the rest after the last turn ([turn_end, end]); only the
/// alignments ([start, nav_start]) when `alignments_only`.
pub fn rest_segments(plan: &Plan, alignments_only: bool) -> Vec<Segment> {
    let tau0 = 1.0 / plan.sample_rate_hz;
    let mut out = Vec::new();
    for (k, op) in plan.operations.iter().enumerate() {
        let label = format!("operation {} ({})", k + 1, op.name);
        if alignments_only {
            out.push(Segment {
                name: format!("{label} alignment"),
                start: op.start,
                end: op.nav_start(),
            });
            continue;
        }
        out.push(Segment {
            name: format!("{label} alignment and pre-turn rest"),
            start: op.start,
            end: op.turn_start(),
        });
        let turns = op.turns();
        for (j, pair) in turns.windows(2).enumerate() {
            let (start, end) = (pair[0].1, pair[1].0);
            if rest_long_enough(end - start, tau0) {
                out.push(Segment {
                    name: format!("{label} rest after turn {}", j + 1),
                    start,
                    end,
                });
            }
        }
        if op.end() > op.turn_end() {
            let name = if turns.len() > 1 {
                format!("{label} rest after the last turn ({})", turns.len())
            } else {
                format!("{label} rest after the turn")
            };
            out.push(Segment {
                name,
                start: op.turn_end(),
                end: op.end(),
            });
        }
    }
    out
}

/// The analysis of a calibration log's rests (`sinscal noise --plan`, the
/// report's Allan section): the segments of [`rest_segments`] (alignments,
/// the rests between turns long enough for the report rule, the rests
/// after the last turn), [`PLAN_REST_MARGIN_S`] trimmed at each end
/// against turn transients, at the plan's sample interval. `per_octave` as
/// [`NoiseOptions::per_octave`].
pub fn plan_rests(plan: &Plan, per_octave: usize) -> (Vec<Segment>, NoiseOptions) {
    let opts = NoiseOptions {
        per_octave,
        nominal_dt: Some(1.0 / plan.sample_rate_hz),
        margin_s: PLAN_REST_MARGIN_S,
        ..NoiseOptions::default()
    };
    (rest_segments(plan, false), opts)
}
