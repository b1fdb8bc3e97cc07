use feldspar_core::*;

/// A linear material of modulus `emod`, kn/ks 2, friction `fric`, granite-like density.
fn material(emod: f64, fric: f64) -> LinearMaterial {
    LinearMaterial {
        emod,
        kratio: 2.0,
        fric,
        density: 2600.0,
    }
}

#[test]
fn two_bonded_disks_push() {
    let mut e = Engine::new(Settings {
        damping: 0.0,
        ..Default::default()
    });
    let m = e.add_material(material(1e9, 0.5));
    let r = 1e-3;
    e.add_particle([0.0, 0.0], r, m);
    e.add_particle([2.0 * r, 0.0], r, m);
    let bm = BondMaterial {
        pb_emod: 1e9,
        pb_kratio: 2.0,
        pb_ten: 1e12,
        pb_coh: 1e12,
        pb_fa: 0.0,
        pb_rmul: 1.0,
        pb_mcf: 1.0,
    };
    e.add_bond(0, 1, &bm);
    e.prepare().unwrap();
    e.motion_mut().v[1] = [-1e-3, 0.0];
    e.motion_mut().fixity[0] = 3;
    e.motion_mut().fixity[1] = 3;
    let dt = e.dt();
    e.step().unwrap();
    let dx = 1e-3 * dt;
    let c = e.bond_coeffs(0);
    let k = c.kn + c.kbn_a;
    let f = e.particles().force[1][0];
    assert!((f - k * dx).abs() < 1e-9 * k * dx, "{f} vs {}", k * dx);
}

#[test]
fn bonds_of_one_material_share_a_class_and_keep_their_constants() {
    let mut e = Engine::new(Settings::default());
    let m = e.add_material(material(1e9, 0.5));
    let m2 = e.add_material(material(3e9, 0.3));
    let r = 1e-3;
    for (k, mat) in [m, m, m2].into_iter().enumerate() {
        e.add_particle([2.0 * r * k as f64, 0.0], r * (1.0 + 0.1 * k as f64), mat);
    }
    let bm = BondMaterial {
        pb_emod: 2e9,
        pb_kratio: 2.5,
        pb_ten: 1e6,
        pb_coh: 2e6,
        pb_fa: 30.0,
        pb_rmul: 1.0,
        pb_mcf: 1.0,
    };
    let stronger = BondMaterial { pb_ten: 5e6, ..bm };
    e.add_bond(0, 1, &bm);
    e.add_bond(0, 1, &bm);
    e.add_bond(1, 2, &bm);
    e.add_bond(0, 1, &stronger);
    // (m, m, bm) twice, (m, m2, bm), (m, m, stronger)
    assert_eq!(e.bond_classes().len(), 3);
    assert_eq!(e.bonds()[0].class, e.bonds()[1].class);
    // the derived constants are the closed forms (docs/reference/contact-models.md, linear parallel
    // bond)
    let c = e.bond_coeffs(2);
    let (r1, r2) = (1.1 * r, 1.2 * r);
    let kn = 2.0 * r1 * 2e9 / (r1 + r2);
    let rbar = r1;
    let kbar_n = 2e9 / (r1 + r2);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-14 * b.abs();
    assert!(close(c.kn, kn) && close(c.ks, kn / 2.0), "{c:?}");
    assert_eq!(c.fric, 0.3);
    assert!(close(c.kbn_a, kbar_n * 2.0 * rbar) && close(c.kbs_a, kbar_n * 2.0 * rbar / 2.5));
    assert!(close(c.kbn_i, kbar_n * 2.0 / 3.0 * rbar.powi(3)));
    assert!(close(c.inv_area, 1.0 / (2.0 * rbar)));
    assert!(close(c.bend, rbar / (2.0 / 3.0 * rbar.powi(3))));
    assert!(close(c.tan_fa, 30f64.to_radians().tan()) && c.ten == 1e6 && c.coh == 2e6);
    assert_eq!(std::mem::size_of::<BondProps>(), 32);
}
