//! Elastic constants of a regular triangular lattice of bonded disks
//! (docs/reference/closed-forms.md):
//! E = 2 sqrt(3) Kn (Kn + Ks) / [t (3 Kn + Ks)], nu = (Kn - Ks) / (3 Kn + Ks), with
//! Kn = kn + kbar_n A and Ks = ks + kbar_s A per contact, measured in a quasi-static uniaxial
//! compression between frictionless platens.

mod common;

use common::*;
use feldspar_core::*;

const R: f64 = 1e-3;

/// One lattice test.
struct Case {
    /// Disks per row and number of rows.
    n: usize,
    /// Linear contact modulus E* (0: no linear part) and kratio.
    emod: f64,
    kratio: f64,
    /// Bond modulus and kratio (0: no bond shear stiffness).
    pb_emod: f64,
    pb_kratio: f64,
    /// Initial overlap of the linear springs, held by an equal bond tension (self-stressed).
    prestress_overlap: f64,
}

/// Result of a lattice test: measured and closed-form E and nu.
struct Measured {
    emod: f64,
    nu: f64,
    emod_theory: f64,
    nu_theory: f64,
}

/// Build the lattice (rows horizontal), bond every nearest-neighbour pair, compress it by an
/// axial strain of 1e-3 between two frictionless platens moving at constant speed (local
/// damping 0.7, automatic time step; loading over 2000 steps, about 14 wave transits of the
/// specimen, then 1000 steps at rest, after which the mean force ratio is below 1e-5), and
/// measure:
/// * axial stress = mean platen force / (2 R n) (each row of n disks is 2 R n wide),
/// * axial strain from the mean heights of the top and bottom rows of disks (so the
///   platen-disk contact compliance, in series, does not enter),
/// * lateral strain from the mean x of the 3 outermost disks of every row at each side.
fn uniaxial(c: &Case) -> Measured {
    let n = c.n;
    let mut e = Engine::new(Settings {
        damping: 0.7,
        ..Default::default()
    });
    let m = e.add_material(material(c.emod, c.kratio, 1e3));
    let spacing_r = R - 0.5 * c.prestress_overlap;
    let x0 = hex_positions(n, n, spacing_r);
    for &x in &x0 {
        e.add_particle(x, R, m);
    }
    let bm = unbreakable_bond(c.pb_emod, c.pb_kratio, 1.0);
    let idx = |i: usize, j: usize| j * n + i;
    for j in 0..n {
        for i in 0..n {
            let a = idx(i, j);
            if i + 1 < n {
                e.add_bond(a, idx(i + 1, j), &bm);
            }
            if j + 1 < n {
                // the row above is shifted right by R for odd j, left for even j
                let (l, r) = if j % 2 == 0 {
                    (i as isize - 1, i)
                } else {
                    (i as isize, i + 1)
                };
                if l >= 0 {
                    e.add_bond(a, idx(l as usize, j + 1), &bm);
                }
                if r < n {
                    e.add_bond(a, idx(r, j + 1), &bm);
                }
            }
        }
    }
    assert_eq!(
        e.bonds().len(),
        3 * n * n - 4 * n + 1,
        "all nearest-neighbour pairs bonded"
    );
    if c.prestress_overlap > 0.0 {
        // engage the linear springs: undo the reference gap (overlap delta, force kn delta)
        // and hold it with an equal bond tension, so every contact starts at zero net force
        for k in 0..e.bonds().len() {
            let kn = e.bond_coeffs(k).kn;
            let ov = -e.bonds()[k].rgap;
            assert_close("prestress overlap", ov, c.prestress_overlap, 1e-6, 0.0);
            e.set_bond_reference_gap(k, 0.0);
            let held = BondState {
                pb_fn: -kn * ov,
                ..e.bond_state()[k]
            };
            e.set_bond_state(k, held);
        }
    }
    let b0 = e.bond_coeffs(0);
    let (kn, ks) = (b0.kn + b0.kbn_a, b0.ks + b0.kbs_a);
    let h = x0[idx(0, n - 1)][1] - x0[idx(0, 0)][1];
    let width = 2.0 * spacing_r * n as f64;
    let (lo, hi) = (-20.0 * R, width + 20.0 * R);
    e.add_wall(Wall::new([lo, -R], [hi, -R], 1e9));
    e.add_wall(Wall::new([hi, h + R], [lo, h + R], 1e9));
    e.prepare().unwrap();
    let fmax = e
        .particles()
        .force
        .iter()
        .map(|f| norm(*f))
        .fold(0.0, f64::max);
    assert!(fmax < 1e-6, "the lattice starts in equilibrium ({fmax} N)");
    let (load, hold) = (2000u64, 1000u64);
    let strain = 1e-3;
    let v = 0.5 * strain * h / (load as f64 * e.dt());
    e.set_wall_velocity(0, [0.0, v]);
    e.set_wall_velocity(1, [0.0, -v]);
    e.cycle(load).unwrap();
    for k in 0..e.walls().len() {
        e.set_wall_velocity(k, [0.0, 0.0]);
    }
    e.cycle(hold).unwrap();
    assert!(
        e.mean_force_ratio() < 1e-5,
        "equilibrium: {}",
        e.mean_force_ratio()
    );
    let p = &e.particles();
    let row_y = |j: usize| (0..n).map(|i| p.x[idx(i, j)][1]).sum::<f64>() / n as f64;
    let axial = (row_y(n - 1) - row_y(0) - h) / h;
    // less than the platen strain: the platen-disk contacts are in series with the lattice
    assert!(
        -axial > 0.85 * strain && -axial < strain,
        "axial strain {axial}"
    );
    let sigma = 0.5 * (e.walls()[0].force[1].abs() + e.walls()[1].force[1].abs()) / width;
    let (mut w, mut w0) = (0.0, 0.0);
    let cols = 3;
    for j in 0..n {
        for k in 0..cols {
            let (a, b) = (idx(k, j), idx(n - 1 - k, j));
            w += (p.x[b][0] - p.x[a][0]) / (n * cols) as f64;
            w0 += (x0[b][0] - x0[a][0]) / (n * cols) as f64;
        }
    }
    let lateral = (w - w0) / w0;
    if c.prestress_overlap > 0.0 {
        let open = e.bond_state().iter().filter(|s| s.lin_fn <= 0.0).count();
        assert_eq!(open, 0, "every linear spring stays engaged");
    }
    Measured {
        emod: sigma / -axial,
        nu: -lateral / axial,
        emod_theory: 2.0 * 3f64.sqrt() * kn * (kn + ks) / (3.0 * kn + ks),
        nu_theory: (kn - ks) / (3.0 * kn + ks),
    }
}

