//! Poisson's ratio of the verification lattice (the `lattice-ucs` example at a fifth of its size,
//! 20 disks across, loaded 20x faster; docs/reference/closed-forms.md: Kn/Ks = 2.5 gives nu = 3/17)
//! measured in
//! a UCS test by both lateral-strain methods. With the circles, nu is -eps_xx/eps_yy inside the
//! specimen; dividing their eps_xx by the platen strain instead gave 0.168, 5 % low, because the
//! platen contacts add 4.4 % to the platen strain.

mod common;

use feldspar_config::{specimen_params, test_params};
use feldspar_lab::{LabTest, LateralStrain};

fn lattice_nu(method: &str) -> f64 {
    let c = common::small_lattice(&[format!("test.lateral_strain={method}")]);
    let spec = feldspar_specimen::build(&specimen_params(&c)).unwrap();
    let tp = test_params(&c).unwrap();
    let mut t = LabTest::new(spec, tp).unwrap();
    assert_eq!(
        t.params.lateral_strain,
        if method == "circles" {
            LateralStrain::Circles
        } else {
            LateralStrain::Outermost
        }
    );
    let r = t.run(10_000, |_| {}).unwrap();
    r.poisson_ratio.unwrap()
}

/// The circles within 2 % of the closed form; the outermost particles within 5 % (their width
/// includes the softer edge layers, and dividing by the platen strain offsets that).
#[test]
fn both_methods_measure_the_lattice_poisson_ratio() {
    let want = 3.0 / 17.0;
    for (method, tolerance) in [("circles", 0.02), ("outermost", 0.05)] {
        let nu = lattice_nu(method);
        eprintln!("{method}: nu {nu:.4} (closed form {want:.4})");
        assert!(
            (nu - want).abs() < tolerance * want,
            "{method}: nu {nu} against {want}"
        );
    }
}
