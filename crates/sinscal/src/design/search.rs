//! The search for the plan of best accuracy in a budget: cost-weighted
//! greedy steps, best-improvement exchanges from several starts, the exact
//! analysis of the result, and its design.json.

use nalgebra::DMatrix;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::bench::timed_on_bench;
use super::candidates::{op_file, op_name, Candidates};
use super::error::DesignError;
use super::options::{DesignOptions, Objective, Stage};
use super::score::{better, evaluate, greedy_value, scaled, spd_inverse};
use crate::analysis::{analyze, Analysis};
use crate::calibration::CalibrationError;
use crate::imu::Param;
use crate::plan::{OperationFile, Plan};

/// A designed plan and how it compares with the default one.
#[derive(Debug, Clone)]
pub struct Design {
    pub objective: Objective,
    pub budget_s: f64,
    pub plan: Plan,
    pub duration_s: f64,
    /// The exact telescopic analysis of the designed plan.
    pub analysis: Analysis,
    /// σ of the constants (SI) predicted by the information sum.
    pub additive_sigma: Vec<f64>,
    /// Indices of the parameters the objective covers.
    pub included: Vec<usize>,
    /// The chosen candidates (indices into [`Candidates::candidates`]).
    pub selection: Vec<usize>,
    /// Included parameters above the cap relative to the default plan
    /// (exact analysis); empty when the cap holds or there is none.
    pub above_cap: Vec<String>,
    /// Largest |σ_additive − σ_exact| / σ_exact over the constants: how far
    /// the information sum is from the exact telescopic analysis.
    pub additivity_error: f64,
    /// Objective (σ/prior) of the design and of the default plan, from the
    /// exact analyses.
    pub objective_value: f64,
    pub default_objective_value: f64,
}

struct Search<'a> {
    c: &'a Candidates,
    included: &'a [usize],
    cap: Vec<f64>,
    objective: Objective,
    budget_s: f64,
}

