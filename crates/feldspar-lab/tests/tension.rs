//! Direct tension of the verification lattice (`common::small_lattice`): its bonds act in
//! tension as in compression, so the grips must measure the closed-form lattice modulus
//! (docs/reference/closed-forms.md: E = 2 sqrt(3) K_n (K_n + K_s) / (t (3 K_n + K_s)), 85.6 GPa
//! with K_n = 60 GPa, K_s = 24 GPa) from the reaction force over the width and the grips'
//! separation over the free length; unlike the UCS test, no wall contact adds its compliance.
//! The free sides' edge columns have fewer bonds, which makes a lattice W disks wide softer
//! by about k / W: 5.6 % at 20 disks across, 2.5 % at 40, so the test extrapolates the two
//! widths to an infinite one, E_inf = 2 E(2W) - E(W).

mod common;

use feldspar_config::{specimen_params, test_params};
use feldspar_lab::{LabTest, Phase, TestKind};

fn tension(extra: &[&str]) -> LabTest {
    let mut sets = vec!["test.kind=tension".to_string()];
    sets.extend(extra.iter().map(|s| s.to_string()));
    let c = common::small_lattice(&sets);
    let spec = feldspar_specimen::build(&specimen_params(&c)).unwrap();
    LabTest::new(spec, test_params(&c).unwrap()).unwrap()
}

#[test]
fn lattice_in_tension_has_the_closed_form_modulus() {
    let (kn, ks) = (60e9, 24e9);
    let want = 2.0 * 3f64.sqrt() * kn * (kn + ks) / (3.0 * kn + ks);
    let mut wide = tension(&["test.grip_length=2 mm", "specimen.width=16 mm"]);
    let e_wide = wide.run(10_000, |_| {}).unwrap().youngs_modulus.unwrap();
    let mut t = tension(&["test.grip_length=2 mm"]);
    assert_eq!(
        t.phase,
        Phase::Loading,
        "no seating: the grips hold the specimen"
    );
    let (bottom, top) = (t.grips.0.len(), t.grips.1.len());
    assert!(
        bottom > 20 && top > 20,
        "grips of {bottom} and {top} particles"
    );
    let r = t.run(10_000, |_| {}).unwrap();
    assert_eq!(r.kind, TestKind::Tension);
    let e = r.youngs_modulus.unwrap();
    let e_inf = 2.0 * e_wide - e;
    eprintln!("E {e:.4e} (20 disks across), {e_wide:.4e} (40), extrapolated {e_inf:.4e}, closed form {want:.4e}");
    assert!(
        (e_inf - want).abs() < 0.015 * want,
        "E {e_inf} against {want}"
    );
    assert!(
        e < e_wide && e_wide < want,
        "the edge effect softens the narrower lattice more"
    );
    assert!((e - want).abs() < 0.07 * want, "E {e} against {want}");
    // it never breaks: the strain limit stops it, at the stress E eps
    assert_eq!(r.crack_counts.total(), 0);
    assert!(r.stop_reason.contains("strain limit"), "{}", r.stop_reason);
    let last = t.curve.last().unwrap();
    assert!(last.axial_strain >= 4e-4 && last.axial_stress > 0.0);
    let secant = last.axial_stress / last.axial_strain;
    assert!((secant - e).abs() < 0.01 * e, "secant {secant} against {e}");
    assert_eq!(r.tensile_strength, Some(r.peak_stress));
    assert_eq!(r.poisson_ratio, None);
    // the grips moved apart rigidly: every grip particle at the grip speed
    let v = t.platen_speed();
    assert!(v > 0.0);
    for &i in &t.grips.1 {
        assert_eq!(t.specimen.engine.particles().v[i as usize], [0.0, v]);
    }
}

#[test]
fn grips_longer_than_half_the_specimen_are_refused() {
    let c = common::small_lattice(&["test.kind=tension".into()]);
    let spec = feldspar_specimen::build(&specimen_params(&c)).unwrap();
    let mut tp = test_params(&c).unwrap();
    tp.grip_length = 0.009;
    let e = LabTest::new(spec, tp).unwrap_err().to_string();
    assert!(e.contains("grips of a tension test"), "{e}");
}
