//! The biaxial test on the verification lattice (the `lattice-ucs` example at a fifth of its
//! size, `common::small_lattice`): the side-wall servo holds the confining stress, and the
//! elastic lattice under confinement follows the closed form (docs/reference/closed-forms.md):
//!
//! * confinement, isotropic stress P from the first contact: eps_x = eps_y = P / (2 (lambda +
//!   mu)) = P (1 - nu) / E, with lambda + mu = (sqrt(3) / 2) K_n / t;
//! * loading at constant sigma_3: d eps_axial = d(sigma_1 - sigma_3) / E, d eps_lateral =
//!   -nu d(sigma_1 - sigma_3) / E, the E and nu of the unconfined lattice.

mod common;

use feldspar_config::{specimen_params, test_params};
use feldspar_lab::{LabTest, MeasurementCircle, Phase, TestKind, TestResult};

/// The lattice's bond stiffnesses per contact (`lattice-ucs`): K_n = pb_emod = 60 GPa,
/// K_s = K_n / 2.5; E and nu of the closed form.
fn closed_form() -> (f64, f64, f64) {
    let (kn, ks) = (60e9, 60e9 / 2.5);
    let e = 2.0 * 3f64.sqrt() * kn * (kn + ks) / (3.0 * kn + ks);
    let nu = (kn - ks) / (3.0 * kn + ks);
    let lambda_mu = 3f64.sqrt() / 2.0 * kn;
    (e, nu, lambda_mu)
}

/// Runs the test; with a circle of half the width around the centre, its interior strain
/// (compression positive) when loading begins and at the end.
fn run(kind: &str, confining: &str) -> (TestResult, [[f64; 2]; 2]) {
    let c = common::small_lattice(&[
        format!("test.kind={kind}"),
        format!("test.confining_stress={confining}"),
    ]);
    let spec = feldspar_specimen::build(&specimen_params(&c)).unwrap();
    let mut t = LabTest::new(spec, test_params(&c).unwrap()).unwrap();
    let x = &t.specimen.engine.particles().x;
    let circle = MeasurementCircle::new([4e-3, 8e-3], 2e-3, x);
    assert!(circle.members.len() > 20);
    let strain = |t: &LabTest| {
        let e = circle.strain(&t.specimen.engine.particles().x);
        [-e[1][1], -e[0][0]]
    };
    while t.phase == Phase::Seating {
        t.advance(50).unwrap();
    }
    let confined = strain(&t);
    let r = t.run(10_000, |_| {}).unwrap();
    let end = strain(&t);
    assert_eq!(
        t.curve[0].axial_strain, 0.0,
        "the curve starts at the loading"
    );
    eprintln!("{kind}: interior strain confined {confined:?}, end {end:?}");
    (r, [confined, end])
}

/// The servo holds sigma_3 within 1 % at every step of the loading, its mean within 0.2 %;
/// the confined lattice's E is the unconfined one's, and its strains under the confinement
/// and the loading are the closed form's (the wall contacts' compliance is within the
/// tolerances: about 4 % on the platen strain, docs/validation.md).
#[test]
fn confined_lattice_follows_the_closed_form() {
    let (e, nu, lambda_mu) = closed_form();
    let pc = 5e6;
    let (b, bi) = run("biaxial", "5 MPa");
    assert_eq!(b.kind, TestKind::Biaxial);
    let mean = b.confining_stress.unwrap();
    let max_err = b.confining_stress_max_error.unwrap();
    eprintln!("sigma_3 mean {mean:.6e} Pa, largest error {max_err:.3e}");
    assert!((mean - pc).abs() < 2e-3 * pc, "mean sigma_3 {mean}");
    assert!(max_err < 0.01, "largest sigma_3 error {max_err}");

    // confinement: isotropic strain P / (2 (lambda + mu)) in both directions
    let want = pc / (2.0 * lambda_mu);
    let [ea, el] = b.confinement_strain.unwrap();
    eprintln!(
        "confinement strains: walls {ea:.4e} {el:.4e}, interior {:.4e} {:.4e}, closed form {want:.4e}",
        bi[0][0], bi[0][1]
    );
    // within 6 %: the free sides' edge columns of this 20-disk-wide lattice have fewer bonds
    // and carry less of the vertical load, so its interior carries more (tests/tension.rs
    // measures the edge effect, 5.6 % at this width); the lateral strain is within 0.5 %
    for got in bi[0] {
        assert!((got - want).abs() < 0.06 * want, "{got} against {want}");
    }
    // the wall positions add the compliance of the wall contacts
    for (walls, interior) in [(ea, bi[0][0]), (el, bi[0][1])] {
        assert!(
            walls > interior && walls < 1.5 * interior,
            "{walls} {interior}"
        );
    }

    // loading: E and nu of the closed form, and E as unconfined
    let eb = b.youngs_modulus.unwrap();
    let nub = b.poisson_ratio.unwrap();
    let (u, ui) = run("ucs", "0");
    let eu = u.youngs_modulus.unwrap();
    eprintln!("E biaxial {eb:.4e}, ucs {eu:.4e}, closed form {e:.4e}; nu {nub:.4} ({nu:.4})");
    // the platen strain carries the platen contacts' compliance (E 9 % below the closed form
    // at this size, confined or not): confinement must not change it
    assert!(
        (eb - eu).abs() < 0.01 * eu,
        "E {eb} confined, {eu} unconfined"
    );
    // the interior strain increments of the loading: nu of the closed form, and the same
    // axial strain as the unconfined lattice's at the same platen strain
    let d_axial = bi[1][0] - bi[0][0];
    let d_lateral = bi[1][1] - bi[0][1];
    let nu_interior = -d_lateral / d_axial;
    eprintln!(
        "interior nu {nu_interior:.4}, axial {d_axial:.4e} (ucs {:.4e})",
        ui[1][0]
    );
    assert!(
        (nu_interior - nu).abs() < 0.02 * nu,
        "interior nu {nu_interior}"
    );
    assert!(
        (d_axial - ui[1][0]).abs() < 0.01 * ui[1][0],
        "{d_axial} {}",
        ui[1][0]
    );
    // nu from the side walls carries their contacts' compliance too
    assert!((nub - nu).abs() < 0.08 * nu, "nu {nub} against {nu}");
    // an elastic lattice never cracks: no CI, no CD
    assert_eq!(b.crack_counts.total(), 0);
    assert_eq!(b.crack_initiation_stress, None);
}

/// A disk, or no confinement, is refused with a message.
#[test]
fn biaxial_setup_errors() {
    let c = common::small_lattice(&[
        "test.kind=biaxial".into(),
        "test.confining_stress=1 MPa".into(),
    ]);
    let spec = feldspar_specimen::build(&specimen_params(&c)).unwrap();
    let mut tp = test_params(&c).unwrap();
    tp.confining_stress = 0.0;
    let e = LabTest::new(spec, tp).unwrap_err().to_string();
    assert!(e.contains("confining stress > 0"), "{e}");
}
