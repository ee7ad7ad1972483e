//! Reads a rendered panel back from its SVG text, and checks what every
//! panel must do to read at a glance (the tests of each section's panels).

/// A tick label: its pixel along its axis and its text.
pub(crate) struct Label {
    pub(crate) px: f64,
    pub(crate) text: String,
}

pub(crate) struct Read {
    pub(crate) x_labels: Vec<Label>,
    pub(crate) y_labels: Vec<Label>,
    /// Pixel ends of the x and the y axis line.
    pub(crate) x_axis: (f64, f64),
    pub(crate) y_axis: (f64, f64),
    /// The pixels of the data's lines and dots (the legend left out).
    pub(crate) data: Vec<(f64, f64)>,
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let i = tag.find(&key)? + key.len();
    Some(&tag[i..i + tag[i..].find('"')?])
}

/// Each `<name …>` element: its opening tag and its text content.
fn elements<'a>(svg: &'a str, name: &str) -> Vec<(&'a str, &'a str)> {
    let open = format!("<{name} ");
    let close = format!("</{name}>");
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find(&open) {
        rest = &rest[i..];
        let end = rest.find('>').expect("a closed tag");
        let tag = &rest[..end];
        let content = if tag.ends_with('/') {
            ""
        } else {
            &rest[end + 1..rest.find(&close).expect("a closing tag")]
        };
        out.push((tag, content.trim()));
        rest = &rest[end..];
    }
    out
}

fn num(tag: &str, name: &str) -> f64 {
    attr(tag, name)
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("attribute {name} of {tag}"))
}

fn points(tag: &str) -> Vec<(f64, f64)> {
    attr(tag, "points")
        .unwrap_or("")
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').expect("x,y");
            (x.parse().expect("x"), y.parse().expect("y"))
        })
        .collect()
}

pub(crate) fn read(svg: &str, legend_px: u32) -> Read {
    let legend_x = num(svg, "width") - f64::from(legend_px);
    // The panel's tick labels are 15 px fonts, which the backend writes as 15/1.24.
    let label_size = format!("{}", 15.0f64 / 1.24);
    let (mut x_labels, mut y_labels) = (Vec::new(), Vec::new());
    for (tag, text) in elements(svg, "text") {
        if attr(tag, "font-size") != Some(label_size.as_str()) || attr(tag, "transform").is_some() {
            continue;
        }
        let label = |px| Label {
            px,
            text: text.to_string(),
        };
        match (attr(tag, "text-anchor"), attr(tag, "dy")) {
            (Some("end"), Some("0.5ex")) => y_labels.push(label(num(tag, "y"))),
            (Some("middle"), Some("0.76em")) => x_labels.push(label(num(tag, "x"))),
            _ => {}
        }
    }
    let (mut x_axis, mut y_axis) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
    let mut data = Vec::new();
    for (tag, _) in elements(svg, "polyline") {
        let p = points(tag);
        if attr(tag, "stroke") == Some("#000000") {
            // Axis lines and tick marks: the longest of each direction is the axis.
            if let [a, b] = p[..] {
                if a.0 == b.0 && (b.1 - a.1).abs() > (y_axis.1 - y_axis.0).abs() {
                    y_axis = (a.1.min(b.1), a.1.max(b.1));
                } else if a.1 == b.1 && (b.0 - a.0).abs() > (x_axis.1 - x_axis.0).abs() {
                    x_axis = (a.0.min(b.0), a.0.max(b.0));
                }
            }
        } else if p.iter().any(|q| q.0 < legend_x) {
            data.extend(p);
        }
    }
    for (tag, _) in elements(svg, "circle") {
        let c = (num(tag, "cx"), num(tag, "cy"));
        if c.0 < legend_x {
            data.push(c);
        }
    }
    Read {
        x_labels,
        y_labels,
        x_axis,
        y_axis,
        data,
    }
}

/// Reads a panel and asserts, on both axes: the labels are short (no
/// `-6e-17`), each sits where its value belongs, a zero prints as `0`
/// (not `-0`); the axis covers every data pixel and exceeds the data by
/// no more than the margin rule.
pub(crate) fn assert_reads_well(svg: &str, x_log: bool, y_log: bool, legend_px: u32) -> Read {
    let r = read(svg, legend_px);
    assert!(!r.data.is_empty(), "no data drawn");
    let xs: Vec<f64> = r.data.iter().map(|p| p.0).collect();
    let ys: Vec<f64> = r.data.iter().map(|p| p.1).collect();
    assert_axis("x", &r.x_labels, r.x_axis, x_log, &xs);
    assert_axis("y", &r.y_labels, r.y_axis, y_log, &ys);
    r
}

fn assert_axis(name: &str, labels: &[Label], axis: (f64, f64), log: bool, data: &[f64]) {
    let texts: Vec<&str> = labels.iter().map(|l| l.text.as_str()).collect();
    assert!(labels.len() >= 2, "{name} axis: labels {texts:?}");
    let scale = |v: f64| if log { v.log10() } else { v };
    // The labels' values against their pixels: a straight line (least squares).
    let pts: Vec<(f64, f64)> = labels
        .iter()
        .map(|l| {
            let v: f64 = l
                .text
                .parse()
                .unwrap_or_else(|_| panic!("{name} label {:?}", l.text));
            (l.px, scale(v))
        })
        .collect();
    let n = pts.len() as f64;
    let (mp, mu) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = pts.iter().map(|p| (p.0 - mp) * (p.1 - mu)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mp).powi(2)).sum::<f64>();
    let at = |px: f64| mu + slope * (px - mp);
    let per_px = slope.abs();
    for (l, p) in labels.iter().zip(&pts) {
        assert!(
            (at(p.0) - p.1).abs() <= 1.5 * per_px,
            "{name} label {:?} off its place: {texts:?}",
            l.text
        );
        assert!(
            l.text.chars().count() <= 6,
            "{name} label {:?} too long",
            l.text
        );
    }
    let (a0, a1) = (at(axis.0).min(at(axis.1)), at(axis.0).max(at(axis.1)));
    for l in labels {
        let v: f64 = l.text.parse().expect("checked");
        if !log && v.abs() < 1e-6 * (a1 - a0) {
            assert_eq!(l.text, "0", "{name} axis: zero printed as {:?}", l.text);
        }
    }
    let (p_lo, p_hi) = data
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &p| (a.min(p), b.max(p)));
    assert!(
        p_lo >= axis.0 - 0.5 && p_hi <= axis.1 + 0.5,
        "{name} axis {axis:?} px does not cover the data {p_lo}..{p_hi} px"
    );
    let (d0, d1) = (at(p_lo).min(at(p_hi)), at(p_lo).max(at(p_hi)));
    // The margin rule: 5 % of the data's span each side, on a log axis
    // (spans in decades) at least 0.05 decade; plus two pixels of rounding.
    let span = d1 - d0;
    let margin = if log {
        (0.05 * span).max(0.05)
    } else {
        0.05 * span
    };
    let allowed = margin + 2.0 * per_px;
    assert!(
        d0 - a0 <= allowed && a1 - d1 <= allowed,
        "{name} axis {a0}..{a1} vs data {d0}..{d1} ({}): beyond the margin {margin}",
        if log { "log10" } else { "linear" }
    );
}
