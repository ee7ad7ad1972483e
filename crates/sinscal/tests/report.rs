//! The calibration report: self-contained HTML, Markdown with SVG files
//! beside it, atomic writing, and a real browser rendering it.
//!
//! The browser check runs headless Chromium (`chromium` or
//! `chromium-browser` on PATH). Without it that one test is skipped with a
//! notice on stderr, so the suite passes on a machine without a browser;
//! `SINSCAL_REQUIRE_CHROMIUM=1` makes a missing Chromium a failure (CI sets
//! it and installs Chromium: `.ci/run`). Set `SINSCAL_REPORT_OUT=<dir>` to
//! keep the rendered report and the screenshot there for a look.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sinscal::imu::{Group, Param, UnitSpec};
use sinscal::report::{
    render_html, render_markdown, write_report, AccuracySweep, OperationResidual, ParamRow,
    ReportData, SigmaHistory, SVG_DIR,
};

const N_OPS: usize = 14;
/// 7 σ panels + 14 residual panels + 7 accuracy panels.
const N_PLOTS: usize = 7 + N_OPS + 7;

fn synthetic() -> ReportData {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let unit = UnitSpec::preset("nav").unwrap();
    // Final σ/prior per parameter spanning the range a calibration gives.
    let final_ratio: Vec<f64> = (0..27)
        .map(|i| 10f64.powf(-3.0 + 3.0 * i as f64 / 26.0))
        .collect();
    let rows = Param::BASE
        .iter()
        .map(|p| {
            let prior = unit.prior_sigma[p.index()];
            let sigma = prior * final_ratio[p.index()];
            let truth = prior * rng.gen_range(-2.0..2.0);
            ParamRow {
                name: p.name().to_string(),
                unit_dimension: p.group().dimension(),
                truth: Some(truth),
                estimate: truth + sigma * rng.gen_range(-2.0..2.0),
                sigma,
                prior_sigma: prior,
                original: (p.index() % 2 == 0).then_some(truth * 1.05),
            }
        })
        .collect();
    let n = 3000;
    let t: Vec<f64> = (0..n).map(|i| 6000.0 * i as f64 / (n - 1) as f64).collect();
    let sigma = Param::BASE
        .iter()
        .map(|p| {
            let prior = unit.prior_sigma[p.index()];
            let r = final_ratio[p.index()];
            let tc = 300.0 + 100.0 * p.index() as f64;
            t.iter()
                .map(|t| prior * (r + (1.0 - r) * (-t / tc).exp()))
                .collect()
        })
        .collect();
    let residuals = (1..=N_OPS)
        .map(|op| {
            let m = 1300; // 130 s at 10 Hz
            let t_nav: Vec<f64> = (0..m).map(|i| i as f64 * 0.1).collect();
            let noise = |rng: &mut ChaCha8Rng| 1e-4 * rng.gen_range(-1.0..1.0);
            let res_e: Vec<f64> = t_nav
                .iter()
                .map(|t| 5e-5 * (t / 20.0).sin() + noise(&mut rng))
                .collect();
            let res_n: Vec<f64> = t_nav
                .iter()
                .map(|t| -4e-5 * (t / 15.0).cos() + noise(&mut rng))
                .collect();
            residual(op, t_nav, res_e, res_n)
        })
        .collect();
    let tau: Vec<f64> = vec![30.0, 60.0, 120.0, 300.0, 600.0, 1200.0, 3600.0];
    let ratio = (0..27)
        .map(|i| {
            tau.iter()
                .map(|t| (final_ratio[i] * (120.0 / *t).sqrt()).min(1.0))
                .collect()
        })
        .collect();
    ReportData {
        title: "Calibration of unit <nav> & co".into(),
        tool_version: "sinscal 0.1.0".into(),
        plan_name: "default (14 operations)".into(),
        plan_operations: (1..=N_OPS)
            .map(|k| format!("E=+x N=+y U=+z, tilt N-45, turn U 180° at 30°/s, align 300 s, nav 120 s (op {k})"))
            .collect(),
        unit_name: "nav".into(),
        rows,
        history: Some(SigmaHistory { t, sigma }),
        residuals,
        weakest: vec![
            (0.98, "+0.577·s_ax +0.577·s_ay +0.577·s_az".into()),
            (0.41, "+0.707·rho_zx -0.707·rho_zy".into()),
        ],
        accuracy: Some(AccuracySweep { tau, ratio }),
        allan: None,
        notes: vec![
            "<script>alert('x')</script> must stay text".into(),
            "mean accelerometer scale factor: fixed by the gravity measurement".into(),
        ],
    }
}

