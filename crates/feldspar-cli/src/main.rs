//! `feldspar`: grain-based DEM tests of crystalline rock from the command line.
//!
//! With no arguments it runs the main job (the Alashan granite UCS and Brazilian tests at quick
//! resolution, see [`demo`]); the subcommands run one job from a TOML file (`run`), build a
//! specimen (`specimen`), print the built-in example jobs (`example`), time the engine
//! (`bench`) and run studies of many runs (`study`). Exit codes: 0 done, 1 runtime failure, 2 bad input (job file, flags, refused
//! output folder), 130 interrupted after writing a checkpoint.

#![forbid(unsafe_code)]

mod bench;
mod calibrate;
mod checkpoint;
mod demo;
mod error;
mod job;
mod outputs;
mod progress;
mod study;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand, ValueEnum};

use crate::checkpoint::CHECKPOINT_FILE;
use crate::error::CliError;
use crate::job::{JobOptions, Signals, Start};
use crate::outputs::SUMMARY_FILE;
use crate::progress::{Progress, ProgressMode};

const ABOUT: &str = "Grain-based DEM simulator for crystalline rock (2D bonded disks, PFC2D's GBM)";

const LONG_ABOUT: &str = "\
Feldspar: a 2D grain-based discrete-element simulator for crystalline rock, doing what Itasca
PFC2D's grain-based model does in the Alashan granite study (Zhou et al. 2017): bonded disks
with linear parallel bonds inside grains and bonded smooth joints on the grain boundaries,
tested in uniaxial compression (UCS) and in the Brazilian test (BTS).

With no command, `feldspar` runs the main job: the Alashan granite at quick resolution
(rmin 0.4 mm, about 3,500 disks), a UCS test and then a Brazilian test of a 40 mm disk,
results in ./feldspar-out/ucs/ and ./feldspar-out/bts/ (replacing earlier ones), and a table
of UCS, BTS, E, Poisson's ratio, UCS/BTS and the four crack types beside the study's model
values and the laboratory ranges. It takes about half a minute on a 2-core machine.";

const AFTER_HELP: &str = "\
Examples:
  feldspar                                   the main job (UCS and BTS of Alashan granite)
  feldspar example alashan-ucs > ucs.toml    a commented job file to start from
  feldspar keys                              every job-file key: type, unit, range, default
  feldspar run ucs.toml --set specimen.resolution=paper --threads 2
  feldspar run --resume feldspar-out/ucs     continue an interrupted run
  feldspar specimen ucs.toml                 build and look at a specimen only
  feldspar bench --particles 5000 --json     time the engine
  feldspar study example:alashan-grain-size-quick --out gs   a study: cases x tests x seeds
  feldspar calibrate example:alashan-calibrate --out cal     micro-parameters to laboratory values

Exit codes: 0 done, 1 runtime failure (e.g. numerical instability), 2 bad input (job file,
flags, refused output folder), 130 interrupted (a checkpoint was written; see `run --resume`).";

#[derive(Parser, Debug)]
#[command(
    name = "feldspar",
    version,
    about = ABOUT,
    long_about = LONG_ABOUT,
    after_help = AFTER_HELP,
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Options of the main job (when no command is given).
    #[command(flatten)]
    demo: DemoArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The main job: Alashan granite UCS and Brazilian tests at quick resolution, with a table
    /// beside the study (what `feldspar` with no arguments runs).
    #[command(long_about = DEMO_ABOUT, after_help = DEMO_AFTER)]
    Demo(DemoArgs),
    /// Run one job from a TOML job file: build (or load) the specimen, then test it.
    #[command(long_about = RUN_ABOUT, after_help = RUN_AFTER)]
    Run(RunArgs),
    /// Build a specimen only and write its report, mineral map and grain sizes.
    #[command(long_about = SPECIMEN_ABOUT, after_help = SPECIMEN_AFTER)]
    Specimen(SpecimenArgs),
    /// List the built-in example job files, or print one.
    #[command(long_about = EXAMPLE_ABOUT, after_help = EXAMPLE_AFTER)]
    Example(ExampleArgs),
    /// Print the reference of every job-file key (Markdown): type, unit, allowed values,
    /// default, description.
    #[command(long_about = KEYS_ABOUT, after_help = KEYS_AFTER)]
    Keys,
    /// Time the engine on a standard bonded specimen.
    #[command(long_about = BENCH_ABOUT, after_help = BENCH_AFTER)]
    Bench(BenchArgs),
    /// Run a study: cases x tests x seeds of base jobs, resumable, with tables and a report.
    #[command(long_about = study::STUDY_ABOUT, after_help = study::STUDY_AFTER)]
    Study(study::StudyArgs),
    /// Calibrate micro-parameters to laboratory values: targets, bounds, stages, automatically.
    #[command(long_about = calibrate::CALIBRATE_ABOUT, after_help = calibrate::CALIBRATE_AFTER)]
    Calibrate(calibrate::CalibrateArgs),
}

