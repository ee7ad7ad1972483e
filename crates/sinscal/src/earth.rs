//! Earth model: WGS84 ellipsoid, Somigliana normal gravity with the free-air
//! height term, radii of curvature and the Earth rate in the local ENU frame.
//!
//! Source: NIMA TR8350.2, "Department of Defense World Geodetic System 1984",
//! 3rd ed., §3 (defining constants) and §4 (normal gravity, eq. 4-1 and 4-3).

use nalgebra::Vector3;

/// Semi-major axis a (m).
pub const WGS84_A: f64 = 6_378_137.0;
/// Flattening f.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// Earth rotation rate Ω (rad/s).
pub const WGS84_OMEGA: f64 = 7.292_115e-5;
/// Standard gravity g₀ (m/s², CGPM 1901): the value of 1 g in the units g,
/// mg and µg of files and reports, not the gravity of any site.
pub const STANDARD_GRAVITY: f64 = 9.806_65;
/// Geocentric gravitational constant GM (m³/s²).
pub const WGS84_GM: f64 = 3.986_004_418e14;
/// Normal gravity at the equator γ_e (m/s²).
pub const GAMMA_EQUATOR: f64 = 9.780_325_335_9;
/// Normal gravity at the poles γ_p (m/s²).
pub const GAMMA_POLE: f64 = 9.832_184_937_8;

/// First eccentricity squared e² = f(2 − f).
pub fn e2() -> f64 {
    WGS84_F * (2.0 - WGS84_F)
}

/// Semi-minor axis b = a(1 − f).
pub fn semi_minor_axis() -> f64 {
    WGS84_A * (1.0 - WGS84_F)
}

/// Normal gravity on the ellipsoid (Somigliana closed form), latitude in rad.
pub fn somigliana(lat_rad: f64) -> f64 {
    let b = semi_minor_axis();
    let k = b * GAMMA_POLE / (WGS84_A * GAMMA_EQUATOR) - 1.0;
    let s2 = lat_rad.sin().powi(2);
    GAMMA_EQUATOR * (1.0 + k * s2) / (1.0 - e2() * s2).sqrt()
}

/// Normal gravity at height h above the ellipsoid (TR8350.2 eq. 4-3, the
/// second-order free-air expansion).
pub fn normal_gravity(lat_rad: f64, height_m: f64) -> f64 {
    let b = semi_minor_axis();
    let m = WGS84_OMEGA * WGS84_OMEGA * WGS84_A * WGS84_A * b / WGS84_GM;
    let s2 = lat_rad.sin().powi(2);
    let a = WGS84_A;
    somigliana(lat_rad)
        * (1.0 - 2.0 / a * (1.0 + WGS84_F + m - 2.0 * WGS84_F * s2) * height_m
            + 3.0 * height_m * height_m / (a * a))
}

/// A bench site: geodetic latitude, longitude and height, with the derived
/// quantities the navigator and the error model use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Site {
    pub lat_rad: f64,
    pub lon_rad: f64,
    pub height_m: f64,
}

impl Site {
    /// Default bench site of the specification: L = 55.75°, h = 200 m.
    pub fn default_bench() -> Self {
        Site {
            lat_rad: 55.75_f64.to_radians(),
            lon_rad: 37.6_f64.to_radians(),
            height_m: 200.0,
        }
    }

    /// Meridian radius of curvature plus height, R_M + h (m).
    pub fn r_meridian(&self) -> f64 {
        meridian_radius(self.lat_rad) + self.height_m
    }

    /// Prime-vertical radius of curvature plus height, R_N + h (m).
    pub fn r_prime_vertical(&self) -> f64 {
        prime_vertical_radius(self.lat_rad) + self.height_m
    }

    /// Normal gravity magnitude at the site (m/s²).
    pub fn gravity(&self) -> f64 {
        normal_gravity(self.lat_rad, self.height_m)
    }