impl Search<'_> {
    /// Duration of a selection once ordered by mounting.
    fn duration(&self, sel: &[usize]) -> f64 {
        let mut ops: Vec<(usize, f64)> = sel
            .iter()
            .map(|&i| {
                let c = &self.c.candidates[i];
                (c.mounting, c.duration_s)
            })
            .collect();
        ops.sort_by_key(|o| o.0);
        self.c.bench.duration(&ops)
    }
    fn info(&self, sel: &[usize]) -> DMatrix<f64> {
        let n = self.c.prior_sigma.len();
        let mut m = DMatrix::identity(n, n);
        for &i in sel {
            m += &self.c.candidates[i].info;
        }
        m
    }
    fn score(&self, sel: &[usize]) -> (f64, f64, f64) {
        evaluate(&self.info(sel), self.included, &self.cap, self.objective).unwrap_or((
            f64::INFINITY,
            f64::INFINITY,
            f64::INFINITY,
        ))
    }
    fn fits(&self, sel: &[usize]) -> bool {
        self.duration(sel) <= self.budget_s * (1.0 + 1e-12)
    }

    /// Cost-weighted greedy: add the candidate with the largest decrease of
    /// the surrogate per second of bench time it adds, while one fits.
    fn greedy(&self, mut sel: Vec<usize>) -> Vec<usize> {
        loop {
            let base = greedy_value(self.score(&sel));
            let t0 = if sel.is_empty() {
                0.0
            } else {
                self.duration(&sel)
            };
            let best = (0..self.c.candidates.len())
                .into_par_iter()
                .filter_map(|i| {
                    let mut s = sel.clone();
                    s.push(i);
                    if !self.fits(&s) {
                        return None;
                    }
                    let gain =
                        (base - greedy_value(self.score(&s))) / (self.duration(&s) - t0).max(1e-9);
                    (gain > 0.0).then_some((i, gain))
                })
                .reduce_with(|a, b| {
                    if b.1 > a.1 || (b.1 == a.1 && b.0 < a.0) {
                        b
                    } else {
                        a
                    }
                });
            match best {
                Some((i, _)) => sel.push(i),
                None => return sel,
            }
        }
    }

    /// Best-improvement exchange: add, or replace one operation by one
    /// candidate, while that improves the objective. Ends in a selection
    /// no single addition or swap improves.
    fn exchange(&self, mut sel: Vec<usize>) -> Vec<usize> {
        let nc = self.c.candidates.len();
        for _ in 0..200 {
            let base = self.score(&sel);
            // Moves: (slot to replace or usize::MAX to add, candidate).
            let moves: Vec<(usize, usize)> = (0..=sel.len())
                .flat_map(|slot| (0..nc).map(move |c| (slot, c)))
                .collect();
            let best = moves
                .par_iter()
                .filter_map(|&(slot, c)| {
                    let mut s = sel.clone();
                    if slot == s.len() {
                        s.push(c);
                    } else if s[slot] == c {
                        return None;
                    } else {
                        s[slot] = c;
                    }
                    if !self.fits(&s) {
                        return None;
                    }
                    let v = self.score(&s);
                    better(v, base).then_some((slot, c, v))
                })
                // A total order (value, then move), so the result does not
                // depend on how rayon splits the reduction.
                .reduce_with(|a, b| {
                    let ka = (a.2 .0, a.2 .1, a.2 .2, a.0, a.1);
                    let kb = (b.2 .0, b.2 .1, b.2 .2, b.0, b.1);
                    if kb.partial_cmp(&ka) == Some(std::cmp::Ordering::Less) {
                        b
                    } else {
                        a
                    }
                });
            match best {
                Some((slot, c, _)) if slot == sel.len() => sel.push(c),
                Some((slot, c, _)) => sel[slot] = c,
                None => break,
            }
        }
        sel
    }

    /// A random feasible selection: candidates in seeded random order,
    /// each kept while it fits.
    fn random_start(&self, rng: &mut ChaCha8Rng) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.c.candidates.len()).collect();
        order.shuffle(rng);
        let mut sel = Vec::new();
        for i in order {
            sel.push(i);
            if !self.fits(&sel) {
                sel.pop();
            }
            if rng.gen_bool(0.05) {
                break;
            }
        }
        sel
    }
}

/// Designs the plan for one budget (s).
pub fn design(
    c: &Candidates,
    budget_s: f64,
    opts: &DesignOptions,
    progress: &(dyn Fn(Stage, usize, usize) + Sync),
) -> Result<Design, DesignError> {
    design_from(c, budget_s, opts, progress, None)
}

/// Designs for several budgets, in increasing order of budget; each
/// search also starts from the previous budget's selection, which still
/// fits, so the objective cannot get worse with more time.
pub fn design_sweep(
    c: &Candidates,
    budgets_s: &[f64],
    opts: &DesignOptions,
    progress: &(dyn Fn(Stage, usize, usize) + Sync),
) -> Result<Vec<Design>, DesignError> {
    let mut budgets = budgets_s.to_vec();
    budgets.sort_by(f64::total_cmp);
    let mut out: Vec<Design> = Vec::new();
    for b in budgets {
        let prev = out.last().map(|d| d.selection.clone());
        out.push(design_from(c, b, opts, progress, prev.as_deref())?);
    }
    Ok(out)
}