const DEMO_ABOUT: &str = "\
The main job, also what `feldspar` with no arguments runs: the Alashan granite with the
study's micro-parameters (feldspar's defaults: quick resolution, rmin 0.4 mm, 4 mm grains,
seed 1), a UCS test of a 40 x 80 mm specimen and a Brazilian test of a 40 mm disk (the same
configuration with test.kind = \"bts\"). Earlier results in the output folder are replaced.
Prints a table of UCS, BTS, E, Poisson's ratio, UCS/BTS, the four crack types, particles,
steps and wall time beside the study's model values (UCS 164.6 MPa, BTS 12.2 MPa, E 49.7 GPa,
UCS/BTS 13.7) and the laboratory ranges (UCS 113.1-159.3 MPa, BTS 7.8-11.0 MPa, E 49.5 GPa,
Poisson's ratio 0.24).

Files: OUT/ucs/ and OUT/bts/, each with the files of `feldspar run` (see `feldspar run --help`).";

const DEMO_AFTER: &str = "\
Examples:
  feldspar
  feldspar demo --threads 2 --out /tmp/alashan
  feldspar --quiet";

const RUN_ABOUT: &str = "\
Runs one job from a TOML job file (see `feldspar example`): builds the specimen (or loads the
one named by specimen.load), then runs the test (test.kind: \"ucs\", \"bts\", \"biaxial\", \"tension\", or \"none\"
for the specimen only). A bad job file prints one line `error: ...` and exits with code 2 before
anything is written. Results are identical for any --threads.

Files written in the output folder (default ./feldspar-out/<job file stem>):
  summary.json          the results: test, peak_stress_mpa, strain_at_peak, youngs_modulus_gpa
                        and poisson_ratio (UCS; moduli_gpa: E by each test.modulus_method),
                        tensile_strength_mpa (BTS, tension), confining_stress_mpa and
                        confining_stress_max_error (biaxial), crack_initiation_stress_mpa
                        and crack_damage_stress_mpa (UCS, biaxial), cracks by type,
                        particles, contacts, steps, wall_seconds, seed, threads, version,
                        stop_reason, platen_velocity, resolution, and with the adaptive
                        schedule: where it slowed down (slowdown_step, slowdown_stress_mpa),
                        reached the loading rate (loading_rate_step, ..._stress_mpa), and the
                        stress and the platen speed over the rate where E and nu were read
                        (moduli_read_stress_mpa, moduli_read_speed; 1 = at the rate). Written
                        last: a folder with summary.json holds a finished run.
  config.toml           the configuration as run, every value spelled out
  specimen.json         the specimen report (particles, porosity, grains, minerals, contacts)
  grain_sizes.csv       one row per grain: grain, mineral, equivalent_diameter_mm
  curve.csv             time, step, axial_strain, lateral_strain, axial_stress_mpa, cracks and
                        the energy terms (boundary_work, strain_energy, kinetic_energy,
                        friction, damping, bond_break; J per m of thickness), then
                        local_axial_strain (the axial strain in the measurement circles that
                        give the lateral strain, see test.lateral_strain; nu is their ratio),
                        confining_stress_mpa (sigma_3 on the side walls of a biaxial test)
  cracks.csv            one row per microcrack: step, time, axial_strain, axial_stress_mpa, x,
                        y, size (m), inclination_deg, mode, location, mineral_1, mineral_2
  stress_strain.png     axial stress against axial (and, for UCS and biaxial tests, lateral
                        and volumetric) strain, with the CI and CD stresses marked
  cracks_map.png        mineral map with the cracks, coloured by the four types
  rose.png              rose diagrams of crack inclination, one per type (10 degree bins)
  cracks_vs_strain.png  cumulative cracks of each type against axial strain
  particles_start.vtu, particles_end.vtu
                        ParaView particles: mineral, grain, velocity, particle stresses (MPa)
  cracks.vtp            ParaView cracks as segments: type, mode, location, step, size
  checkpoint.bin        while running: the saved state, every --checkpoint-interval seconds,
                        after the specimen is built, and on Ctrl-C/SIGTERM (exit code 130);
                        removed when the run finishes