/// Residual set with a measured velocity that grows (what a SINS outputs).
fn residual(op: usize, t: Vec<f64>, res_e: Vec<f64>, res_n: Vec<f64>) -> OperationResidual {
    OperationResidual {
        op,
        name: format!("turn {op}"),
        v_e: t.iter().map(|t| 1e-4 * t).collect(),
        v_n: t.iter().map(|t| -2e-4 * t).collect(),
        t_nav: t,
        res_e,
        res_n,
    }
}

fn plot_ids() -> Vec<String> {
    // The group's one slug, as in unit files and compare charts.
    let slug = |g: Group| g.key();
    let mut ids: Vec<String> = Group::BASE
        .iter()
        .map(|g| format!("plot-sigma-{}", slug(*g)))
        .collect();
    ids.extend((1..=N_OPS).map(|k| format!("plot-residual-op{k:02}")));
    ids.extend(
        Group::BASE
            .iter()
            .map(|g| format!("plot-accuracy-{}", slug(*g))),
    );
    ids
}

#[test]
fn html_is_self_contained_and_complete() {
    let data = synthetic();
    let html = render_html(&data);
    for bad in [
        "src=\"http",
        "href=\"http",
        "<script",
        "url(http",
        "@import",
        "<link",
        "<img",
    ] {
        assert!(
            !html.contains(bad),
            "report contains an external reference or script: {bad}"
        );
    }
    assert!(
        html.contains("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt;"),
        "notes not escaped"
    );
    assert!(
        html.contains("Calibration of unit &lt;nav&gt; &amp; co"),
        "title not escaped"
    );
    for p in Param::BASE {
        assert!(
            html.contains(&format!(">{}<", p.name())),
            "parameter {} missing",
            p.name()
        );
    }
    for hd in [
        "parameter",
        "unit",
        "prior σ [unit]",
        "estimate [unit]",
        "σ [unit]",
        "truth [unit]",
        "error/σ [1]",
        "original [unit]",
    ] {
        assert!(
            html.contains(&format!("<th>{hd}</th>")),
            "column header {hd} missing"
        );
    }
    for g in Group::BASE {
        let unit = g.dimension().engineering_unit().0;
        assert!(
            html.contains(&format!("<td class=\"unit\">{unit}</td>")),
            "unit {unit} missing"
        );
    }
    assert_eq!(html.matches("<figure class=\"plot\"").count(), N_PLOTS);
    assert_eq!(html.matches("<svg").count(), N_PLOTS);
    for id in plot_ids() {
        assert!(html.contains(&format!("id=\"{id}\"")), "plot {id} missing");
    }
    // 27 σ curves, 28 residual curves and 27 accuracy curves of ≤ 600
    // points each stay well under 2 MB.
    assert!(html.len() < 2_000_000, "report is {} bytes", html.len());

    // Without history, residuals and sweep the report still renders, plot-free.
    let bare = ReportData {
        history: None,
        residuals: vec![],
        accuracy: None,
        ..data
    };
    let html = render_html(&bare);
    assert_eq!(html.matches("<figure class=\"plot\"").count(), 0);
    assert!(html.contains("id=\"table-params\""));
}

#[test]
fn markdown_references_every_svg() {
    let data = synthetic();
    let (md, svgs) = render_markdown(&data, "figs");
    assert_eq!(svgs.len(), N_PLOTS);
    for (name, svg) in &svgs {
        assert!(
            md.contains(&format!("](figs/{name})")),
            "{name} not referenced"
        );
        assert!(svg.starts_with("<?xml") && svg.trim_end().ends_with("</svg>"));
    }
    for p in Param::BASE {
        assert!(md.contains(&format!("`{}`", p.name())));
    }
    assert!(md.contains("\\<script\\>"), "markdown notes not escaped");
    // Every table row has the header's column count.
    let params: Vec<&str> = md.lines().filter(|l| l.starts_with("| `")).collect();
    assert_eq!(params.len(), 27);
    assert!(params.iter().all(|l| l.matches(" |").count() == 9));
}

