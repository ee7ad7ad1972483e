//! Concrete instrument errors in matrix form, applied to true motion, and
//! the size-effect products.

use nalgebra::{Matrix3, Vector3};

use super::param::{Param, ParamVector, N_PARAMS};

/// Concrete instrument errors of one unit (a draw or a calibration estimate)
/// in matrix form, ready to be applied to true motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InstrumentErrors {
    pub p: ParamVector,
}

impl InstrumentErrors {
    pub fn new(p: ParamVector) -> Self {
        InstrumentErrors { p }
    }

    pub fn get(&self, param: Param) -> f64 {
        self.p[param.index()]
    }

    pub fn accel_bias(&self) -> Vector3<f64> {
        Vector3::new(
            self.get(Param::BAx),
            self.get(Param::BAy),
            self.get(Param::BAz),
        )
    }

    pub fn gyro_bias(&self) -> Vector3<f64> {
        Vector3::new(
            self.get(Param::BGx),
            self.get(Param::BGy),
            self.get(Param::BGz),
        )
    }

    /// diag(s_a) + Γ_a (the accelerometer error matrix, without identity).
    pub fn accel_matrix(&self) -> Matrix3<f64> {
        use Param::*;
        Matrix3::new(
            self.get(SAx),
            0.0,
            0.0,
            self.get(GammaAYx),
            self.get(SAy),
            0.0,
            self.get(GammaAZx),
            self.get(GammaAZy),
            self.get(SAz),
        )
    }

    /// diag(s_g) + Γ_g (the gyro error matrix, without identity).
    pub fn gyro_matrix(&self) -> Matrix3<f64> {
        use Param::*;
        Matrix3::new(
            self.get(SGx),
            self.get(GammaGXy),
            self.get(GammaGXz),
            self.get(GammaGYx),
            self.get(SGy),
            self.get(GammaGYz),
            self.get(GammaGZx),
            self.get(GammaGZy),
            self.get(SGz),
        )
    }

    fn vector(&self, first: Param) -> Vector3<f64> {
        let i = first.index();
        Vector3::new(self.p[i], self.p[i + 1], self.p[i + 2])
    }

    /// Accelerometer quadratic terms k2 (s²/m): f̃_i += k2_i f_i².
    pub fn accel_quadratic(&self) -> Vector3<f64> {
        self.vector(Param::K2x)
    }

    /// Accelerometer scale asymmetry: f̃_i += as_i |f_i|.
    pub fn accel_asymmetry(&self) -> Vector3<f64> {
        self.vector(Param::AsX)
    }

    /// Gyro scale asymmetry: ω̃_i += asg_i |ω_i|.
    pub fn gyro_asymmetry(&self) -> Vector3<f64> {
        self.vector(Param::AsgX)
    }

    /// Gyro g-sensitivity G (rad/s per m/s², row i = gyro i): ω̃ += G f.
    pub fn gyro_g_sensitivity(&self) -> Matrix3<f64> {
        let i = Param::GsXx.index();
        Matrix3::from_row_slice(&self.p.as_slice()[i..i + 9])
    }

    /// Accelerometer–gyro time offset τ (s): the accelerometer increment
    /// labelled t integrates f over (t − dt − τ, t − τ].
    pub fn time_offset(&self) -> f64 {
        self.get(Param::TauGa)
    }

    /// Whether any extended term is nonzero.
    pub fn has_extended(&self) -> bool {
        self.p.as_slice()[N_PARAMS..].iter().any(|v| *v != 0.0)
    }

    /// Proof-mass offsets ρ in docs/model.md order (xy, xz, yx, yz, zx, zy).
    pub fn rho(&self) -> [f64; 6] {
        let i = Param::RhoXy.index();
        [
            self.p[i],
            self.p[i + 1],
            self.p[i + 2],
            self.p[i + 3],
            self.p[i + 4],
            self.p[i + 5],
        ]
    }

    /// Size effect split into its two integrable parts: `quad` holds the
    /// (integrated) centripetal products ∫ω_iω_j dt, `ddot` the integrated
    /// angular acceleration ∫ω̇ dt = Δω (integration by parts).
    pub fn size_effect(&self, quad: &RateProducts, d_rate: &Vector3<f64>) -> Vector3<f64> {
        size_effect_jacobian(quad, d_rate)
            * nalgebra::SVector::<f64, 6>::from_row_slice(&self.rho())
    }
}

/// Integrated products of body rates over an interval: ∫ω_xω_y, ∫ω_xω_z, ∫ω_yω_z.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RateProducts {
    pub xy: f64,
    pub xz: f64,
    pub yz: f64,
}

impl RateProducts {
    /// Products of a constant rate over duration dt.
    pub fn constant(w: &Vector3<f64>, dt: f64) -> Self {
        RateProducts {
            xy: w.x * w.y * dt,
            xz: w.x * w.z * dt,
            yz: w.y * w.z * dt,
        }
    }
}

/// ∂Δf_size/∂ρ as a 3×6 matrix for integrated products and rate change.
pub fn size_effect_jacobian(
    quad: &RateProducts,
    d_rate: &Vector3<f64>,
) -> nalgebra::SMatrix<f64, 3, 6> {
    let mut m = nalgebra::SMatrix::<f64, 3, 6>::zeros();
    // Δf_x = ρ_xy(ω_xω_y − ω̇_z) + ρ_xz(ω_xω_z + ω̇_y)
    m[(0, 0)] = quad.xy - d_rate.z;
    m[(0, 1)] = quad.xz + d_rate.y;
    // Δf_y = ρ_yx(ω_yω_x + ω̇_z) + ρ_yz(ω_yω_z − ω̇_x)
    m[(1, 2)] = quad.xy + d_rate.z;
    m[(1, 3)] = quad.yz - d_rate.x;
    // Δf_z = ρ_zx(ω_zω_x − ω̇_y) + ρ_zy(ω_zω_y + ω̇_x)
    m[(2, 4)] = quad.xz - d_rate.y;
    m[(2, 5)] = quad.yz + d_rate.x;
    m
}