An output folder that already holds summary.json (a finished run) or checkpoint.bin (an
unfinished one) is refused unless --force is given (or use another --out; continue an
unfinished run with --resume). A run that fails (e.g. numerical instability) prints the
error and what to change, exits with code 1 and keeps the last checkpoint.";

const RUN_AFTER: &str = "\
Examples:
  feldspar example alashan-ucs > ucs.toml && feldspar run ucs.toml
  feldspar run ucs.toml --set specimen.resolution=paper --set test.stop_fraction=0.7 --out paper
  feldspar run bts.toml --seed 3 --threads 2 --progress json
  feldspar run ucs.toml --set test.stop_fraction=0.95   # UCS, E, nu only: stop at 95 % post-peak
  feldspar run --resume feldspar-out/ucs";

const SPECIMEN_ABOUT: &str = "\
Builds the specimen of a job file (or loads specimen.load) and writes it with its report;
no test is run. `feldspar run OUT/config.toml --set specimen.load=OUT/specimen.bin` then tests
the saved specimen.

Files written in the output folder (default ./feldspar-out/<job file stem>-specimen):
  specimen.json    particles, porosity, coordination_number, grains, mean_grain_diameter_mm,
                   mineral_fractions (target and achieved per mineral), contacts
                   (parallel_bond, smooth_joint, linear), radius range, packing details
                   (steps, pressure, floaters, relaxation: fire or local_damping),
                   joint_normals (joints whose crossed-edge normal differs from the site
                   direction, histograms of the angle between the two and of
                   |n_joint . n_contact| under each, boundary contacts within one mineral)
  minerals.png     mineral map with the grain boundaries
  grain_sizes.png  cumulative distribution of the grains' equivalent diameters (mm), in all
                   and per mineral
  particles.vtu    ParaView particles: mineral, grain, radius
  specimen.bin     the specimen, exactly (for specimen.load)
  config.toml      the configuration as built";

const SPECIMEN_AFTER: &str = "\
Examples:
  feldspar example alashan-ucs > ucs.toml && feldspar specimen ucs.toml
  feldspar specimen ucs.toml --set grains.preset=A --out grains-a
  feldspar run grains-a/config.toml --set specimen.load=grains-a/specimen.bin
  feldspar specimen ucs.toml --set specimen.packing_relaxation=local_damping   # PFC's packing";

const EXAMPLE_ABOUT: &str = "\
Without NAME, lists the built-in example job files with a line on each; with NAME, prints
that job file (commented TOML) to stdout. Nothing is written to disk.";

const EXAMPLE_AFTER: &str = "\
Examples:
  feldspar example
  feldspar example alashan-bts > bts.toml";

