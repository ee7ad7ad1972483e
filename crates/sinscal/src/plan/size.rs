//! The memory budget of one operation (the simulator holds its base motion
//! whole): an operation too long for it is refused up front.

/// The most memory one operation may need (bytes): the simulator holds
/// the base motion of a whole operation, 24 bytes per output interval
/// (three f64 vibration knots), so the length of an operation is bounded
/// by this over the output rate (1 GiB: 12.4 years at 10 Hz, far above any
/// bench plan, yet an `align_s = 1e12` is refused up front instead of
/// aborting on an allocation).
pub const MAX_OPERATION_BYTES: f64 = 1024.0 * 1024.0 * 1024.0;
/// Bytes held per output interval of an operation (see [`MAX_OPERATION_BYTES`]).
pub const BYTES_PER_OUTPUT_INTERVAL: f64 = 24.0;

/// Refuses an operation of `duration_s` whose size at `output_rate_hz`
/// would exceed [`MAX_OPERATION_BYTES`]; names the longest of its parts.
pub(super) fn check_operation_size(
    duration_s: f64,
    output_rate_hz: f64,
    parts: &[(String, f64)],
) -> Result<(), (String, String)> {
    let need = BYTES_PER_OUTPUT_INTERVAL * (duration_s * output_rate_hz + 2.0);
    if need.is_finite() && need <= MAX_OPERATION_BYTES {
        return Ok(());
    }
    let (field, value) = parts
        .iter()
        .fold(("nav_s".to_string(), f64::NEG_INFINITY), |a, b| {
            if b.1 > a.1 {
                b.clone()
            } else {
                a
            }
        });
    let max_s = MAX_OPERATION_BYTES / BYTES_PER_OUTPUT_INTERVAL / output_rate_hz;
    Err((
        field,
        format!(
            "{value} s makes the operation {duration_s:.6e} s long, which would need {} of memory \
             ({BYTES_PER_OUTPUT_INTERVAL} bytes per output interval at {output_rate_hz} Hz), \
             above the limit of {}: expected an operation of at most {max_s:.3e} s",
            human_bytes(need),
            human_bytes(MAX_OPERATION_BYTES)
        ),
    ))
}

/// A byte count for messages (`1.5 GiB`).
pub fn human_bytes(n: f64) -> String {
    let units = ["bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = n;
    let mut i = 0;
    while v >= 1024.0 && i + 1 < units.len() {
        v /= 1024.0;
        i += 1;
    }
    if i == 0 {
        format!("{v:.0} {}", units[0])
    } else if v.is_finite() && i + 1 < units.len() {
        format!("{v:.1} {}", units[i])
    } else {
        format!("{n:.3e} bytes")
    }
}
