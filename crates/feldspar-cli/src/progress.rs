//! Progress reporting: indicatif bars on a terminal, plain lines in a log, JSON lines for
//! programs, or nothing.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use feldspar_lab::{Phase, Status};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProgressMode {
    /// Bars on stderr (a spinner while the specimen is built, a bar on axial strain during the
    /// test); plain lines every few seconds when stderr is not a terminal.
    Bars,
    /// One JSON object per line on stdout, nothing on stderr but errors.
    Json,
    /// Nothing but the final table and errors.
    Quiet,
}

/// Seconds between plain progress lines when stderr is not a terminal.
const PLAIN_EVERY: Duration = Duration::from_secs(15);

/// Shows the progress of one job (one specimen and one test).
pub struct Progress {
    mode: ProgressMode,
    /// The test's name in messages ("UCS", "BTS").
    label: String,
    /// Lower-case test name in JSON lines ("ucs", "bts", "none").
    test: String,
    bar: Option<ProgressBar>,
    plain: bool,
    last_plain: Instant,
    test_started: Instant,
    max_strain: f64,
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Seating => "seating",
        Phase::Loading => "loading",
        Phase::Done => "done",
    }
}

impl Progress {
    /// A reporter for a job whose test is called `label` (e.g. "UCS").
    pub fn new(mode: ProgressMode, label: &str, test: &str) -> Progress {
        Progress {
            mode,
            label: label.to_string(),
            test: test.to_string(),
            bar: None,
            plain: !std::io::stderr().is_terminal(),
            last_plain: Instant::now(),
            test_started: Instant::now(),
            max_strain: 0.02,
        }
    }

    fn json_line(&self, v: serde_json::Value) {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{v}");
        let _ = out.flush();
    }

    /// A line of information on stderr (bars mode only), printed above any bar.
    pub fn note(&self, msg: &str) {
        if self.mode != ProgressMode::Bars {
            return;
        }
        match &self.bar {
            Some(b) if !self.plain => b.println(msg),
            _ => eprintln!("{msg}"),
        }
    }

    /// The specimen is being built (`what` says how: "building", "loading").
    pub fn specimen_start(&mut self, what: &str) {
        match self.mode {
            ProgressMode::Quiet => {}
            ProgressMode::Json => self.json_line(json!({
                "phase": "specimen", "state": "start", "test": self.test, "step": 0,
                "axial_strain": 0.0, "axial_stress_mpa": 0.0, "cracks": 0,
            })),
            ProgressMode::Bars => {
                if self.plain {
                    eprintln!("{}: {what} the specimen ...", self.label);
                } else {
                    let b = ProgressBar::new_spinner().with_style(
                        ProgressStyle::with_template(
                            "{spinner} {prefix} [{elapsed_precise}] {msg}",
                        )
                        .expect("valid template"),
                    );
                    b.set_prefix(self.label.clone());
                    b.set_message(format!("{what} the specimen"));
                    b.enable_steady_tick(Duration::from_millis(120));
                    self.bar = Some(b);
                }
            }
        }
    }

    /// The specimen is ready.
    pub fn specimen_done(&mut self, particles: usize, grains: usize, seconds: f64) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
        match self.mode {
            ProgressMode::Quiet => {}
            ProgressMode::Json => self.json_line(json!({
                "phase": "specimen", "state": "done", "test": self.test, "step": 0,
                "axial_strain": 0.0, "axial_stress_mpa": 0.0, "cracks": 0,
                "particles": particles, "grains": grains, "seconds": seconds,
            })),
            ProgressMode::Bars => eprintln!(
                "{}: specimen ready: {particles} particles, {grains} grains ({seconds:.1} s)",
                self.label
            ),
        }
    }

    /// The test starts (or resumes) at `status`; it ends at `max_strain` at the latest.
    pub fn test_start(&mut self, status: &Status, max_strain: f64) {
        self.max_strain = max_strain;
        self.test_started = Instant::now();
        self.last_plain = Instant::now();
        if self.mode == ProgressMode::Bars && !self.plain {
            let len = (max_strain * 1e6).round().max(1.0) as u64;
            let b = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr())
                .with_style(
                    ProgressStyle::with_template(
                        "{prefix} [{elapsed_precise}] {bar:28.cyan/blue} strain {msg}",
                    )
                    .expect("valid template")
                    .progress_chars("=> "),
                );
            b.set_prefix(self.label.clone());
            self.bar = Some(b);
        }
        self.update(status);
    }

    /// Progress after a chunk of steps.
    pub fn update(&mut self, s: &Status) {
        let mpa = s.axial_stress / 1e6;
        match self.mode {
            ProgressMode::Quiet => {}
            ProgressMode::Json => self.json_line(json!({
                "phase": phase_name(s.phase), "test": self.test, "step": s.step,
                "axial_strain": s.axial_strain, "axial_stress_mpa": mpa,
                "peak_mpa": s.peak / 1e6, "cracks": s.cracks,
            })),
            ProgressMode::Bars => {
                let msg = format!(
                    "{:.3} % (limit {} %)  stress {mpa:7.2} MPa  peak {:7.2} MPa  cracks {}  \
                     step {}  ({})",
                    100.0 * s.axial_strain,
                    100.0 * self.max_strain,
                    s.peak / 1e6,
                    s.cracks,
                    s.step,
                    phase_name(s.phase)
                );
                if let Some(b) = &self.bar {
                    b.set_position((s.axial_strain.max(0.0) * 1e6).round() as u64);
                    b.set_message(msg);
                } else if self.plain && (self.last_plain.elapsed() >= PLAIN_EVERY || s.step == 0) {
                    self.last_plain = Instant::now();
                    eprintln!("{}: strain {msg}", self.label);
                }
            }
        }
    }

    /// The test loop has ended (finished, interrupted or failed).
    pub fn test_end(&mut self) {
        if let Some(b) = self.bar.take() {
            b.abandon();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(b) = self.bar.take() {
            b.abandon();
        }
    }
}
