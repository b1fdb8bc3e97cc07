//! One job: the specimen, then the test, with checkpoints, signals and progress.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use feldspar_config::Config;
use feldspar_config::{specimen_params, test_params};
use feldspar_lab::{LabError, LabTest, Phase};
use feldspar_specimen::specimen::SpecimenError;
use feldspar_specimen::Specimen;

use crate::checkpoint::{self, Checkpoint, CHECKPOINT_FILE};
use crate::error::{io_error, CliError};
use crate::outputs::{self, RunInfo, Summary, SUMMARY_FILE};
use crate::progress::{Progress, ProgressMode};

/// Result files a run writes; a fresh run removes them first so that no file of an older run
/// is left beside the new ones.
pub const RESULT_FILES: [&str; 16] = [
    SUMMARY_FILE,
    CHECKPOINT_FILE,
    "config.toml",
    "specimen.json",
    "curve.csv",
    "cracks.csv",
    "stress_strain.png",
    "cracks_map.png",
    "rose.png",
    "cracks_vs_strain.png",
    "particles_start.vtu",
    "particles_end.vtu",
    "cracks.vtp",
    "minerals.png",
    "grain_sizes.png",
    "grain_sizes.csv",
];

/// SIGINT and SIGTERM as a flag that the job polls between chunks of steps. A second signal
/// while the first is being handled ends the process at once (exit code 130).
#[derive(Clone)]
pub struct Signals(Arc<AtomicBool>);

