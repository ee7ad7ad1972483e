//! One pass over the log into per-operation segments, then each segment
//! matched to its operation of the plan.

use super::detect::{Detector, Ramp};
use super::{FoundSegment, OperationReport, SegmentError, SegmentOptions, Segmentation};
use crate::io::{ImuSample, LogError};
use crate::motion::Shape;
use crate::plan::Plan;

/// Finds the timeline of `plan`'s operations in `samples` (one pass, memory
/// independent of the log's length) with the default options.
pub fn segment(
    plan: &Plan,
    samples: impl Iterator<Item = Result<ImuSample, LogError>>,
) -> Result<Segmentation, SegmentError> {
    segment_with(plan, samples, &SegmentOptions::default())
}

/// [`segment`] with explicit thresholds and tolerances.
pub fn segment_with(
    plan: &Plan,
    samples: impl Iterator<Item = Result<ImuSample, LogError>>,
    opts: &SegmentOptions,
) -> Result<Segmentation, SegmentError> {
    let mut segments = Vec::with_capacity(plan.operations.len());
    let mut det: Option<Detector> = None;
    for s in samples {
        let s = s?;
        if let Some(d) = det.as_ref() {
            if s.t - s.dt > d.last + 0.25 * s.dt {
                segments.push(det.take().expect("checked above").finish());
            }
        }
        det.get_or_insert_with(|| {
            let ramps = plan
                .operations
                .get(segments.len())
                .map_or(Vec::new(), |op| {
                    op.steps
                        .iter()
                        .filter(|st| st.profile.angle != 0.0)
                        .map(|st| {
                            let p = &st.profile;
                            (p.t_accel > 0.0 && p.shape == Shape::Trapezoid).then_some(Ramp {
                                accel: p.accel,
                                t_accel: p.t_accel,
                            })
                        })
                        .collect()
                });
            Detector::new(*opts, ramps, &s)
        })
        .add(&s);
    }
    match det {
        Some(d) => segments.push(d.finish()),
        None => return Err(SegmentError::Empty),
    }
    match_plan(plan, segments, opts)
}