const KEYS_ABOUT: &str = "\
Prints the reference of every job-file key as Markdown, table by table: the dotted key (as
--set takes it; minerals.NAME.KEY for each mineral; specimen.radius_bins[N].KEY names the
keys of each radius bin, which --set gives as one array, specimen.radius_bins=[{...}, ...]),
its type and unit (the units a quantity string may carry), the allowed values
(choices, ranges), the default (with what changes it, e.g. test.kind = \"bts\") and a line on
what it does. It is generated from the code: the keys, types and choices from the job-file
schema, the defaults from the resolved default job, the ranges from the validator. The same
text is docs/job-keys.md; a test fails while the two differ. Nothing is written to disk.";

const KEYS_AFTER: &str = "\
Examples:
  feldspar keys | less
  feldspar keys > docs/job-keys.md      regenerate the documentation page
  feldspar keys | grep pb_ten";

const BENCH_ABOUT: &str = "\
Builds a standard bonded specimen (a 40 mm x 80 mm rectangle, rmin 0.1 mm, rmax/rmin 1.55, no
grains, one mineral with the quartz parameters of the Alashan preset, every contact
parallel-bonded: about 55,560 particles), sets up a UCS test (platens at 0.01 m/s), runs
--warmup steps and then times --steps steps. Reports particles, contacts, bonds, steps,
seconds, contact-steps per second (the contacts the force pass computed: open candidates that
sleep, `numerics.active_skin`, do not count), threads, the vector instructions the step runs with
(avx512, avx2 or plain, chosen for the processor; the results are the same with each), the
engine's state hash at the end (the same for any --threads), the setup time, the engine's
memory (bytes per particle, bond and linear contact) and the state streamed per second: the
engine state's bytes times steps per second.
Every step reads the whole state at least once, so that figure is a floor on the step's memory
traffic; compare it with the machine's STREAM bandwidth to see how memory-bound the step is.
With --grains the specimen is the study's grain-based material instead (the Alashan preset:
four minerals on 3-5 mm grains, parallel bonds inside the grains, bonded smooth joints on their
boundaries; about 56,700 disks at rmin 0.1 mm), the workload of the paper-resolution UCS test.

Files: the specimen is cached as ./feldspar-out/bench/specimen-<N>.bin (N: the requested
particle count; specimen-<N>-grains.bin with --grains) and reused when present, as the
paper-size specimen takes minutes to build.";

const BENCH_AFTER: &str = "\
Examples:
  feldspar bench
  feldspar bench --particles 5000 --steps 500 --json
  feldspar bench --threads 1 --json; feldspar bench --threads 2 --json   (same state_hash)
  feldspar bench --repeat 5 --steps 1000   (median and best of 5 windows, for a drifting machine)
  feldspar bench --grains --repeat 3       (the grain-based specimen of the paper UCS example)";

/// Progress output formats.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum ProgressFormat {
    /// Bars on stderr (plain lines when stderr is not a terminal).
    Bar,
    /// JSON lines on stdout: {"phase", "step", "axial_strain", "axial_stress_mpa", "cracks", ...}.
    Json,
}

fn positive_seconds(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err(format!("{s:?} is not a positive number of seconds")),
    }
}

/// Options shared by the commands that run jobs.
#[derive(Args, Debug, Clone)]
struct ProgressArgs {
    /// Worker threads (default: all cores); results are identical for any number.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
    /// Print only the final table and errors.
    #[arg(long, short, conflicts_with = "progress")]
    quiet: bool,
    /// Progress format: bars on stderr, or JSON lines on stdout.
    #[arg(long, value_enum, value_name = "FORMAT")]
    progress: Option<ProgressFormat>,
}

impl ProgressArgs {
    fn mode(&self) -> ProgressMode {
        if self.quiet {
            ProgressMode::Quiet
        } else if self.progress == Some(ProgressFormat::Json) {
            ProgressMode::Json
        } else {
            ProgressMode::Bars
        }
    }
}

#[derive(Args, Debug, Clone)]
struct DemoArgs {
    /// Output folder; the tests go to OUT/ucs and OUT/bts.
    #[arg(long, value_name = "DIR", default_value = "feldspar-out")]
    out: PathBuf,
    #[command(flatten)]
    progress: ProgressArgs,
}

