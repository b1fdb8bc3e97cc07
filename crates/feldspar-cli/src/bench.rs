//! `feldspar bench`: steps per second of the engine on a standard bonded specimen.

use std::path::PathBuf;
use std::time::Instant;

use feldspar_config::{specimen_params, test_params};
use feldspar_lab::LabTest;
use feldspar_specimen::Specimen;
use serde_json::json;

use crate::error::{io_error, CliError};

/// Particles of the 40 x 80 mm specimen at rmin = 0.1 mm (the study's resolution).
pub const PAPER_PARTICLES: u64 = 55_560;

/// What `bench` measures.
pub struct BenchOptions {
    /// Steps timed.
    pub steps: u64,
    /// Steps run before timing.
    pub warmup: u64,
    /// Timed windows of `steps` steps, one after the other (at least 1): the report gives
    /// their median and their best, for machines whose speed drifts from moment to moment.
    pub repeat: u32,
    /// Requested particle count (None: rmin = 0.1 mm, about 55,560 particles).
    pub particles: Option<u64>,
    /// Print one JSON object instead of a table.
    pub json: bool,
    /// Folder of the cached specimens.
    pub cache: PathBuf,
    /// Build the specimen even if a cached one exists.
    pub rebuild: bool,
    /// The grain-based specimen of [`bench_config`] instead of the single-mineral one.
    pub grains: bool,
}

/// The standard bench configuration: a 40 x 80 mm rectangle, rmax/rmin 1.55, no grains, one
/// mineral with the quartz parameters of the Alashan preset, every contact parallel-bonded,
/// UCS platens at 0.01 m/s. With `grains`, the study's grain-based material instead (the
/// Alashan preset: four minerals on 3-5 mm grains, parallel bonds inside the grains and bonded
/// smooth joints on their boundaries), the workload of the paper-resolution UCS example.
pub fn bench_config(rmin: f64, grains: bool) -> feldspar_config::Config {
    let mut overrides: Vec<String> = vec![
        "specimen.shape=\"rectangle\"".to_string(),
        "specimen.width=0.04".into(),
        "specimen.height=0.08".into(),
        format!("specimen.rmin={rmin:e}"),
        "specimen.rmax_ratio=1.55".into(),
    ];
    if !grains {
        overrides.extend([
            "grains.enabled=false".into(),
            "minerals.quartz.fraction=1.0".into(),
            "minerals.alkali_feldspar.fraction=0.0".into(),
            "minerals.plagioclase.fraction=0.0".into(),
            "minerals.biotite.fraction=0.0".into(),
        ]);
    }
    overrides.extend([
        "test.kind=\"ucs\"".into(),
        "test.loading_rate=0.01".into(),
        "test.adaptive_rate=false".into(),
    ]);
    feldspar_config::parse_str("material = \"alashan-granite\"\n", "<bench>", &overrides)
        .expect("the bench configuration is valid")
}

