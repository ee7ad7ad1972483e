//! One parsed record of a log, before any check that needs its
//! neighbours, how precisely its time and interval are written, and how a
//! format names its records in messages.

/// One parsed record, before any check that needs its neighbours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawRecord {
    /// CSV line or binary record number (from 1).
    pub line: u64,
    pub t: f64,
    pub v: [f64; 6],
    pub dt: Option<f64>,
    /// How precisely `t` and `dt` are written (see [`Written`]).
    pub written: Written,
}

/// How precisely a record's time and interval are written, which bounds
/// how well the time stamps can give an interval (the checks of
/// `io::timing`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Written {
    /// Decimal text: half a unit in the last written digit of `t` and of
    /// `dt` (s; `12.50` → 0.005 s, `1.5e-3` → 5e-5 s, `250` ms → 5e-4 s).
    Text { t: f64, dt: f64 },
    /// The f64 bits (the binary log): as precise as the shortest decimal
    /// that reads back to the value, which is what a CSV of the same
    /// values holds, so that a log converted from CSV is judged as the CSV
    /// was.
    Bits,
    /// float32 time stamps (the PSINS layout): half a float32 ulp of `t`;
    /// `dt` is the stated interval, not read from the record.
    Float32,
}

impl RawRecord {
    /// Half the resolution with which `t` is written (s).
    pub fn t_res(&self) -> f64 {
        match self.written {
            Written::Text { t, .. } => t,
            Written::Bits => shortest_res(self.t),
            Written::Float32 => half_ulp_f32(self.t),
        }
    }

    /// Half the resolution with which `dt` is written (s), when the record
    /// carries its own `dt` (`None`: no dt, or the stated interval).
    pub fn dt_res(&self) -> Option<f64> {
        let dt = self.dt?;
        match self.written {
            Written::Text { dt, .. } => Some(dt),
            Written::Bits => Some(shortest_res(dt)),
            Written::Float32 => None,
        }
    }
}

/// Half a unit in the last digit of a decimal number as written: `0.0101`
/// → 5e-5, `1.5e-3` → 5e-5, `7` → 0.5, `2.50` → 0.005 (trailing zeros
/// count: they were written). `cell` is the number's text only.
pub fn text_res(cell: &[u8]) -> f64 {
    let mut decimals: i32 = 0;
    let mut after_dot = false;
    let mut exp: i32 = 0;
    for (i, &c) in cell.iter().enumerate() {
        match c {
            b'.' => after_dot = true,
            b'0'..=b'9' if after_dot => decimals = decimals.saturating_add(1),
            b'e' | b'E' => {
                exp = exponent(&cell[i + 1..]);
                break;
            }
            _ => {}
        }
    }
    0.5 * 10f64.powi(exp.saturating_sub(decimals))
}

/// The exponent after the `e` of a number's text (clamped: beyond ±400
/// every f64 is 0 or infinite anyway).
fn exponent(text: &[u8]) -> i32 {
    let (sign, digits) = match text.first() {
        Some(b'-') => (-1, &text[1..]),
        Some(b'+') => (1, &text[1..]),
        _ => (1, text),
    };
    let mut e: i32 = 0;
    for &c in digits.iter().take_while(|c| c.is_ascii_digit()) {
        e = (e * 10 + i32::from(c - b'0')).min(400);
    }
    sign * e
}

/// Half a unit in the last digit of the shortest decimal that reads back
/// to `x` (as `{:e}` prints it, e.g. `2.5e-3`).
pub fn shortest_res(x: f64) -> f64 {
    let mut buf = Digits::default();
    // Writing into the fixed buffer cannot fail: `{:e}` of an f64 is at
    // most 24 bytes.
    let _ = std::fmt::Write::write_fmt(&mut buf, format_args!("{x:e}"));
    text_res(&buf.bytes[..buf.len])
}

/// Half the distance from float32's `t` to the next float32 away from
/// zero: the rounding of a time stamp stored as float32.
pub fn half_ulp_f32(t: f64) -> f64 {
    ulp_f32(t) / 2.0
}

/// The distance from float32's `t` to the next float32 away from zero:
/// the step of float32 time stamps near `t` (0.0156 s at 131 072 s).
pub fn ulp_f32(t: f64) -> f64 {
    let f = (t as f32).abs();
    let next = f32::from_bits(f.to_bits() + 1);
    next as f64 - f as f64
}

/// `x` to `digits` significant digits, without trailing zeros (1000,
/// 99.998, 0.0101), for messages.
pub fn significant(x: f64, digits: i32) -> String {
    if !x.is_finite() || x == 0.0 {
        return x.to_string();
    }
    let decimals = (digits - 1 - x.abs().log10().floor() as i32).clamp(0, 30) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A small stack buffer for the digits of one number.
#[derive(Default)]
struct Digits {
    bytes: [u8; 32],
    len: usize,
}

impl std::fmt::Write for Digits {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let b = s.as_bytes();
        let end = self.len + b.len();
        if end > self.bytes.len() {
            return Err(std::fmt::Error);
        }
        self.bytes[self.len..end].copy_from_slice(b);
        self.len = end;
        Ok(())
    }
}

/// How the records of a format are named in messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    Line,
    Record,
}

impl Place {
    pub fn at(self, n: u64) -> String {
        match self {
            Place::Line => format!("line {n}"),
            Place::Record => format!("record {n}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_written_digit_gives_the_resolution() {
        for (text, res) in [
            ("0.0101", 5e-5),
            ("1.5e-3", 5e-5),
            ("7", 0.5),
            ("2.50", 5e-3),
            ("-12.5E+2", 5.0),
            ("0.010000", 5e-7),
        ] {
            let got = text_res(text.as_bytes());
            assert!((got - res).abs() <= 1e-12 * res, "{text}: {got} vs {res}");
        }
        assert!((shortest_res(0.0025) - 5e-5).abs() < 1e-18);
        assert!((shortest_res(0.01) - 5e-3).abs() < 1e-15);
        // float32 steps by 2^-6 s from 131 072 s (2^17) up.
        assert_eq!(ulp_f32(131_072.0), 1.0 / 64.0);
        assert_eq!(ulp_f32(131_071.0), 1.0 / 128.0);
    }
}