fn match_plan(
    plan: &Plan,
    segments: Vec<FoundSegment>,
    opts: &SegmentOptions,
) -> Result<Segmentation, SegmentError> {
    if segments.len() != plan.operations.len() {
        return Err(SegmentError::OperationCount {
            found: segments.len(),
            expected: plan.operations.len(),
            segments: segments
                .iter()
                .enumerate()
                .map(|(i, s)| format!("{}: {}", i + 1, s.summary()))
                .collect(),
        });
    }
    let mut reports = Vec::with_capacity(segments.len());
    let mut rests = Vec::with_capacity(segments.len());
    let mut prev_end = f64::NEG_INFINITY;
    for (k, (op, seg)) in plan.operations.iter().zip(segments).enumerate() {
        let n = k + 1;
        // The planned turns of non-zero angle: (step index, offset of its
        // start from the operation start).
        let mut planned = Vec::new();
        let mut offset = op.align_s + op.pre_s;
        for (j, st) in op.steps.iter().enumerate() {
            if st.profile.angle != 0.0 {
                planned.push((j, offset));
            }
            offset += st.profile.duration() + st.rest_s;
        }
        let planned_deg: Vec<f64> = planned
            .iter()
            .map(|&(j, _)| op.steps[j].profile.angle.to_degrees())
            .collect();
        let first_deg = planned_deg.first().copied().unwrap_or(0.0);
        let before = planned.first().map_or(op.align_s + op.pre_s, |p| p.1);
        if seg.turns.len() != planned.len() {
            if planned.len() == 1 && seg.turns.is_empty() {
                return Err(SegmentError::NoTurn {
                    op: n,
                    first: seg.first,
                    last: seg.last,
                    planned_deg: first_deg,
                    threshold: seg.threshold,
                });
            }
            return Err(SegmentError::TurnCount {
                op: n,
                found_deg: seg.turns.iter().map(|t| t.angle.to_degrees()).collect(),
                planned_deg,
            });
        }
        let which = |i: usize| {
            if planned.len() == 1 {
                String::new()
            } else {
                format!(", turn {} of {}", i + 1, planned.len())
            }
        };
        for (i, (t, &(j, _))) in seg.turns.iter().zip(&planned).enumerate() {
            let p = &op.steps[j].profile;
            let deg = p.angle.to_degrees();
            let tol = opts.angle_tol_deg + opts.angle_tol_fraction * deg.abs();
            if (t.angle.to_degrees() - deg.abs()).abs() > tol {
                return Err(SegmentError::TurnAngle {
                    op: n,
                    which: which(i),
                    found_deg: t.angle.to_degrees(),
                    planned_deg: deg,
                    tol_deg: tol,
                });
            }
            if (t.duration() - p.duration()).abs() > opts.turn_duration_tol_s {
                return Err(SegmentError::TurnDuration {
                    op: n,
                    which: which(i),
                    start: t.start,
                    found_s: t.duration(),
                    planned_s: p.duration(),
                });
            }
        }
        let turn = seg.turns.first().copied();
        // The rest before the turn; without a turn, the part of the run
        // that the plan gives to align_s + pre_s.
        let rest_before = turn.map_or((seg.last - seg.first).min(before), |t| t.start - seg.first);
        let start = match turn {
            Some(t) => {
                // Zero-angle steps before the first turn are rest too.
                let extra: f64 = op
                    .steps
                    .iter()
                    .take_while(|st| st.profile.angle == 0.0)
                    .map(|st| st.rest_s)
                    .sum();
                let needed = op.pre_s + extra + opts.min_align_fraction * op.align_s;
                if rest_before < needed - 0.5 * seg.dt {
                    return Err(SegmentError::ShortRest {
                        op: n,
                        turn_start: t.start,
                        found_s: rest_before,
                        needed_s: needed,
                        align_s: op.align_s,
                        pre_s: op.pre_s,
                    });
                }
                t.start - before
            }
            None => seg.first,
        };
        if start < prev_end {
            return Err(SegmentError::Overlap {
                op: n,
                start,
                prev_end,
            });
        }
        // The rests between turns: each later turn starts where it was
        // found (the rest of the step before it takes the difference).
        let mut op_rests: Vec<f64> = op.steps.iter().map(|st| st.rest_s).collect();
        for i in 1..planned.len() {
            let (j, off) = planned[i];
            let (_, prev_off) = planned[i - 1];
            let shift =
                (seg.turns[i].start - start - off) - (seg.turns[i - 1].start - start - prev_off);
            let planned_rest = op.steps[j - 1].rest_s;
            let rest = planned_rest + shift;
            let needed = opts.min_nav_fraction * planned_rest;
            let found = seg.turns[i].start - seg.turns[i - 1].end;
            if rest < needed || rest < 0.0 {
                return Err(SegmentError::ShortStepRest {
                    op: n,
                    turn: i + 1,
                    found_s: found,
                    planned_s: planned_rest,
                    needed_s: needed,
                });
            }
            op_rests[j - 1] = rest;
        }
        // Navigation after the last turn: the plan's timeline from `start`,
        // cut where the data ends.
        let last_dur = planned
            .last()
            .map_or(0.0, |&(j, _)| op.steps[j].profile.duration());
        let planned_turn_end = match seg.turns.len() {
            0 | 1 => start + before + last_dur,
            m => seg.turns[m - 1].start + last_dur,
        };
        let last_turn = seg.turns.last().copied();
        let rest_after = last_turn.map_or(seg.last - (start + before), |t| seg.last - t.end);
        let available = seg.last - planned_turn_end;
        let planned_nav_s = op.nav_s();
        let needed = opts.min_nav_fraction * planned_nav_s;
        if rest_after.min(available) < needed {
            return Err(SegmentError::ShortNav {
                op: n,
                after: match last_turn {
                    Some(t) => format!("the turn ending at {:.3} s", t.end),
                    None => format!(
                        "align_s + pre_s = {before} s from the start at {:.3} s (no turn)",
                        seg.first
                    ),
                },
                found_s: rest_after.min(available).max(0.0),
                needed_s: needed,
                nav_s: planned_nav_s,
            });
        }
        let nav_s = planned_nav_s.min(available);
        prev_end = planned_turn_end + nav_s;
        rests.push(op_rests);
        reports.push(OperationReport {
            name: op.name.clone(),
            turn,
            turns: seg.turns.clone(),
            start,
            rest_before_s: rest_before,
            planned_rest_before_s: before,
            planned_angle_deg: first_deg,
            found_angle_deg: turn.map_or(0.0, |t| {
                let j = planned.first().map_or(0, |p| p.0);
                t.signed_angle(&op.step_body_axes()[j]).to_degrees()
            }),
            planned_turn_s: planned
                .first()
                .map_or(0.0, |&(j, _)| op.steps[j].profile.duration()),
            rest_after_s: rest_after,
            planned_nav_s,
            nav_s,
            segment: seg,
        });
    }
    let mut file = plan.to_file();
    for ((o, r), (op, op_rests)) in file
        .operations
        .iter_mut()
        .zip(&reports)
        .zip(plan.operations.iter().zip(&rests))
    {
        o.start_s = Some(r.start);
        let last = op_rests.len() - 1;
        for (j, (&rest, st)) in op_rests.iter().zip(&op.steps).enumerate().take(last) {
            if rest != st.rest_s {
                o.set_rest(j, rest);
            }
        }
        if r.nav_s < r.planned_nav_s {
            o.set_nav_s(r.nav_s);
        }
    }
    let plan = Plan::from_file(file, &plan.name)?;
    Ok(Segmentation {
        plan,
        operations: reports,
    })
}