fn list_names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn write_report_writes_all_files_and_no_temporaries() {
    let data = synthetic();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("nested/report");
    // Twice: the second run replaces the files of the first.
    for _ in 0..2 {
        let (html, md) = write_report(&data, &out).unwrap();
        assert_eq!(html, out.join("report.html"));
        assert_eq!(md, out.join("report.md"));
    }
    assert_eq!(list_names(&out), vec!["plots", "report.html", "report.md"]);
    let svgs = list_names(&out.join(SVG_DIR));
    assert_eq!(svgs.len(), N_PLOTS, "{svgs:?}");
    assert!(
        svgs.iter()
            .all(|n| n.starts_with("plot-") && n.ends_with(".svg")),
        "{svgs:?}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("report.html")).unwrap(),
        render_html(&data)
    );
}

/// Set to `1`, a missing Chromium fails the browser check instead of
/// skipping it.
const REQUIRE_CHROMIUM: &str = "SINSCAL_REQUIRE_CHROMIUM";

/// Chromium on PATH.
fn find_chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
        .find(|p| p.is_file())
}

/// Runs the browser with a deadline; returns (success, stdout, stderr).
fn run_with_timeout(cmd: &mut Command, timeout: Duration) -> (bool, String, String) {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot start chromium");
    let mut so = child.stdout.take().unwrap();
    let mut se = child.stderr.take().unwrap();
    let out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = so.read_to_string(&mut s);
        s
    });
    let err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = se.read_to_string(&mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break Some(st);
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let (out, err) = (out.join().unwrap(), err.join().unwrap());
    match status {
        Some(st) => (st.success(), out, err),
        None => (false, out, format!("timed out after {timeout:?}\n{err}")),
    }
}

fn chromium(browser: &Path, profile: &Path) -> Command {
    let mut c = Command::new(browser);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    c
}

#[test]
fn headless_chromium_renders_the_report() {
    let Some(browser) = find_chromium() else {
        if std::env::var(REQUIRE_CHROMIUM).as_deref() == Ok("1") {
            panic!(
                "{REQUIRE_CHROMIUM}=1 but chromium was not found on PATH \
                 (neither `chromium` nor `chromium-browser`): install it \
                 (`apt-get install -y chromium`)"
            );
        }
        // Straight to stderr, not eprintln!: the test harness would capture
        // the notice of a passing test and nobody would see the skip.
        let _ = writeln!(
            std::io::stderr(),
            "headless_chromium_renders_the_report: SKIPPED, chromium was not found on PATH; \
             install it (`apt-get install -y chromium`) to run this check, and set \
             {REQUIRE_CHROMIUM}=1 to make a missing chromium a failure"
        );
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let dir = match std::env::var_os("SINSCAL_REPORT_OUT") {
        Some(d) => PathBuf::from(d),
        None => tmp.path().join("out"),
    };
    let (html, _) = write_report(&synthetic(), &dir).unwrap();
    let html = html.canonicalize().unwrap();
    let url = format!("file://{}", html.display());
    let timeout = Duration::from_secs(90);

    let (ok, dom, err) = run_with_timeout(
        chromium(&browser, &tmp.path().join("profile-dom"))
            .arg("--dump-dom")
            .arg(&url),
        timeout,
    );
    assert!(ok, "chromium --dump-dom failed: {err}");
    for id in plot_ids() {
        assert!(
            dom.contains(&format!("id=\"{id}\"")),
            "rendered DOM lacks plot {id}"
        );
    }
    assert_eq!(
        dom.matches("<svg").count(),
        N_PLOTS,
        "rendered DOM lost svg elements"
    );
    for table in ["table-plan", "table-params", "table-weakest"] {
        assert!(
            dom.contains(&format!("id=\"{table}\"")),
            "rendered DOM lacks {table}"
        );
    }
    for p in Param::BASE {
        assert!(
            dom.contains(&format!(">{}<", p.name())),
            "rendered DOM lacks {}",
            p.name()
        );
    }

    let shot = dir.join("shot.png");
    let (ok, _, err) = run_with_timeout(
        chromium(&browser, &tmp.path().join("profile-shot"))
            .arg(format!("--screenshot={}", shot.display()))
            .arg("--window-size=1280,2000")
            .arg(&url),
        timeout,
    );
    assert!(ok, "chromium --screenshot failed: {err}");
    let png = std::fs::read(&shot).expect("no screenshot written");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "screenshot is not a PNG");
    let width = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(png[20..24].try_into().unwrap());
    assert_eq!((width, height), (1280, 2000));
    // A blank 1280×2000 page compresses to a few kB; tables, text and
    // plots take far more.
    assert!(
        png.len() > 50_000,
        "screenshot only {} bytes: page looks empty",
        png.len()
    );
}
