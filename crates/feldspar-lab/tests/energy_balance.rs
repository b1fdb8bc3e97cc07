//! Energy balance over a whole UCS test on a small grain-based specimen: the work done by the
//! platens equals strain + kinetic + friction + damping + bond-failure energy within 1 %.

use feldspar_lab::{LabTest, TestKind};

#[test]
fn ucs_energy_balance_closes_within_one_percent() {
    let c = feldspar_config::parse_str(
        "",
        "energy",
        &[
            "specimen.width=0.008".into(),
            "specimen.height=0.016".into(),
            "specimen.rmin=0.0002".into(),
            "grains.min_diameter=0.002".into(),
            "grains.max_diameter=0.003".into(),
            "test.loading_rate=\"0.05 m/s\"".into(),
        ],
    )
    .unwrap();
    let s = feldspar_specimen::build(&feldspar_config::specimen_params(&c)).unwrap();
    let mut tp = feldspar_config::test_params(&c).unwrap();
    tp.record_every = 100;
    assert_eq!(tp.kind, TestKind::Ucs);
    let mut t = LabTest::new(s, tp).unwrap();
    let r = t.run(5000, |_| {}).unwrap();
    assert!(
        r.crack_counts.total() > 20,
        "the test must break bonds: {r:?}"
    );
    let e = t.specimen.engine.energy();
    let err = e.balance_error();
    eprintln!("{e:?} error {err:.2e} cracks {}", r.crack_counts.total());
    assert!(e.boundary_work > 0.0);
    assert!(err < 0.01, "energy balance error {err}: {e:?}");
    // the curve carries the same terms
    let last = t.curve.last().unwrap();
    assert!(last.boundary_work > 0.0 && last.strain_energy > 0.0 && last.damping > 0.0);
}
