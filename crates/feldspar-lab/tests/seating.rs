//! Seating and the start of loading. Against stiff platens the platens' first touch and a jump
//! to the loading speed send stress waves through the specimen whose oscillation, read as a
//! peak and its post-peak drop, once ended a test after a few hundred steps with a "UCS" of a
//! fraction of a megapascal. Seating now servoes the platens to the seating stress at rest, and
//! loading accelerates them from rest; a stress drop with no bond broken is refused.

mod common;

use feldspar_config::{specimen_params, test_params};
use feldspar_lab::{LabError, LabTest, Phase};

/// The small lattice with `platen_emod` platens and bonds too strong to break, loaded to a
/// strain of 1e-4.
fn lattice(platen_emod: &str) -> LabTest {
    let c = common::small_lattice(&[
        format!("test.platen_emod={platen_emod}"),
        "minerals.quartz.pb_ten=1e12".to_string(),
        "minerals.quartz.pb_coh=1e12".to_string(),
        "test.max_strain=1e-4".to_string(),
    ]);
    let spec = feldspar_specimen::build(&specimen_params(&c)).unwrap();
    LabTest::new(spec, test_params(&c).unwrap()).unwrap()
}

/// Steps until loading begins, and the platens' stresses (Pa) then.
fn seat(t: &mut LabTest) -> (u64, [f64; 2]) {
    while t.phase == Phase::Seating {
        t.advance(1).unwrap();
    }
    let w = &t.specimen.engine.walls();
    let stresses = [-w[0].force[1] / t.width, w[1].force[1] / t.width];
    (t.loading_step.unwrap(), stresses)
}

#[test]
fn seating_ends_at_the_seating_stress_at_rest() {
    for emod in ["3 GPa", "600 GPa"] {
        let mut t = lattice(emod);
        let target = t.params.seating_stress;
        assert!(target > 0.0);
        let (step, stresses) = seat(&mut t);
        eprintln!("{emod}: seated at step {step}, platen stresses {stresses:?}");
        for s in stresses {
            // within the tolerance, up to the one step between the check and the force pass
            assert!(
                (s / target - 1.0).abs() < 0.02,
                "{emod}: {s} against {target}"
            );
        }
        assert!(t.specimen.engine.mean_force_ratio() < 2e-3, "{emod}");
        assert!(t.peak == 0.0, "no peak is looked for while seating");
    }
}

#[test]
fn stiff_platens_load_the_lattice_elastically_to_the_strain_limit() {
    let mut soft = lattice("3 GPa");
    let mut stiff = lattice("600 GPa");
    let rs = soft.run(5_000, |_| {}).unwrap();
    let rh = stiff.run(5_000, |_| {}).unwrap();
    eprintln!("3 GPa: {rs:?}\n600 GPa: {rh:?}");
    for r in [&rs, &rh] {
        assert!(r.stop_reason.contains("strain limit"), "{}", r.stop_reason);
        assert_eq!(r.crack_counts.total(), 0);
        // the peak is the end of the elastic loading, not a seating transient
        assert!(r.strain_at_peak > 0.95 * 1e-4, "{r:?}");
    }
    // the strain is the platens' spacing, so soft platens' contacts add their compliance; the
    // stiff platens give the lattice's own modulus, the closed form E = 2 sqrt(3) K_n (K_n +
    // K_s) / (3 K_n + K_s) (docs/reference/closed-forms.md) within the edge effects of a
    // lattice 20 disks across
    let (es, eh) = (rs.youngs_modulus.unwrap(), rh.youngs_modulus.unwrap());
    let q = &common::small_lattice(&[]).minerals["quartz"];
    let (kn, ks) = (q.bond.pb_emod, q.bond.pb_emod / q.bond.pb_kratio);
    let closed = 2.0 * 3f64.sqrt() * kn * (kn + ks) / (3.0 * kn + ks);
    eprintln!("E: 3 GPa platens {es:.4e}, 600 GPa {eh:.4e}, closed form {closed:.4e}");
    assert!(es < 0.8 * eh, "E {es} against {eh}");
    assert!(
        (eh / closed - 1.0).abs() < 0.10,
        "E {eh} against the closed form {closed}"
    );
}

#[test]
fn a_stress_drop_with_no_bond_broken_is_an_error() {
    // without the acceleration the jump to the loading speed against stiff platens rings
    let mut t = lattice("600 GPa");
    t.acceleration_time = 0.0;
    match t.run(5_000, |_| {}) {
        Err(e @ LabError::Transient { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("test.loading_rate") && msg.contains("test.platen_emod"));
        }
        other => panic!("expected a transient error, got {other:?}"),
    }
}
