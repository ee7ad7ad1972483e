//! How a command reads its IMU log: resolved once from the arguments (the
//! log's description) and, for a run of a plan, the plan and unit (rate
//! limit, sensor bounds); then passed to everything that opens the log. It
//! keeps the report of the last opening for the messages after the run.

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

use sinscal::calibration::CalibrationError;
use sinscal::imu::UnitSpec;
use sinscal::io::stream::Place;
use sinscal::io::{
    is_stream, open_log_with, ImuSample, LogError, LogFormat, LogOptions, LogReport, LogSamples,
    LogSpec, LogSummary, LogWriter, Outputs,
};
use sinscal::nav::NavError;
use sinscal::plan::Plan;
use sinscal::session::{self, LogSetup, Timeline};

use crate::args::LogArgs;
use crate::exit::Explained;

/// The IMU log of a run and how it is read.
pub struct ImuLog {
    path: PathBuf,
    /// The description file, when one is used (an input no output may
    /// replace).
    spec_file: Option<PathBuf>,
    opts: LogOptions,
    /// A run of a plan: its log setup (the first opening warns below its
    /// rate).
    setup: Option<LogSetup>,
    last: RefCell<Option<LogReport>>,
}

impl ImuLog {
    /// The log at `imu` with its description (from --log-spec, the file
    /// beside the log, --format); notes on stderr when the description
    /// beside the log is used.
    pub fn resolve(imu: &Path, args: &LogArgs) -> Result<ImuLog> {
        let spec = LogSpec::resolve(imu, args.log_spec.as_deref(), args.format)?;
        if let Some(s) = &spec {
            if args.log_spec.is_none() && s.source != "the command line" {
                eprintln!(
                    "note: {}: read with the log description {}",
                    imu.display(),
                    s.source
                );
            }
        }
        Ok(ImuLog {
            path: imu.to_path_buf(),
            spec_file: args.log_spec.clone().or_else(|| LogSpec::beside(imu)),
            opts: LogOptions {
                spec,
                ..LogOptions::default()
            },
            setup: None,
            last: RefCell::new(None),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The log description file of the run, as an input no output may
    /// replace.
    pub fn spec_input(&self) -> Option<(PathBuf, &'static str)> {
        self.spec_file.clone().map(|p| (p, "log description"))
    }

    /// Reads the log as a run of `plan` reads it ([`LogSetup`]): the
    /// plan's sample-rate limit (refused below it, a warning in the grey
    /// zone) and the sensor range its turns imply for `unit`.
    pub fn for_plan(
        mut self,
        plan: &Plan,
        unit: Option<&UnitSpec>,
        reject_outliers: bool,
    ) -> Result<ImuLog> {
        let mut setup = LogSetup::for_plan(plan, unit)?;
        if let Some(w) = &setup.plan_warning {
            eprintln!("warning: {w}");
        }
        setup.options.spec = self.opts.spec.take();
        setup.options.reject_outliers = reject_outliers;
        self.opts = setup.options.clone();
        self.setup = Some(setup);
        Ok(self)
    }

    /// The log was recorded for `plan`: its sample rate must match the
    /// time stamps, and is the rate of a PSINS log that states none.
    pub fn recorded_for(&mut self, plan: &Plan) {
        self.opts.fallback_dt = Some(1.0 / plan.sample_rate_hz);
        self.opts.fallback_source = Some(session::plan_rate_source(plan));
    }

    /// Opens the log with the run's options; the first opening of a run
    /// of a plan warns about a sample rate in the grey zone.
    pub fn open(&self) -> Result<LogSamples, LogError> {
        let (samples, report) = open_log_with(&self.path, &self.opts)?;
        let first = self.last.borrow().is_none();
        if let (true, Some(setup)) = (first, &self.setup) {
            if let Some(w) = setup.rate_warning(&report.get()) {
                eprintln!("warning: {w}");
            }
        }
        *self.last.borrow_mut() = Some(report);
        Ok(samples)
    }

    /// Opens the log with its description, the plan's rate when it was
    /// [`Self::recorded_for`] one, and a nominal interval only (no plan's
    /// bounds), stated by `stated_by` (for messages: the time
    /// stamps must match it), with the report of the reading, which
    /// [`Self::print_summary`] then prints.
    pub fn open_plain(
        &self,
        nominal_dt: Option<f64>,
        stated_by: &str,
    ) -> Result<(LogSamples, LogReport), LogError> {
        let opts = LogOptions {
            nominal_dt,
            nominal_source: nominal_dt.map(|_| stated_by.to_string()),
            spec: self.opts.spec.clone(),
            fallback_dt: self.opts.fallback_dt,
            fallback_source: self.opts.fallback_source.clone(),
            ..LogOptions::default()
        };
        let (samples, report) = open_log_with(&self.path, &opts)?;
        *self.last.borrow_mut() = Some(report.clone());
        Ok((samples, report))
    }

    /// Streams the log through `map` into `out` (`out_format`, or the CSV
    /// layout of `out_spec`), the log read once (a pipe or `-` works),
    /// with `rate` (Hz, `--sample-rate-hz`) as its nominal rate when
    /// given; returns the number of samples and the log's format.
    pub fn transcode(
        &self,
        out: &Path,
        out_format: LogFormat,
        out_spec: Option<&LogSpec>,
        rate: Option<f64>,
        inputs: &[(&Path, &'static str)],
        mut map: impl FnMut(&ImuSample) -> ImuSample,
    ) -> Result<(u64, LogFormat)> {
        let mut outputs = Outputs::new(inputs);
        let target = outputs.check(out)?;
        let (samples, report) = self.open_plain(rate.map(|r| 1.0 / r), "--sample-rate-hz")?;
        let (with_dt, from) = {
            let r = report.get();
            (r.has_dt, r.format)
        };
        let mapped_dt = out_spec
            .and_then(|s| s.columns.as_ref())
            .is_some_and(|m| m.dt.is_some());
        if with_dt && out_format == LogFormat::Csv && !mapped_dt {
            eprintln!(
                "warning: {} stores each sample's dt; the CSV output has no dt column, so readers derive dt from the time stamps",
                self.path.display()
            );
        }
        let mut writer = match out_spec {
            Some(spec) => LogWriter::create_mapped(&target, spec)?,
            None => LogWriter::create(&target, out_format, with_dt)?,
        };
        let mut n = 0u64;
        for s in samples {
            let s = s?;
            writer.write(&map(&s))?;
            n += 1;
        }
        if n == 0 {
            bail!("{}: the log has no samples", self.path.display());
        }
        outputs.stage(writer.finish()?);
        outputs.commit()?;
        Ok((n, from))
    }

    /// Whether the log can be read only once (a pipe or standard input).
    pub fn is_stream(&self) -> bool {
        is_stream(&self.path)
    }

    /// A log that can be read only once may not be asked for `passes` > 1.
    pub fn check_passes(&self, passes: usize, why: &str) -> Result<()> {
        Ok(session::check_passes(&self.path, passes, why)?)
    }

    /// The plan with absolute times: as written when it carries them, else
    /// found from the log (rest and turn intervals, checked against the
    /// plan).
    pub fn timed(&self, plan: Plan) -> Result<Plan> {
        if plan.has_times() {
            return Ok(plan);
        }
        match session::timed_plan(&plan, &self.path, || self.open())? {
            Timeline::Given(p) => Ok(p),
            Timeline::Found(seg) => {
                eprintln!(
                    "{} has no operation times: found them in the log\n{seg}",
                    plan.name
                );
                Ok(seg.plan)
            }
        }
    }

    fn last_summary(&self) -> Option<LogSummary> {
        self.last.borrow().as_ref().map(|r| r.get())
    }

    /// Prints what reading the log found (gaps, dropped duplicates,
    /// replaced outliers) to stderr.
    pub fn print_summary(&self) {
        let Some(r) = self.last_summary() else { return };
        let what = place_word(r.place);
        let say = |level: &str, count: u64, at: Vec<u64>, what_happened: &str, why: &str| {
            if count > 0 {
                let at = capped(at.into_iter(), count);
                eprintln!(
                    "{level}: {}: {count} {what_happened}, at {what} {at}{why}",
                    r.path
                );
            }
        };
        say(
            "note",
            r.gap_count,
            r.gaps.iter().map(|g| g.line).collect(),
            "gap(s) in the time stamps",
            " (allowed between operations; inside one it is an error)",
        );
        say(
            "warning",
            r.duplicate_count,
            r.duplicates.iter().map(|d| d.line).collect(),
            "row(s) identical to the previous one dropped",
            "",
        );
        say(
            "warning",
            r.outlier_count,
            r.outliers.iter().map(|o| o.line).collect(),
            "sample(s) beyond the sensor range replaced by the previous sample's rates",
            "",
        );
    }

    /// `e` with the log's own words on a navigation gap below it (its line
    /// and the samples missing), when it is one.
    pub fn explain(&self, e: anyhow::Error) -> anyhow::Error {
        match self.gap_detail(&e) {
            Some(detail) => Explained { error: e, detail }.into(),
            None => e,
        }
    }

    fn gap_detail(&self, e: &anyhow::Error) -> Option<String> {
        let to = e.chain().find_map(|c| {
            let nav = c.downcast_ref::<NavError>().or_else(|| {
                match c.downcast_ref::<CalibrationError>() {
                    Some(CalibrationError::Nav(n)) => Some(n),
                    _ => None,
                }
            });
            match nav {
                Some(NavError::Gap { to, .. }) => Some(*to),
                _ => None,
            }
        })?;
        let r = self.last_summary()?;
        let g = r.gap_ending_at(to)?;
        Some(format!(
            "{}: the time jumps from {} s to {} s at {} {}: {} sample(s) missing",
            r.path,
            g.after_t,
            g.before_t + r.nominal_dt,
            place_word(r.place),
            g.line,
            g.missing
        ))
    }
}

fn place_word(p: Place) -> &'static str {
    match p {
        Place::Line => "line",
        Place::Record => "record",
    }
}

/// Lines of a capped list, for messages.
fn capped(list: impl Iterator<Item = u64>, total: u64) -> String {
    let shown: Vec<String> = list.take(10).map(|l| l.to_string()).collect();
    let more = total.saturating_sub(shown.len() as u64);
    if more > 0 {
        format!("{} and {more} more", shown.join(", "))
    } else {
        shown.join(", ")
    }
}
