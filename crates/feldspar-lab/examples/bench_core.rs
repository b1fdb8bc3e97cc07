//! Core throughput on a bonded single-mineral specimen, or with `grains` on the main job's
//! grain-based specimen (four minerals, parallel bonds and smooth joints):
//! `cargo run --release -p feldspar-lab --example bench_core -- RMIN_MM STEPS THREADS [grains]`
//! (`0.4 10000 2 grains` is the main job's quick UCS specimen, 3,553 disks). The environment
//! variables `SKIN=f` and `ACTIVE=f` set the Verlet skin and the active skin to f rmin
//! (`ACTIVE=off`: every candidate computed), to compare steps per second on one specimen.
fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let rmin: f64 = a.first().map(|s| s.parse().unwrap()).unwrap_or(0.2);
    let steps: u64 = a.get(1).map(|s| s.parse().unwrap()).unwrap_or(2000);
    let threads: usize = a.get(2).map(|s| s.parse().unwrap()).unwrap_or(2);
    let grains = a.get(3).is_some_and(|s| s == "grains");
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .unwrap();
    let path = format!(
        "/tmp/bench-spec-{rmin}{}.bin",
        if grains { "-grains" } else { "" }
    );
    let s = match feldspar_specimen::Specimen::load(std::path::Path::new(&path)) {
        Ok(s) => s,
        Err(_) => {
            let mut ov = vec![format!("specimen.rmin={}", rmin * 1e-3)];
            if !grains {
                ov.extend([
                    "grains.enabled=false".into(),
                    "minerals.quartz.fraction=1.0".into(),
                    "minerals.alkali_feldspar.fraction=0.0".into(),
                    "minerals.plagioclase.fraction=0.0".into(),
                    "minerals.biotite.fraction=0.0".into(),
                ]);
            }
            let c = feldspar_config::parse_str("", "bench", &ov).unwrap();
            let s = feldspar_specimen::build(&feldspar_config::specimen_params(&c)).unwrap();
            s.save(std::path::Path::new(&path)).unwrap();
            s
        }
    };
    let c = feldspar_config::default_config();
    let mut lt = feldspar_lab::LabTest::new(s, feldspar_config::test_params(&c).unwrap()).unwrap();
    // SKIN=f: Verlet skin f rmin; ACTIVE=f: active skin f rmin, or "off"
    if let Ok(f) = std::env::var("SKIN") {
        let e = &mut lt.specimen.engine;
        e.set_settings(feldspar_core::Settings {
            skin: f.parse::<f64>().unwrap() * rmin * 1e-3,
            ..*e.settings()
        });
        e.invalidate();
    }
    if let Ok(f) = std::env::var("ACTIVE") {
        let e = &mut lt.specimen.engine;
        e.set_settings(feldspar_core::Settings {
            active_skin: f.parse::<f64>().ok().map(|f| f * rmin * 1e-3),
            ..*e.settings()
        });
        e.invalidate();
    }
    lt.advance(200).unwrap();
    let e = &mut lt.specimen.engine;
    let vmax = e
        .particles()
        .v
        .iter()
        .map(|v| (v[0] * v[0] + v[1] * v[1]).sqrt())
        .fold(0.0, f64::max);
    println!(
        "after warmup: rebuilds {} dt {:.3e} skin {:.3e} vmax {vmax:.3e} walls {:?}",
        e.rebuilds(),
        e.dt(),
        e.settings().skin,
        e.walls()
            .iter()
            .map(|w| (w.moved, w.velocity))
            .collect::<Vec<_>>()
    );
    let t = std::time::Instant::now();
    e.cycle(steps).unwrap();
    let secs = t.elapsed().as_secs_f64();
    let n = e.contact_count();
    println!(
        "particles {} contacts {} (bonds {} joints {} linear {} of them asleep {} walls {}) steps {steps} threads {threads} {:.3}s {:.1} steps/s {:.3e} contact-steps/s rebuilds {} hash {:016x}",
        e.particles().len(), n, e.bonds().len(), e.joints().len(), e.linear().len(), e.sleeping_linear(), e.wall_contacts().len(), secs, steps as f64 / secs, n as f64 * steps as f64 / secs, e.rebuilds(), e.state_hash()
    );
}