fn design_from(
    c: &Candidates,
    budget_s: f64,
    opts: &DesignOptions,
    progress: &(dyn Fn(Stage, usize, usize) + Sync),
    warm: Option<&[usize]>,
) -> Result<Design, DesignError> {
    if !(budget_s.is_finite() && budget_s > 0.0) {
        return Err(DesignError::BadBudget { budget_s });
    }
    let included = c.included(&opts.exclude);
    if included.is_empty() {
        return Err(DesignError::NothingToDesign);
    }
    let bad = c.undeterminable(&included);
    if !bad.is_empty() {
        return Err(DesignError::Undeterminable {
            names: bad
                .iter()
                .map(|&(i, _)| Param::BASE[i].name().into())
                .collect(),
            fractions: bad.iter().map(|&(_, q)| q).collect(),
        });
    }
    let cheapest_s = c
        .candidates
        .iter()
        .map(|k| k.duration_s)
        .fold(f64::INFINITY, f64::min);
    if cheapest_s > budget_s {
        return Err(DesignError::BudgetTooSmall {
            budget_s,
            cheapest_s,
        });
    }
    let cap = included
        .iter()
        .map(|&i| match opts.cap_vs_default {
            Some(f) => f * c.default_analysis.rows[i].ratio(),
            None => f64::INFINITY,
        })
        .collect();
    let search = Search {
        c,
        included: &included,
        cap,
        objective: opts.objective,
        budget_s,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let starts = opts.restarts + 1;
    progress(Stage::Search, 0, starts);
    let mut best = search.exchange(search.greedy(Vec::new()));
    progress(Stage::Search, 1, starts);
    for k in 0..opts.restarts {
        let start = search.random_start(&mut rng);
        let sel = search.exchange(search.greedy(start));
        if better(search.score(&sel), search.score(&best)) {
            best = sel;
        }
        progress(Stage::Search, k + 2, starts);
    }
    if let Some(w) = warm.filter(|w| search.fits(w)) {
        let sel = search.exchange(search.greedy(w.to_vec()));
        if better(search.score(&sel), search.score(&best)) {
            best = sel;
        }
    }
    // Order: by mounting (one remount per mounting), then candidate order.
    best.sort_by_key(|&i| (c.candidates[i].mounting, i));
    let ops: Vec<OperationFile> = best
        .iter()
        .map(|&i| {
            let k = &c.candidates[i];
            op_file(&c.bench, k, op_name(&c.bench, k))
        })
        .collect();
    let name = format!("designed-{}-{:.0}s", opts.objective.name(), budget_s);
    let file = c.bench.plan_file(ops, &name).expect("plan file");
    let plan = timed_on_bench(&c.bench, file, &name)?;
    let analysis = analyze(&plan, &c.unit, &c.calibration, None)?;
    let p_add = spd_inverse(&search.info(&best)).ok_or(DesignError::Analysis(
        CalibrationError::BadPlan("information matrix not positive definite".into()),
    ))?;
    let additive_sigma: Vec<f64> = (0..p_add.nrows())
        .map(|i| p_add[(i, i)].max(0.0).sqrt() * c.prior_sigma[i])
        .collect();
    let additivity_error = additive_sigma
        .iter()
        .zip(&analysis.rows)
        .map(|(a, r)| (a - r.posterior_sigma).abs() / r.posterior_sigma)
        .fold(0.0, f64::max);
    let exact = |a: &Analysis| {
        let s = scaled(&a.posterior.covariance, &c.prior_sigma);
        let none = vec![f64::INFINITY; included.len()];
        spd_inverse(&s)
            .and_then(|m| evaluate(&m, &included, &none, opts.objective))
            .map_or(f64::INFINITY, |v| v.1)
    };
    let above_cap = match opts.cap_vs_default {
        Some(f) => included
            .iter()
            .filter(|&&i| {
                analysis.rows[i].posterior_sigma
                    > f * c.default_analysis.rows[i].posterior_sigma * (1.0 + 1e-9)
            })
            .map(|&i| analysis.rows[i].name.clone())
            .collect(),
        None => Vec::new(),
    };
    Ok(Design {
        above_cap,
        objective: opts.objective,
        budget_s,
        duration_s: plan.end(),
        objective_value: exact(&analysis),
        default_objective_value: exact(&c.default_analysis),
        plan,
        analysis,
        additive_sigma,
        included,
        additivity_error,
        selection: best,
    })
}

impl Design {}