/// Runs the benchmark and prints its report.
pub fn run(o: &BenchOptions) -> Result<(), CliError> {
    let n_req = o.particles.unwrap_or(PAPER_PARTICLES);
    let rmin = match o.particles {
        None => 1e-4,
        Some(n) => 1e-4 * (PAPER_PARTICLES as f64 / n as f64).sqrt(),
    };
    let config = bench_config(rmin, o.grains);
    let params = specimen_params(&config);
    let kind = if o.grains { "-grains" } else { "" };
    let cache = o.cache.join(format!("specimen-{n_req}{kind}.bin"));
    let setup = Instant::now();
    let mut cached = false;
    let specimen = match (!o.rebuild && cache.exists()).then(|| Specimen::load(&cache)) {
        Some(Ok(s)) if s.params == params => {
            cached = true;
            eprintln!(
                "bench: reusing the cached specimen {} (delete it or pass --rebuild to build anew)",
                cache.display()
            );
            s
        }
        _ => {
            eprintln!(
                "bench: building a {} specimen of about {n_req} particles (rmin {:.4} mm); it is cached in {}",
                if o.grains { "grain-based" } else { "bonded single-mineral" },
                rmin * 1e3,
                cache.display()
            );
            let s =
                feldspar_specimen::build(&params).map_err(|e| CliError::Runtime(e.to_string()))?;
            std::fs::create_dir_all(&o.cache).map_err(|e| io_error(&o.cache, e))?;
            s.save(&cache)
                .map_err(|e| CliError::Runtime(e.to_string()))?;
            s
        }
    };
    let tp = test_params(&config).expect("a UCS test");
    let mut lab = LabTest::new(specimen, tp).map_err(|e| CliError::Runtime(e.to_string()))?;
    let setup_seconds = setup.elapsed().as_secs_f64();
    let e = &mut lab.specimen.engine;
    let step = |e: &mut feldspar_core::Engine| -> Result<(), CliError> {
        e.step_deferred()
            .map_err(|err| CliError::Runtime(err.to_string()))?;
        let _ = e.take_events();
        Ok(())
    };
    let (warmup, steps) = (o.warmup, o.steps);
    // each window: (seconds, contact-steps computed); the sleeping open candidates
    // (`Engine::sleeping_linear`) are listed but not computed, so they do not count
    let windows = feldspar_core::reduce::on_pool(|| -> Result<Vec<(f64, f64)>, CliError> {
        for _ in 0..warmup {
            step(e)?;
        }
        let mut windows = Vec::new();
        for _ in 0..o.repeat.max(1) {
            let mut computed = 0u64;
            let t = Instant::now();
            for _ in 0..steps {
                step(e)?;
                computed += (e.contact_count() - e.sleeping_linear()) as u64;
            }
            windows.push((t.elapsed().as_secs_f64(), computed as f64));
        }
        Ok(windows)
    })?;
    // the median window by contact-steps per second (the mean of the two middle ones for an
    // even count) and the best
    let window_cps: Vec<f64> = windows.iter().map(|&(s, c)| c / s.max(1e-12)).collect();
    let mut sorted = window_cps.clone();
    sorted.sort_by(f64::total_cmp);
    let m = sorted.len() / 2;
    let cps = if sorted.len() % 2 == 1 {
        sorted[m]
    } else {
        0.5 * (sorted[m - 1] + sorted[m])
    };
    let best_cps = sorted[sorted.len() - 1];
    let mut secs: Vec<f64> = windows.iter().map(|w| w.0).collect();
    secs.sort_by(f64::total_cmp);
    let seconds = if secs.len() % 2 == 1 {
        secs[m]
    } else {
        0.5 * (secs[m - 1] + secs[m])
    };
    let computed_contacts =
        windows.iter().map(|w| w.1).sum::<f64>() / (windows.len() as u64 * steps).max(1) as f64;
    let particles = e.particles().len();
    let contacts = e.contact_count();
    let bonds = e.bonds().len();
    let threads = rayon::current_num_threads();
    let steps_per_second = o.steps as f64 / seconds.max(1e-12);
    let hash = e.state_hash();
    let mem = e.memory_use();
    // every step reads the whole engine state at least once (and writes most of it), so
    // state bytes x steps per second is a floor on the memory traffic: set it beside the
    // machine's STREAM bandwidth to see how close the step is to being memory-bound
    let state_gb_per_s = mem.total as f64 * steps_per_second / 1e9;
    if o.json {
        let v = json!({
            "particles": particles,
            "contacts": contacts,
            "computed_contacts": computed_contacts,
            "bonds": bonds,
            "intact_bonds": e.intact_bonds(),
            "grains": o.grains,
            "joints": e.joints().len(),
            "steps": o.steps,
            "warmup_steps": o.warmup,
            "seconds": seconds,
            "steps_per_second": steps_per_second,
            "contact_steps_per_second": cps,
            "repeat": windows.len(),
            "best_contact_steps_per_second": best_cps,
            "window_contact_steps_per_second": window_cps,
            "threads": threads,
            "vector_isa": feldspar_core::vector_isa(),
            "state_hash": hash,
            "setup_seconds": setup_seconds,
            "specimen_cached": cached,
            "rmin_mm": rmin * 1e3,
            "engine_bytes": mem.total,
            "bytes_per_particle": mem.bytes_per_particle,
            "bytes_per_bond": mem.bytes_per_bond,
            "bytes_per_linear_contact": mem.bytes_per_linear,
            "state_gb_per_second": state_gb_per_s,
            "version": env!("CARGO_PKG_VERSION"),
        });
        println!("{v}");
    } else {
        println!("feldspar bench {}", env!("CARGO_PKG_VERSION"));
        println!("  particles                 {particles}");
        println!(
            "  contacts                  {contacts} ({bonds} parallel bonds, {} smooth joints; {computed_contacts:.0} computed per step, the others open candidates asleep)",
            e.joints().len()
        );
        println!("  threads                   {threads}");
        println!(
            "  vector instructions       {} (the lane kernels' version for this processor)",
            feldspar_core::vector_isa()
        );
        println!(
            "  setup                     {setup_seconds:.2} s ({})",
            if cached {
                "cached specimen"
            } else {
                "specimen built"
            }
        );
        println!(
            "  steps                     {} after {} warm-up steps",
            o.steps, o.warmup
        );
        if windows.len() > 1 {
            let list: Vec<String> = window_cps.iter().map(|c| format!("{c:.3e}")).collect();
            println!(
                "  windows                   {} of {} steps: {} contact-steps/s (best {:.3e})",
                windows.len(),
                o.steps,
                list.join(", "),
                best_cps
            );
        }
        let of = if windows.len() > 1 {
            " (median window)"
        } else {
            ""
        };
        println!("  time                      {seconds:.3} s{of}");
        println!("  steps per second          {steps_per_second:.1}{of}");
        println!("  contact-steps per second  {cps:.3e}{of}");
        println!(
            "  engine state              {:.1} MB ({} B per particle, {} B per bond, {} B per linear contact)",
            mem.total as f64 / 1e6,
            mem.bytes_per_particle,
            mem.bytes_per_bond,
            mem.bytes_per_linear
        );
        println!(
            "  state streamed            {state_gb_per_s:.2} GB/s (engine state x steps per second)"
        );
        println!("  state hash                {hash:#018x}");
    }
    Ok(())
}
