use feldspar_core::*;

#[test]
fn two_bonded_disks_push() {
    let mut e = Engine::new(Settings {
        damping: 0.0,
        ..Default::default()
    });
    let m = e.add_material(LinearMaterial {
        emod: 1e9,
        kratio: 2.0,
        fric: 0.5,
        density: 2600.0,
    });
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
    e.particles.v[1] = [-1e-3, 0.0];
    e.particles.fixity[0] = 3;
    e.particles.fixity[1] = 3;
    let dt = e.dt;
    e.step().unwrap();
    let dx = 1e-3 * dt;
    let k = e.bonds[0].kn + e.bonds[0].kbn_a;
    let f = e.particles.force[1][0];
    assert!((f - k * dx).abs() < 1e-9 * k * dx, "{f} vs {}", k * dx);
}