    /// Earth rate in ENU: (0, Ω cos L, Ω sin L) (rad/s).
    pub fn earth_rate_enu(&self) -> Vector3<f64> {
        earth_rate_enu(self.lat_rad)
    }

    /// Schuler period 2π·√(R/g) with R the Gaussian mean radius √(R_M R_N) (s).
    pub fn schuler_period_s(&self) -> f64 {
        let r = (self.r_meridian() * self.r_prime_vertical()).sqrt();
        2.0 * std::f64::consts::PI * (r / self.gravity()).sqrt()
    }
}

/// Meridian radius of curvature R_M = a(1 − e²)/(1 − e² sin²L)^{3/2} (m).
pub fn meridian_radius(lat_rad: f64) -> f64 {
    let s2 = lat_rad.sin().powi(2);
    WGS84_A * (1.0 - e2()) / (1.0 - e2() * s2).powf(1.5)
}

/// Prime-vertical radius of curvature R_N = a/√(1 − e² sin²L) (m).
pub fn prime_vertical_radius(lat_rad: f64) -> f64 {
    let s2 = lat_rad.sin().powi(2);
    WGS84_A / (1.0 - e2() * s2).sqrt()
}

/// Earth rate expressed in the local ENU frame (rad/s).
pub fn earth_rate_enu(lat_rad: f64) -> Vector3<f64> {
    Vector3::new(
        0.0,
        WGS84_OMEGA * lat_rad.cos(),
        WGS84_OMEGA * lat_rad.sin(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// TR8350.2 table 3.4 values; the closed form must reproduce its own
    /// defining constants at the equator and pole to 1e-9.
    #[test]
    fn somigliana_matches_published_equator_and_pole() {
        assert!((somigliana(0.0) - 9.780_325_335_9).abs() < 1e-9);
        assert!((somigliana(std::f64::consts::FRAC_PI_2) - 9.832_184_937_8).abs() < 1e-9);
    }

    /// The International Gravity Formula 1980 series,
    /// γ = γe(1 + 0.0053024 sin²L − 0.0000058 sin²2L), is an independent
    /// truncated expansion of the same field; with WGS84's γe it agrees with
    /// the closed form to its truncation error (≈ 0.1 mGal = 1e-6 m/s²).
    #[test]
    fn somigliana_matches_igf1980_series() {
        for deg in (0..=90).step_by(5) {
            let l = (deg as f64).to_radians();
            let series = GAMMA_EQUATOR
                * (1.0 + 0.005_302_4 * l.sin().powi(2) - 0.000_005_8 * (2.0 * l).sin().powi(2));
            assert!((somigliana(l) - series).abs() < 1e-6, "{deg}°");
        }
    }

    /// The free-air gradient near the surface is ≈ −3.086e-6 s⁻² (textbook
    /// value 0.3086 mGal/m); the height term must give it to 0.5%.
    #[test]
    fn free_air_gradient() {
        let lat = 45f64.to_radians();
        let grad = (normal_gravity(lat, 100.0) - normal_gravity(lat, 0.0)) / 100.0;
        assert!((grad + 3.086e-6).abs() < 0.005 * 3.086e-6, "{grad}");
    }

    /// At the equator R_M = a(1 − e²) and R_N = a; at the pole both equal a²/b.
    #[test]
    fn radii_limits() {
        assert!((meridian_radius(0.0) - WGS84_A * (1.0 - e2())).abs() < 1e-6);
        assert!((prime_vertical_radius(0.0) - WGS84_A).abs() < 1e-6);
        let pole = std::f64::consts::FRAC_PI_2;
        let ab = WGS84_A * WGS84_A / semi_minor_axis();
        assert!((meridian_radius(pole) - ab).abs() < 1e-4);
        assert!((prime_vertical_radius(pole) - ab).abs() < 1e-4);
    }

    /// Schuler period at the default site ≈ 84.4 min.
    #[test]
    fn schuler_period_default_site() {
        let t = Site::default_bench().schuler_period_s() / 60.0;
        assert!((t - 84.4).abs() < 0.2, "{t}");
    }
}
