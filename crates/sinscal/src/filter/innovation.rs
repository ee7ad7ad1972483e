//! Innovation statistics of a filter run: every velocity and gravity
//! measurement's innovation r = z − H x̂⁻ against its covariance
//! S = H P⁻ Hᵀ + R, collected per operation, and the χ² test of
//! consistency per operation and overall.
//!
//! When the model is right the innovations are independent with
//! r ~ N(0, S), so the normalized innovation squared rᵀS⁻¹r of a
//! D-dimensional measurement is χ² with D degrees of freedom, and the sum
//! over an operation is χ² with the summed degrees of freedom
//! (Bar-Shalom, Li & Kirubarajan, "Estimation with Applications to Tracking
//! and Navigation", §5.4). A spike or a jump in the log shows as an
//! operation whose sum is far above its χ² quantile and as a large
//! normalized innovation r_i/√S_ii at its time.

use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::kalman::Innovation;

/// How many of the largest normalized innovations [`InnovationStats`] keeps.
pub const WORST_KEPT: usize = 10;

/// Which measurement an innovation belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measurement {
    /// Output velocity East (m/s).
    VelocityEast,
    /// Output velocity North (m/s).
    VelocityNorth,
    /// |f̄| − g of the alignment (m/s²).
    Gravity,
}

impl Measurement {
    pub fn name(self) -> &'static str {
        match self {
            Measurement::VelocityEast => "V_E",
            Measurement::VelocityNorth => "V_N",
            Measurement::Gravity => "gravity",
        }
    }
}

/// The innovations of one operation.
#[derive(Debug, Clone, PartialEq)]
pub struct OperationNis {
    /// Operation number from 0 (files and messages write it from 1).
    pub op: usize,
    /// Σ rᵀS⁻¹r over the operation's measurements.
    pub nis: f64,
    /// Degrees of freedom of that sum (2 per velocity output, 1 per gravity
    /// measurement).
    pub dof: usize,
    /// Largest |r_i/√S_ii| in the operation.
    pub max_normalized: f64,
}

/// One large normalized innovation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outlier {
    pub op: usize,
    /// Navigation time of the output (s since the operation's navigation
    /// start); 0 for the gravity measurement of the alignment.
    pub t_nav: f64,
    pub measurement: Measurement,
    /// r_i/√S_ii.
    pub normalized: f64,
}

/// Innovation statistics of a whole run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InnovationStats {
    pub per_operation: Vec<OperationNis>,
    /// The largest |normalized| innovations, largest first (at most
    /// [`WORST_KEPT`]).
    pub worst: Vec<Outlier>,
}

/// The χ² test of one sum: two-sided at the stated significance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChiSquareTest {
    pub nis: f64,
    pub dof: usize,
    /// The α/2 and 1 − α/2 quantiles of χ²(dof).
    pub lower: f64,
    pub upper: f64,
}

impl ChiSquareTest {
    fn new(nis: f64, dof: usize, significance: f64) -> Option<ChiSquareTest> {
        let chi = ChiSquared::new(dof as f64).ok()?;
        Some(ChiSquareTest {
            nis,
            dof,
            lower: chi.inverse_cdf(0.5 * significance),
            upper: chi.inverse_cdf(1.0 - 0.5 * significance),
        })
    }
    pub fn passed(&self) -> bool {
        self.nis >= self.lower && self.nis <= self.upper
    }
    /// NIS per degree of freedom (≈ 1 when consistent).
    pub fn ratio(&self) -> f64 {
        self.nis / self.dof as f64
    }
}

/// The χ² tests of a run: per operation (in operation order) and over all
/// measurements together.
#[derive(Debug, Clone, PartialEq)]
pub struct ConsistencyTest {
    pub significance: f64,
    pub per_operation: Vec<(usize, ChiSquareTest)>,
    pub overall: Option<ChiSquareTest>,
}

impl ConsistencyTest {
    /// Operations (from 0) whose test failed.
    pub fn failed_operations(&self) -> Vec<usize> {
        self.per_operation
            .iter()
            .filter(|(_, t)| !t.passed())
            .map(|(op, _)| *op)
            .collect()
    }
}