#[derive(Args, Debug)]
struct RunArgs {
    /// The job file (TOML; see `feldspar example`). Not given with --resume.
    #[arg(
        value_name = "CONFIG.toml",
        required_unless_present = "resume",
        conflicts_with = "resume"
    )]
    config: Option<PathBuf>,
    /// Output folder [default: ./feldspar-out/STEM, STEM the job file's name without its
    /// extension; with --resume: DIR].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Override a key of the job file, e.g. --set specimen.resolution=paper (repeatable; the
    /// value is TOML, or a string: --set test.loading_rate="5 mm/s"; test.strain_rate replaces
    /// the file's test.loading_rate, test.adaptive_ramp_steps its test.adaptive_ramp_strain, and
    /// the other way round).
    #[arg(long = "set", value_name = "KEY=VALUE", conflicts_with = "resume")]
    set: Vec<String>,
    /// The seed of every random draw (the same as --set seed=N).
    #[arg(long, value_name = "N", conflicts_with = "resume")]
    seed: Option<u64>,
    /// Overwrite a folder that holds a finished (summary.json) or unfinished (checkpoint.bin) run.
    #[arg(long)]
    force: bool,
    /// Seconds between checkpoints [default: output.checkpoint_interval of the job, 300].
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds)]
    checkpoint_interval: Option<f64>,
    /// Continue the run saved in DIR/checkpoint.bin (the checkpoint holds the configuration).
    #[arg(long, value_name = "DIR")]
    resume: Option<PathBuf>,
    /// Testing aid: write a checkpoint and stop (exit code 130) once the test has taken N steps.
    #[arg(long, value_name = "N", hide = true)]
    stop_after_steps: Option<u64>,
    #[command(flatten)]
    progress: ProgressArgs,
}

#[derive(Args, Debug)]
struct SpecimenArgs {
    /// The job file (TOML; see `feldspar example`).
    #[arg(value_name = "CONFIG.toml")]
    config: PathBuf,
    /// Output folder [default: ./feldspar-out/STEM-specimen, STEM the job file's name without
    /// its extension].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Override a key of the job file (repeatable), e.g. --set grains.preset=A.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// The seed of every random draw (the same as --set seed=N).
    #[arg(long, value_name = "N")]
    seed: Option<u64>,
    #[command(flatten)]
    progress: ProgressArgs,
}

#[derive(Args, Debug)]
struct ExampleArgs {
    /// The example to print (without it: list them).
    #[arg(value_name = "NAME")]
    name: Option<String>,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Worker threads (default: all cores); the state hash is the same for any number.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    threads: Option<u16>,
    /// Steps to time.
    #[arg(long, value_name = "N", default_value_t = 2000)]
    steps: u64,
    /// Steps before timing starts.
    #[arg(long, value_name = "N", default_value_t = 200)]
    warmup: u64,
    /// Time N windows of --steps steps one after the other and report their median (seconds,
    /// steps and contact-steps per second) and their best: on a machine whose speed drifts,
    /// compare medians or bests of several windows, not single runs. The state hash is then
    /// that after warm-up + N x --steps steps.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    repeat: u32,
    /// Print one JSON object (particles, contacts, computed_contacts, bonds, grains, joints,
    /// steps, seconds, contact_steps_per_second, repeat, best_contact_steps_per_second,
    /// window_contact_steps_per_second, threads, vector_isa, state_hash, setup_seconds,
    /// engine_bytes, bytes_per_particle, bytes_per_bond, bytes_per_linear_contact,
    /// state_gb_per_second) instead of a table.
    #[arg(long)]
    json: bool,
    /// About this many particles (rmin scaled; default: rmin 0.1 mm, about 55,560).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(50..=5_000_000))]
    particles: Option<u64>,
    /// Build the specimen even if a cached one exists.
    #[arg(long)]
    rebuild: bool,
    /// The study's grain-based specimen (four minerals, parallel bonds in the grains, bonded
    /// smooth joints on their boundaries) instead of the single-mineral bonded one.
    #[arg(long)]
    grains: bool,
}

fn set_threads(threads: Option<u16>) -> Result<(), CliError> {
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(usize::from(n))
            .build_global()
            .map_err(|e| CliError::Runtime(format!("cannot start {n} threads: {e}")))?;
    }
    Ok(())
}

