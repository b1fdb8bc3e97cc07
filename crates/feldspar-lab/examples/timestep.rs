//! The critical time step of a specimen by PFC's estimate and by the largest eigenvalue:
//! `cargo run --release -p feldspar-lab --example timestep -- RMIN_MM` for the grain-based
//! Alashan specimen at that resolution (`0.4` is the main job's quick UCS specimen), or
//! `-- FILE.bin` for a saved specimen
//! (e.g. the bench's `feldspar-out/bench/specimen-55560.bin`). Prints both steps, their ratio
//! and the time the eigenvalue took.
fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if let Some(path) = a.first().filter(|s| s.ends_with(".bin")) {
        let s = feldspar_specimen::Specimen::load(std::path::Path::new(path)).unwrap();
        let c = feldspar_config::default_config();
        report(feldspar_lab::LabTest::new(s, feldspar_config::test_params(&c).unwrap()).unwrap());
        return;
    }
    let rmin: f64 = a.first().map(|s| s.parse().unwrap()).unwrap_or(0.4);
    let ov = vec![format!("specimen.rmin={}", rmin * 1e-3)];
    let c = feldspar_config::parse_str("", "timestep", &ov).unwrap();
    let s = feldspar_specimen::build(&feldspar_config::specimen_params(&c)).unwrap();
    report(feldspar_lab::LabTest::new(s, feldspar_config::test_params(&c).unwrap()).unwrap());
}

fn report(lt: feldspar_lab::LabTest) {
    let e = &lt.specimen.engine;
    let pfc = e.critical_timestep().unwrap();
    let t = std::time::Instant::now();
    let lambda = e.max_frequency_squared();
    let secs = t.elapsed().as_secs_f64();
    let undamped = 2.0 / lambda.sqrt();
    let damped = e.stable_timestep().unwrap();
    println!(
        "particles {} contacts {}: pfc {pfc:.4e} s, 2/omega_max {undamped:.4e} s ({:.3} x pfc), \
         with damping {} {damped:.4e} s ({:.3} x pfc); eigenvalue in {secs:.3} s",
        e.particles().len(),
        e.contact_count(),
        undamped / pfc,
        e.settings().damping,
        damped / pfc
    );
}