impl InnovationStats {
    /// Two-sided χ² tests at `significance` (e.g. 0.05): an operation fails
    /// when its NIS sum lies outside the α/2 … 1 − α/2 quantiles of χ²(dof).
    /// Operations without measurements and a significance outside (0, 1)
    /// give no test.
    pub fn chi_square_test(&self, significance: f64) -> ConsistencyTest {
        let ok = significance > 0.0 && significance < 1.0;
        let per_operation = self
            .per_operation
            .iter()
            .filter(|o| ok && o.dof > 0)
            .filter_map(|o| ChiSquareTest::new(o.nis, o.dof, significance).map(|t| (o.op, t)))
            .collect();
        let (nis, dof) = self
            .per_operation
            .iter()
            .fold((0.0, 0), |(n, d), o| (n + o.nis, d + o.dof));
        let overall = if ok && dof > 0 {
            ChiSquareTest::new(nis, dof, significance)
        } else {
            None
        };
        ConsistencyTest {
            significance,
            per_operation,
            overall,
        }
    }
}

impl InnovationStats {
    /// The tests of [`InnovationStats::chi_square_test`] as one family whose
    /// false-alarm rate is at most `significance` (Bonferroni): each of the
    /// m tests (every operation with measurements, and the overall sum) at
    /// `significance`/m. A calibration passes or fails as a whole, so it is
    /// the family's rate that a clean run must meet: 15 tests at 1 % each
    /// would refuse about one clean calibration in seven.
    pub fn family_test(&self, significance: f64) -> ConsistencyTest {
        let m = self.per_operation.iter().filter(|o| o.dof > 0).count()
            + usize::from(self.per_operation.iter().any(|o| o.dof > 0));
        self.chi_square_test(significance / m.max(1) as f64)
    }
}

/// Collects innovations as a filter runs.
#[derive(Debug, Clone, Default)]
pub struct InnovationLog {
    per_operation: Vec<OperationNis>,
    worst: Vec<Outlier>,
}

impl InnovationLog {
    pub fn new(operations: usize) -> Self {
        InnovationLog {
            per_operation: Vec::with_capacity(operations),
            worst: Vec::with_capacity(WORST_KEPT + 1),
        }
    }

    fn entry(&mut self, op: usize) -> &mut OperationNis {
        if !matches!(self.per_operation.last(), Some(o) if o.op == op) {
            self.per_operation.push(OperationNis {
                op,
                nis: 0.0,
                dof: 0,
                max_normalized: 0.0,
            });
        }
        self.per_operation.last_mut().expect("pushed above")
    }

    fn add<const D: usize>(
        &mut self,
        op: usize,
        t_nav: f64,
        kinds: [Measurement; D],
        inn: &Innovation<D>,
    ) {
        let e = self.entry(op);
        e.nis += inn.nis;
        e.dof += D;
        let mut cands = [(0.0, Measurement::Gravity); D];
        for (i, kind) in kinds.into_iter().enumerate() {
            let z = inn.r[i] / inn.s[(i, i)].sqrt();
            e.max_normalized = e.max_normalized.max(z.abs());
            cands[i] = (z, kind);
        }
        for (z, measurement) in cands {
            let full = self.worst.len() >= WORST_KEPT;
            if full
                && self
                    .worst
                    .last()
                    .is_some_and(|w| w.normalized.abs() >= z.abs())
            {
                continue;
            }
            let at = self
                .worst
                .partition_point(|w| w.normalized.abs() >= z.abs());
            self.worst.insert(
                at,
                Outlier {
                    op,
                    t_nav,
                    measurement,
                    normalized: z,
                },
            );
            self.worst.truncate(WORST_KEPT);
        }
    }

    /// A velocity output's innovation (E, N).
    pub fn velocity(&mut self, op: usize, t_nav: f64, inn: &Innovation<2>) {
        self.add(
            op,
            t_nav,
            [Measurement::VelocityEast, Measurement::VelocityNorth],
            inn,
        );
    }

    /// An alignment's gravity innovation.
    pub fn gravity(&mut self, op: usize, inn: &Innovation<1>) {
        self.add(op, 0.0, [Measurement::Gravity], inn);
    }

    pub fn stats(&self) -> InnovationStats {
        InnovationStats {
            per_operation: self.per_operation.clone(),
            worst: self.worst.clone(),
        }
    }
}