#[track_caller]
fn check(what: &str, m: &Measured, tol: f64) {
    assert_close(&format!("{what}: E"), m.emod, m.emod_theory, tol, 0.0);
    assert_close(&format!("{what}: nu"), m.nu, m.nu_theory, tol, 0.0);
}

/// Ks = 0 (bonds without shear stiffness, no linear part): E = (2/sqrt(3)) Kn = 1.1547 Kn,
/// nu = 1/3. A 40 x 40 lattice matches within 2.5% (measured -1.5% in E, -1.8% in nu); the
/// shortfall is the softer free edges, a 1/n effect: a 20 x 20 lattice is about twice as far
/// off (asserted: more than 1.6 times), so the measurement converges to the closed form.
///
/// The linear part is switched off (emod = 0) in the two bond-only cases because it carries no
/// tension: under uniaxial compression the horizontal contacts extend (by nu times the axial
/// strain) and would lose their linear stiffness, whereas the closed form assumes one Kn for
/// every contact. The third test engages it through a self-stressed lattice instead.
#[test]
fn lattice_without_shear_stiffness() {
    let case = |n| Case {
        n,
        emod: 0.0,
        kratio: 1.0,
        pb_emod: 1e9,
        pb_kratio: 0.0,
        prestress_overlap: 0.0,
    };
    let m40 = uniaxial(&case(40));
    assert_close("nu theory", m40.nu_theory, 1.0 / 3.0, 1e-12, 0.0);
    assert_close(
        "E theory",
        m40.emod_theory,
        2.0 / 3f64.sqrt() * 1e9,
        1e-12,
        0.0,
    );
    check("Ks = 0, 40 x 40", &m40, 0.025);
    let m20 = uniaxial(&case(20));
    let err = |m: &Measured| (m.emod / m.emod_theory - 1.0).abs();
    assert!(
        err(&m20) > 1.6 * err(&m40),
        "finite-size error shrinks like 1/n"
    );
}

/// Kn/Ks = 2.5 from the bonds alone (pb_kratio 2.5): nu = 3/17, E = 2 sqrt(3) Kn 3.5 / 8.5;
/// 40 x 40, within 2.5% (measured -1.3% in E, -1.6% in nu).
#[test]
fn lattice_with_bond_shear_stiffness() {
    let m = uniaxial(&Case {
        n: 40,
        emod: 0.0,
        kratio: 1.0,
        pb_emod: 1e9,
        pb_kratio: 2.5,
        prestress_overlap: 0.0,
    });
    assert_close("nu theory", m.nu_theory, 3.0 / 17.0, 1e-12, 0.0);
    check("Kn/Ks = 2.5, bonds", &m, 0.025);
}

/// Kn = kn + kbar_n A and Ks = ks + kbar_s A with both parts active: linear k_n = 1e9,
/// k_s = 5e8 (kratio 2) plus bond kbar_n A = 1e9, kbar_s A = 3e8 (kratio 10/3), so again
/// Kn/Ks = 2.5 and nu = 3/17, but with E twice the bond-only value. The linear springs start
/// overlapped by 2e-5 m (2% of R) and are held by an equal bond tension, so every contact
/// starts at zero net force and stays in compression for the linear part (asserted), and the
/// friction is high enough that no contact slips. Within 2.5% (measured -1.3% in E, -1.7% in
/// nu: the same as the bond-only case, so the two parts simply add).
#[test]
fn lattice_with_linear_and_bond_stiffness() {
    let m = uniaxial(&Case {
        n: 40,
        emod: 1e9,
        kratio: 2.0,
        pb_emod: 1e9,
        pb_kratio: 10.0 / 3.0,
        prestress_overlap: 2e-5,
    });
    assert_close("nu theory", m.nu_theory, 3.0 / 17.0, 1e-12, 0.0);
    check("Kn/Ks = 2.5, linear + bond", &m, 0.025);
}