fn overrides(set: &[String], seed: Option<u64>) -> Vec<String> {
    let mut v = set.to_vec();
    if let Some(s) = seed {
        v.push(format!("seed={s}"));
    }
    v
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "job".to_string())
}

/// Refuses an output folder holding a finished or an unfinished run, unless `force`.
fn check_out_folder(out: &Path, force: bool) -> Result<(), CliError> {
    if force {
        return Ok(());
    }
    if out.join(SUMMARY_FILE).exists() {
        return Err(CliError::Input(format!(
            "{} already holds a finished run ({SUMMARY_FILE}); use --force to overwrite it or \
             --out to choose another folder",
            out.display()
        )));
    }
    if out.join(CHECKPOINT_FILE).exists() {
        return Err(CliError::Input(format!(
            "{} holds an unfinished run ({CHECKPOINT_FILE}); continue it with `feldspar run \
             --resume {}`, or use --force to start over or --out to choose another folder",
            out.display(),
            out.display()
        )));
    }
    Ok(())
}

fn cmd_run(a: RunArgs, signals: &Signals) -> Result<(), CliError> {
    let mode = a.progress.mode();
    let (start, out) = if let Some(dir) = &a.resume {
        let mut c = checkpoint::load(dir)?;
        if let Some(s) = a.checkpoint_interval {
            c.config.output.checkpoint_interval = s;
        }
        let out = a.out.clone().unwrap_or_else(|| dir.clone());
        if out != *dir {
            check_out_folder(&out, a.force)?;
        }
        (Start::Resume(Box::new(c), dir.clone()), out)
    } else {
        let path = a
            .config
            .as_ref()
            .expect("clap requires CONFIG without --resume");
        let mut ov = overrides(&a.set, a.seed);
        if let Some(s) = a.checkpoint_interval {
            ov.push(format!("output.checkpoint_interval={s:?}"));
        }
        let config = feldspar_config::load(path, &ov)?;
        let out = a
            .out
            .clone()
            .unwrap_or_else(|| Path::new("feldspar-out").join(stem(path)));
        check_out_folder(&out, a.force)?;
        (Start::Fresh(Box::new(config)), out)
    };
    set_threads(a.progress.threads)?;
    let opts = JobOptions {
        out: out.clone(),
        mode,
        stop_after_steps: a.stop_after_steps,
    };
    let s = job::run_job(start, &opts, signals)?;
    match mode {
        ProgressMode::Json => {
            let v = serde_json::json!({
                "phase": "finished", "out": out.display().to_string(), "summary": s,
            });
            println!("{v}");
        }
        _ => print!("{}", run_table(&s, &out)),
    }
    Ok(())
}