impl Signals {
    /// Installs the handlers (once per process).
    pub fn install() -> Signals {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            // order matters: the shutdown check runs before the flag is set, so only a second
            // signal terminates
            let _ = signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&flag));
            let _ = signal_hook::flag::register(sig, Arc::clone(&flag));
        }
        // tell the user at once that the signal was seen (the job notices it between chunks)
        let seen = Arc::clone(&flag);
        std::thread::spawn(move || loop {
            if seen.load(Ordering::Relaxed) {
                eprintln!(
                    "\nsignal received: a checkpoint is written as soon as the current step \
                     chunk (or the specimen build) ends; press Ctrl-C again to quit at once \
                     without it"
                );
                break;
            }
            std::thread::sleep(Duration::from_millis(100));
        });
        stop_with_parent(&flag);
        Signals(flag)
    }

    /// Whether a signal has arrived.
    pub fn raised(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Environment variable by which a study asks its child run to stop (as on SIGTERM: checkpoint,
/// exit 130) when the study's process, whose id it holds, exits.
pub const STOP_WITH_PARENT_ENV: &str = "FELDSPAR_STOP_WITH_PARENT";

/// With [`STOP_WITH_PARENT_ENV`] set (on Linux): SIGTERM when the parent dies
/// (`PR_SET_PDEATHSIG`); if the parent is already gone, the flag is raised at once.
fn stop_with_parent(flag: &AtomicBool) {
    let Some(parent) = std::env::var(STOP_WITH_PARENT_ENV)
        .ok()
        .and_then(|v| v.parse::<i32>().ok())
    else {
        return;
    };
    #[cfg(target_os = "linux")]
    {
        let _ = nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM);
        if nix::unistd::getppid().as_raw() != parent {
            flag.store(true, Ordering::Relaxed);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (parent, flag);
}

/// How a job runs.
pub struct JobOptions {
    /// The output folder.
    pub out: PathBuf,
    /// How progress is shown.
    pub mode: ProgressMode,
    /// Test only: checkpoint and stop (exit 130) once the test has taken this many steps.
    pub stop_after_steps: Option<u64>,
}

/// Where a job starts.
pub enum Start {
    /// From a configuration: build (or load) the specimen, then test it.
    Fresh(Box<Config>),
    /// From a checkpoint (its folder is only used for `particles_start.vtu`).
    Resume(Box<Checkpoint>, PathBuf),
}

fn specimen_error(e: SpecimenError) -> CliError {
    use feldspar_specimen::genesis::GenesisError;
    match e {
        SpecimenError::Genesis(GenesisError::Engine(e)) => {
            CliError::Runtime(format!("building the specimen failed: {e}"))
        }
        other => CliError::Input(other.to_string()),
    }
}

/// Removes temporary files that a killed writer left in `out` (`.<name>.tmp-<pid>-<n>`, see
/// `feldspar_report::atomic`); they are never read.
fn remove_stale_temp_files(out: &Path) {
    if let Ok(entries) = std::fs::read_dir(out) {
        for e in entries.flatten() {
            let name = e.file_name();
            let name = name.to_string_lossy();
            if name.starts_with('.') && name.contains(".tmp-") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Creates `out` and removes the result files of any earlier run in it.
pub fn prepare_folder(out: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(out).map_err(|e| io_error(out, e))?;
    remove_stale_temp_files(out);
    for f in RESULT_FILES {
        let p = out.join(f);
        match std::fs::remove_file(&p) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(io_error(&p, e)),
        }
    }
    Ok(())
}

/// The specimen of a configuration: loaded from `specimen.load` (with the configuration's
/// numerical settings applied) or built.
pub fn make_specimen(config: &Config, loaded: Option<Specimen>) -> Result<Specimen, CliError> {
    let params = specimen_params(config);
    match loaded {
        Some(mut s) => {
            s.engine.set_settings(params.settings);
            s.engine.invalidate();
            Ok(s)
        }
        None => feldspar_specimen::build(&params).map_err(specimen_error),
    }
}

/// [`make_specimen`] with the progress lines around it: "loading" or "building", then the
/// particle and grain counts and the seconds it took.
fn make_specimen_reported(
    config: &Config,
    loaded: Option<Specimen>,
    progress: &mut Progress,
) -> Result<Specimen, CliError> {
    progress.specimen_start(if loaded.is_some() {
        "loading"
    } else {
        "building"
    });
    let ts = Instant::now();
    let specimen = make_specimen(config, loaded)?;
    progress.specimen_done(
        specimen.report.particles,
        specimen.report.grains,
        ts.elapsed().as_secs_f64(),
    );
    Ok(specimen)
}

/// Loads `specimen.load` if the configuration names one (before any folder is made, so that a
/// bad file leaves nothing behind).
pub fn load_specimen(config: &Config) -> Result<Option<Specimen>, CliError> {
    match &config.specimen.load {
        None => Ok(None),
        Some(p) => Specimen::load(p)
            .map(Some)
            .map_err(|e| CliError::Input(format!("specimen.load: {e}"))),
    }
}

fn interrupted(out: &Path, step: u64, why: &str) -> CliError {
    CliError::Interrupted(format!(
        "{why}; checkpoint written to {} at step {step}; continue with: feldspar run --resume {}",
        out.join(CHECKPOINT_FILE).display(),
        out.display()
    ))
}

/// Runs a job to its end and writes its files; returns the summary (also in `summary.json`).
///
/// The caller has checked the output folder (see `main.rs`); a fresh job clears it of old
/// result files first.
pub fn run_job(start: Start, opts: &JobOptions, signals: &Signals) -> Result<Summary, CliError> {
    let t0 = Instant::now();
    let out = &opts.out;
    let mut resumed_from: Option<String> = None;
    let (config, mut lab, prior_wall) = match start {
        Start::Fresh(config) => {
            let config = *config;
            let mut progress =
                Progress::new(opts.mode, config.test.kind.label(), config.test.kind.name());
            let loaded = load_specimen(&config)?;
            let Some(tp) = test_params(&config) else {
                return specimen_only(config, loaded, opts, &mut progress, t0);
            };
            prepare_folder(out)?;
            let specimen = make_specimen_reported(&config, loaded, &mut progress)?;
            let lab = LabTest::new(specimen, tp).map_err(|e| match e {
                LabError::Setup(m) => CliError::Input(format!(
                    "{m} (test.kind {:?} needs specimen.shape = {})",
                    config.test.kind.name(),
                    config.test.kind.shapes()
                )),
                other => CliError::Runtime(other.to_string()),
            })?;
            outputs::write_config(out, &config)?;
            outputs::write_specimen_json(&out.join("specimen.json"), &lab.specimen, &config)?;
            outputs::write_grain_sizes(&out.join("grain_sizes.csv"), &lab.specimen)?;
            if config.output.vtk {
                outputs::write_particles(&out.join("particles_start.vtu"), &lab.specimen)?;
            }
            checkpoint::save(out, &config, &lab, t0.elapsed().as_secs_f64())?;
            if signals.raised() {
                return Err(interrupted(
                    out,
                    0,
                    "signal received while building the specimen",
                ));
            }
            (config, lab, 0.0)
        }
        Start::Resume(c, from) => {
            let c = *c;
            std::fs::create_dir_all(out).map_err(|e| io_error(out, e))?;
            remove_stale_temp_files(out);
            if from != *out {
                let src = from.join("particles_start.vtu");
                if src.exists() {
                    let bytes = std::fs::read(&src).map_err(|e| io_error(&src, e))?;
                    feldspar_report::atomic::write_atomic(
                        &out.join("particles_start.vtu"),
                        &bytes,
                    )?;
                }
            }
            resumed_from = Some(c.version.clone());
            (c.config, c.test, c.wall_seconds)
        }
    };
    let wall = |t0: &Instant| prior_wall + t0.elapsed().as_secs_f64();

    let mut progress = Progress::new(opts.mode, config.test.kind.label(), config.test.kind.name());
    if let Some(v) = &resumed_from {
        progress.note(&format!(
            "{}: resuming at step {} from {} (written by feldspar {v})",
            config.test.kind.label(),
            lab.specimen.engine.steps(),
            CHECKPOINT_FILE
        ));
    }
    progress.test_start(&lab.status(), lab.params.max_strain);
    let interval = Duration::from_secs_f64(config.output.checkpoint_interval.clamp(1e-3, 1e9));
    let mut last_checkpoint = Instant::now();
    let mut chunk: u64 = 100;
    let mut last_good_step = lab.specimen.engine.steps();
    while lab.phase != Phase::Done {
        let now = lab.specimen.engine.steps();
        let mut n = chunk;
        if let Some(stop) = opts.stop_after_steps {
            if now >= stop {
                progress.test_end();
                checkpoint::save(out, &config, &lab, wall(&t0))?;
                return Err(interrupted(out, now, "stopped by --stop-after-steps"));
            }
            n = n.min(stop - now);
        }
        let tc = Instant::now();
        let status = match lab.advance(n) {
            Ok(s) => s,
            Err(e) => {
                progress.test_end();
                return Err(CliError::Runtime(format!(
                    "the test stopped at step {}: {e}\n  the last checkpoint (step {last_good_step}) \
                     is kept in {}; runs are deterministic, so resuming would fail the same way: \
                     change the configuration as suggested and start again with --force",
                    lab.specimen.engine.steps(),
                    out.join(CHECKPOINT_FILE).display()
                )));
            }
        };
        // about half a second per chunk (between 50 and 2000 steps): prompt progress and
        // signals; the chunking does not change the results
        let secs = tc.elapsed().as_secs_f64().max(1e-6);
        chunk = ((n as f64 / secs * 0.5) as u64).clamp(50, 2000);
        progress.update(&status);
        // a signal in the last chunk: finishing (writing the results) is quicker than a checkpoint
        if signals.raised() && lab.phase != Phase::Done {
            progress.test_end();
            checkpoint::save(out, &config, &lab, wall(&t0))?;
            return Err(interrupted(
                out,
                lab.specimen.engine.steps(),
                "signal received",
            ));
        }
        if lab.phase != Phase::Done && last_checkpoint.elapsed() >= interval {
            checkpoint::save(out, &config, &lab, wall(&t0))?;
            last_good_step = lab.specimen.engine.steps();
            last_checkpoint = Instant::now();
        }
    }
    progress.test_end();
    let info = RunInfo {
        config: &config,
        wall_seconds: wall(&t0),
        threads: rayon::current_num_threads(),
    };
    outputs::write_test_files(out, &lab, &info)?;
    let summary = outputs::summary(&lab, &info);
    outputs::write_summary(out, &summary)?;
    checkpoint::remove(out)?;
    Ok(summary)
}

/// `test.kind = "none"`: the specimen files and a summary without test results.
fn specimen_only(
    config: Config,
    loaded: Option<Specimen>,
    opts: &JobOptions,
    progress: &mut Progress,
    t0: Instant,
) -> Result<Summary, CliError> {
    let out = &opts.out;
    prepare_folder(out)?;
    let specimen = make_specimen_reported(&config, loaded, progress)?;
    outputs::write_specimen_files(out, &specimen, &config)?;
    let summary = Summary {
        test: "none".into(),
        peak_stress_mpa: None,
        strain_at_peak: None,
        youngs_modulus_gpa: None,
        poisson_ratio: None,
        tensile_strength_mpa: None,
        peak_force_n_per_m: None,
        cracks: feldspar_lab::CrackCounts::of(&[]),
        particles: specimen.engine.particles().len(),
        contacts: specimen.engine.contact_count(),
        steps: 0,
        wall_seconds: t0.elapsed().as_secs_f64(),
        seed: config.seed,
        threads: rayon::current_num_threads(),
        version: env!("CARGO_PKG_VERSION").into(),
        stop_reason: "test.kind = \"none\": specimen only".into(),
        platen_velocity: config.platen_velocity(),
        resolution: config.specimen.resolution.name(),
        rmin_mm: config.specimen.rmin * 1e3,
        shape: format!("{:?}", config.specimen.shape).to_lowercase(),
        schedule: None,
        moduli_gpa: None,
        confining_stress_mpa: None,
        confining_stress_max_error: None,
        crack_initiation_stress_mpa: None,
        crack_damage_stress_mpa: None,
    };
    outputs::write_summary(out, &summary)?;
    Ok(summary)
}
