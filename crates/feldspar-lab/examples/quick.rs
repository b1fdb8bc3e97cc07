//! `cargo run --release -p feldspar-lab --example quick -- [ucs|bts] [key=value...]`
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kind = args.first().cloned().unwrap_or("ucs".into());
    let mut ov: Vec<String> = args.iter().skip(1).cloned().collect();
    ov.push(format!("test.kind={kind}"));
    let c = feldspar_config::parse_str("", "quick", &ov).unwrap();
    let sp = feldspar_config::specimen_params(&c);
    let t = std::time::Instant::now();
    let s = feldspar_specimen::build(&sp).unwrap();
    println!("specimen {:.1}s {:?}", t.elapsed().as_secs_f64(), s.report);
    let tp = feldspar_config::test_params(&c).unwrap();
    let mut lt = feldspar_lab::LabTest::new(s, tp).unwrap();
    let t = std::time::Instant::now();
    let r = lt
        .run(20000, |s| {
            eprintln!(
                "{:?} step {} strain {:.5} stress {:.2} MPa cracks {}",
                s.phase,
                s.step,
                s.axial_strain,
                s.axial_stress / 1e6,
                s.cracks
            )
        })
        .unwrap();
    println!(
        "test {:.1}s contacts {} neighbour searches {} refreshes {} asleep {} dt {:.4e} {:?}",
        t.elapsed().as_secs_f64(),
        lt.specimen.engine.contact_count(),
        lt.specimen.engine.rebuilds(),
        lt.specimen.engine.linear_refreshes(),
        lt.specimen.engine.sleeping_linear(),
        lt.specimen.engine.dt(),
        r
    );
}