/// The short table printed after `feldspar run`.
fn run_table(s: &outputs::Summary, out: &Path) -> String {
    let f = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |x| format!("{x:.p$}"));
    let mut t = format!(
        "\n{} test, {} resolution (rmin {} mm), seed {}\n",
        s.test.to_uppercase(),
        s.resolution,
        s.rmin_mm,
        s.seed
    );
    // the lines a kind has: its strength, then what its summary holds
    if let Some(kind) = feldspar_lab::TestKind::ALL
        .into_iter()
        .find(|k| k.name() == s.test)
    {
        t += &format!(
            "  {:<18}{} MPa at {} % strain\n",
            kind.strength_label(),
            f(s.peak_stress_mpa, 2),
            f(s.strain_at_peak.map(|e| 100.0 * e), 3)
        );
        if let Some(s3) = s.confining_stress_mpa {
            t += &format!(
                "  sigma_3           {s3:.3} MPa held (largest error {:.2} %)\n",
                100.0 * s.confining_stress_max_error.unwrap_or(0.0)
            );
        }
        if kind.has_modulus() {
            t += &format!("  Young's modulus   {} GPa\n", f(s.youngs_modulus_gpa, 2));
        }
        if kind.has_lateral_strain() {
            t += &format!("  Poisson's ratio   {}\n", f(s.poisson_ratio, 3));
        }
        for (name, v) in [
            ("CI", s.crack_initiation_stress_mpa),
            ("CD", s.crack_damage_stress_mpa),
        ] {
            if let (Some(v), Some(p)) = (v, s.peak_stress_mpa) {
                t += &format!(
                    "  {name}                {v:.2} MPa ({:.2} of the peak)\n",
                    v / p
                );
            }
        }
    }
    let c = s.cracks;
    t += &format!(
        "  cracks            {} (intragrain tensile {}, intragrain shear {}, intergrain tensile {}, intergrain shear {})\n",
        c.total, c.intragrain_tensile, c.intragrain_shear, c.intergrain_tensile, c.intergrain_shear
    );
    t += &format!(
        "  particles         {}\n  steps             {}\n  wall time         {:.1} s\n",
        s.particles, s.steps, s.wall_seconds
    );
    if !s.stop_reason.is_empty() {
        t += &format!("  stopped           {}\n", s.stop_reason);
    }
    if let Some(sc) = s.schedule {
        t += &format!(
            "  schedule          4x the rate until the first crack ({:.1} MPa, step {}), {}\n",
            sc.slowdown_stress_mpa,
            sc.slowdown_step,
            match (sc.loading_rate_step, sc.loading_rate_stress_mpa) {
                (Some(step), Some(mpa)) =>
                    format!("the loading rate from {mpa:.1} MPa (step {step})"),
                _ => "still slowing down at the end".to_string(),
            }
        );
        if let (Some(mpa), Some(f)) = (sc.moduli_read_stress_mpa, sc.moduli_read_speed) {
            if f > 1.0 {
                t += &format!(
                    "  note              E and nu were read at {mpa:.1} MPa at {f:.2}x the loading \
                     rate, before the platens had slowed to it,\n                    so they \
                     carry its rate effect (nu reads low); a shorter test.adaptive_ramp_strain \
                     reads them at the rate\n"
                );
            }
        }
    }
    t += &format!("Results in {}\n", out.display());
    t
}

fn cmd_specimen(a: SpecimenArgs) -> Result<(), CliError> {
    let config = feldspar_config::load(&a.config, &overrides(&a.set, a.seed))?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| Path::new("feldspar-out").join(format!("{}-specimen", stem(&a.config))));
    set_threads(a.progress.threads)?;
    let mode = a.progress.mode();
    let loaded = job::load_specimen(&config)?;
    std::fs::create_dir_all(&out).map_err(|e| error::io_error(&out, e))?;
    let mut progress = Progress::new(mode, "specimen", "none");
    progress.specimen_start(if loaded.is_some() {
        "loading"
    } else {
        "building"
    });
    let t = Instant::now();
    let specimen = job::make_specimen(&config, loaded)?;
    let secs = t.elapsed().as_secs_f64();
    progress.specimen_done(specimen.report.particles, specimen.report.grains, secs);
    outputs::write_specimen_files(&out, &specimen, &config)?;
    let r = &specimen.report;
    match mode {
        ProgressMode::Json => {
            let v = serde_json::json!({
                "phase": "finished", "out": out.display().to_string(), "specimen": r, "seconds": secs,
            });
            println!("{v}");
        }
        _ => {
            println!(
                "\nspecimen of {} (seed {})",
                a.config.display(),
                config.seed
            );
            println!("  particles              {}", r.particles);
            println!("  porosity               {:.4}", r.porosity);
            println!("  coordination number    {:.3}", r.coordination_number);
            println!(
                "  grains                 {} (mean equivalent diameter {:.2} mm)",
                r.grains, r.mean_grain_diameter_mm
            );
            println!(
                "  contacts               {} parallel bonds, {} smooth joints, {} linear",
                r.contacts.parallel_bond, r.contacts.smooth_joint, r.contacts.linear
            );
            let jn = &r.joint_normals;
            if r.grains > 0 {
                println!(
                    "  joint normals          {} of {} along a crossed grain edge other than \
                     the grains' site direction; {} boundary contacts join grains of one mineral",
                    jn.changed, jn.joints, jn.same_mineral_boundaries
                );
            }
            for m in &r.mineral_fractions {
                println!(
                    "  {:<22} target {:5.1} %, achieved {:5.1} %",
                    m.mineral,
                    100.0 * m.target,
                    100.0 * m.achieved
                );
            }
            println!("  built in               {secs:.1} s");
            println!("Files in {}; test this specimen with", out.display());
            println!(
                "  feldspar run {} --set specimen.load={}",
                out.join("config.toml").display(),
                out.join("specimen.bin").display()
            );
        }
    }
    Ok(())
}

