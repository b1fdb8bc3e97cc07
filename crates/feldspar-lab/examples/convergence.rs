//! Loading-rate convergence study on the quick Alashan specimen:
//! `cargo run --release -p feldspar-lab --example convergence -- ucs 0.04 0.02 0.01 0.005 0.02a`
//! Prints one markdown row per platen velocity (m/s): constant rate, or with a trailing `a` the
//! adaptive schedule (4x faster until the first crack, then a ramp down to the rate).
//! `RATEaRAMP` sets the ramp's length in steps (`test.adaptive_ramp_steps`; without it the
//! default ramp, `test.adaptive_ramp_strain`: 4e-4 of strain for UCS, 2e-4 for BTS):
//! `0.01a2000`.
//! `paper` after the test kind uses the paper-resolution specimen (rmin 0.1 mm):
//! `... -- ucs paper 0.08a 0.04a`; `local` packs the specimen with local damping instead of
//! FIRE (`specimen.packing_relaxation = "local_damping"`, the genesis of the tables of
//! docs/loading-rate.md
//! measured before 2026-12-16): `... -- ucs local 0.02a`, `... -- ucs paper local 0.02a`.
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kind = args.first().cloned().unwrap_or("ucs".into());
    let flags = args
        .iter()
        .skip(1)
        .take_while(|a| *a == "paper" || *a == "local")
        .count();
    let flag = |f: &str| args.iter().skip(1).take(flags).any(|a| a == f);
    let paper = flag("paper");
    // RATE, RATEa (adaptive) or RATEaRAMP (adaptive with a slow-down ramp of RAMP steps)
    let runs: Vec<(f64, bool, Option<u64>)> = args
        .iter()
        .skip(1 + flags)
        .map(|s| match s.split_once('a') {
            Some((r, "")) => (r.parse().unwrap(), true, None),
            Some((r, ramp)) => (r.parse().unwrap(), true, Some(ramp.parse().unwrap())),
            None => (s.parse().unwrap(), false, None),
        })
        .collect();
    let mut sets = vec![format!("test.kind={kind}")];
    if paper {
        sets.push("specimen.resolution=paper".into());
    }
    if flag("local") {
        sets.push("specimen.packing_relaxation=\"local_damping\"".into());
    }
    let c = feldspar_config::parse_str("", "convergence", &sets).unwrap();
    let t0 = std::time::Instant::now();
    let spec = feldspar_specimen::build(&feldspar_config::specimen_params(&c)).unwrap();
    eprintln!(
        "specimen: {} particles in {:.1} s",
        spec.engine.particles().len(),
        t0.elapsed().as_secs_f64()
    );
    println!("| test | platen velocity (m/s) | schedule | peak (MPa) | E (GPa) | nu | cracks | steps | wall (s) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (rate, adaptive, ramp) in runs {
        // the run's test keys go through the job file's own mapping (job.rs)
        let mut run_sets = sets.clone();
        run_sets.push(format!("test.loading_rate={rate}"));
        run_sets.push(format!("test.adaptive_rate={adaptive}"));
        if let Some(ramp) = ramp {
            run_sets.push(format!("test.adaptive_ramp_steps={ramp}"));
        }
        let run_config = feldspar_config::parse_str("", "convergence", &run_sets).unwrap();
        let tp = feldspar_config::test_params(&run_config).unwrap();
        let t0 = std::time::Instant::now();
        let mut t = feldspar_lab::LabTest::new(spec.clone(), tp).unwrap();
        let r = t.run(50_000, |_| {}).unwrap();
        println!(
            "| {kind} | {rate} | {} | {:.2} | {} | {} | {} | {} | {:.0} |",
            match (adaptive, ramp) {
                (false, _) => "constant".to_string(),
                (true, None) => "adaptive".to_string(),
                (true, Some(r)) => format!("adaptive, {r}-step ramp"),
            },
            r.peak_stress / 1e6,
            r.youngs_modulus
                .map(|e| format!("{:.2}", e / 1e9))
                .unwrap_or("-".into()),
            r.poisson_ratio
                .map(|e| format!("{:.3}", e))
                .unwrap_or("-".into()),
            r.crack_counts.total(),
            r.steps,
            t0.elapsed().as_secs_f64()
        );
    }
}
