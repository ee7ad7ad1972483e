//! The plan's error type and the text for a TOML that does not parse: the
//! toml crate's message, with a note on where a missing field belongs.

use super::file::PlanFile;

/// What is wrong with a plan: the file's error type, naming the file (or
/// `<built-in>`) and the field.
pub type PlanError = crate::file_error::FileError;

/// The toml crate's message (line, column, the offending line, what serde
/// expected), indented under the file name, plus a note for a missing
/// required field saying where it belongs and, inside an `[[operation]]`,
/// which operation it is.
pub(super) fn syntax_message(e: &toml::de::Error, text: &str) -> String {
    let mut message = e.to_string().trim_end().replace('\n', "\n  ");
    if let Some(note) = missing_field_note(e, text) {
        message.push_str("\n  note: ");
        message.push_str(&note);
    }
    message
}

/// An operation with neither `orientation` nor `attitude`, or neither
/// `turn` nor `step`: the message of a missing required field, at the
/// operation's `[[operation]]` header, as the toml crate words it (these
/// fields were required before the alternatives existed).
pub(super) fn missing_either(file: &PlanFile, text: &str) -> Option<String> {
    let (k, field) = file.operations.iter().enumerate().find_map(|(k, o)| {
        if o.orientation.is_empty() && o.attitude.is_none() {
            Some((k, "orientation"))
        } else if o.turn.is_none() && o.steps.is_none() {
            Some((k, "turn"))
        } else {
            None
        }
    })?;
    let header = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.replace([' ', '\t'], "").starts_with("[[operation]]"))
        .nth(k);
    let place = match header {
        Some((i, line)) => format!(
            "TOML parse error at line {}, column 1\n  |\n{} | {line}\n  | ^\n",
            i + 1,
            i + 1
        ),
        None => String::new(),
    };
    let alternative = if field == "turn" {
        "a list of steps ([[operation.step]], each with turn and rest_s)"
    } else {
        "`attitude` (Euler angles)"
    };
    Some(format!(
        "{}\n  note: every [[operation]] needs `orientation` (e.g. \"E=+x N=+y U=+z\") and \
         `turn` (e.g. {{ axis = \"U\", angle_deg = 180 }}) (operation {}); instead of \
         `{field}` it may give {alternative}",
        format!("{place}missing field `{field}`").replace('\n', "\n  "),
        k + 1
    ))
}

fn missing_field_note(e: &toml::de::Error, text: &str) -> Option<String> {
    let field = e
        .message()
        .trim()
        .strip_prefix("missing field `")?
        .strip_suffix('`')?;
    // 1-based number of the `[[operation]]` header at or before the error's
    // line (TOML allows blanks inside the brackets).
    let op = e.span().and_then(|span| {
        let start = span.start.min(text.len());
        let line_end = text
            .get(start..)?
            .find('\n')
            .map_or(text.len(), |i| start + i);
        let n = text[..line_end]
            .lines()
            .filter(|l| l.replace([' ', '\t'], "").starts_with("[[operation]]"))
            .count();
        (n > 0).then_some(n)
    });
    let in_op = op.map_or(String::new(), |k| format!(" (operation {k})"));
    let note = match field {
        "operation" => "a plan needs at least one [[operation]] table, each with \
                        `orientation` and `turn`"
            .to_string(),
        "orientation" | "turn" => format!(
            "every [[operation]] needs `orientation` (e.g. \"E=+x N=+y U=+z\") and \
             `turn` (e.g. {{ axis = \"U\", angle_deg = 180 }}){in_op}"
        ),
        "axis" | "angle_deg" => {
            format!("every turn needs `axis` (E, N or U, optionally signed) and `angle_deg`{in_op}")
        }
        "lat_deg" | "lon_deg" | "height_m" => "a [site] table, when given, needs lat_deg, \
             lon_deg and height_m (the defaults apply only when [site] is absent)"
            .to_string(),
        "sample_rate_hz" | "output_rate_hz" | "gap_s" | "vibration_sigma_m_s" => {
            "a [bench] table, when given, needs sample_rate_hz, output_rate_hz, gap_s and \
             vibration_sigma_m_s (the defaults apply only when [bench] is absent)"
                .to_string()
        }
        "align_s" | "nav_s" | "rate_deg_s" | "accel_deg_s2" => {
            "a [defaults] table, when given, needs align_s, nav_s, rate_deg_s and \
             accel_deg_s2 (the defaults apply only when [defaults] is absent)"
                .to_string()
        }
        _ => return None,
    };
    Some(note)
}