fn cmd_example(a: ExampleArgs) -> Result<(), CliError> {
    use std::io::Write;
    let ex = feldspar_config::examples();
    // a closed pipe (`feldspar example | head`) is not an error
    let mut out = std::io::stdout().lock();
    match a.name {
        None => {
            let _ = writeln!(
                out,
                "Built-in example job files (print one with `feldspar example NAME > job.toml`):\n"
            );
            for (name, desc, _) in ex {
                let _ = writeln!(out, "  {name:<20} {desc}");
            }
            Ok(())
        }
        Some(n) => match ex.iter().find(|(name, _, _)| *name == n) {
            Some((_, _, text)) => {
                let _ = out.write_all(text.as_bytes());
                Ok(())
            }
            None => Err(CliError::Input(format!(
                "no example named {n:?}; the examples are {}",
                ex.iter().map(|(n, _, _)| *n).collect::<Vec<_>>().join(", ")
            ))),
        },
    }
}

fn cmd_keys() -> Result<(), CliError> {
    use std::io::Write;
    // a closed pipe (`feldspar keys | head`) is not an error
    let _ = std::io::stdout()
        .lock()
        .write_all(feldspar_config::key_reference().as_bytes());
    Ok(())
}

fn cmd_bench(a: BenchArgs) -> Result<(), CliError> {
    set_threads(a.threads)?;
    bench::run(&bench::BenchOptions {
        steps: a.steps,
        warmup: a.warmup,
        repeat: a.repeat,
        particles: a.particles,
        json: a.json,
        cache: Path::new("feldspar-out").join("bench"),
        rebuild: a.rebuild,
        grains: a.grains,
    })
}

fn cmd_demo(a: DemoArgs, signals: &Signals) -> Result<(), CliError> {
    set_threads(a.progress.threads)?;
    demo::run(&a.out, a.progress.mode(), signals)
}

/// The environment variable that turns on the libraries' diagnostic events (`tracing`): an
/// env-filter directive such as `debug`, `feldspar_specimen=trace` or `info,feldspar_lab=debug`.
const LOG_ENV: &str = "FELDSPAR_LOG";

/// Installs a `tracing` subscriber that prints the events [`LOG_ENV`] selects to stderr; without
/// the variable none is installed and every event costs one check of a static flag.
fn init_logging() {
    let Some(spec) = std::env::var_os(LOG_ENV) else {
        return;
    };
    let spec = spec.to_string_lossy();
    let filter = tracing_subscriber::EnvFilter::try_new(spec.as_ref()).unwrap_or_else(|e| {
        eprintln!("{LOG_ENV}={spec}: {e}; logging warnings only");
        tracing_subscriber::EnvFilter::new("warn")
    });
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .init();
}

fn main() -> ExitCode {
    init_logging();
    let cli = Cli::parse();
    // only the commands that checkpoint catch SIGINT/SIGTERM; the others stop at once
    let result = match cli.command {
        None => cmd_demo(cli.demo, &Signals::install()),
        Some(Command::Demo(a)) => cmd_demo(a, &Signals::install()),
        Some(Command::Run(a)) => cmd_run(a, &Signals::install()),
        Some(Command::Specimen(a)) => cmd_specimen(a),
        Some(Command::Example(a)) => cmd_example(a),
        Some(Command::Keys) => cmd_keys(),
        Some(Command::Bench(a)) => cmd_bench(a),
        Some(Command::Study(a)) => study::run(a, &Signals::install()),
        Some(Command::Calibrate(a)) => calibrate::run(a, &Signals::install()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(e.exit_code())
        }
    }
}
