//! Rotational inertia scaling (`numerics.rotational_inertia_scale`) is a quasi-static device:
//! it must leave the elastic response alone and only lengthen the critical time step. On the
//! verification lattice (the `lattice-ucs` example at a fifth of its size, loaded 20x faster, as
//! in `lateral_strain.rs`) Young's modulus and Poisson's ratio with the disks' moments of
//! inertia times 4 must agree with those of the disks' own inertia, in fewer steps.

mod common;

use feldspar_config::{specimen_params, test_params};
use feldspar_lab::LabTest;

/// (E, nu, time step, steps) of the small lattice UCS test; checks on the way that the scale
/// reached the test and multiplied the disks' moments of inertia.
fn lattice_test(scale: f64) -> (f64, f64, f64, u64) {
    let c = common::small_lattice(&[format!("numerics.rotational_inertia_scale={scale}")]);
    let spec = feldspar_specimen::build(&specimen_params(&c)).unwrap();
    let own = spec.engine.particles().inertia[0];
    let tp = test_params(&c).unwrap();
    assert_eq!(tp.inertia_scale, scale);
    let mut t = LabTest::new(spec, tp).unwrap();
    assert_eq!(t.specimen.engine.particles().inertia[0], own * scale);
    let r = t.run(10_000, |_| {}).unwrap();
    let e = &t.specimen.engine;
    (
        r.youngs_modulus.unwrap(),
        r.poisson_ratio.unwrap(),
        e.dt(),
        e.steps(),
    )
}

#[test]
fn scaled_rotational_inertia_keeps_the_elastic_response_in_fewer_steps() {
    let (e1, nu1, dt1, steps1) = lattice_test(1.0);
    let (e4, nu4, dt4, steps4) = lattice_test(4.0);
    eprintln!("scale 1: E {e1:.4e} nu {nu1:.4} dt {dt1:.4e} steps {steps1}");
    eprintln!("scale 4: E {e4:.4e} nu {nu4:.4} dt {dt4:.4e} steps {steps4}");
    assert!((e4 / e1 - 1.0).abs() < 0.01, "E {e4} against {e1}");
    assert!((nu4 / nu1 - 1.0).abs() < 0.01, "nu {nu4} against {nu1}");
    // on this lattice the rotations set the critical step less than on a packing (1.19x here
    // at a factor 4, 1.57x on the study's packings): more than 1.1x, in fewer steps
    assert!(dt4 > 1.1 * dt1, "time step {dt4} against {dt1}");
    assert!(
        (steps4 as f64) < 0.9 * steps1 as f64,
        "{steps4} steps against {steps1}"
    );
}

#[test]
fn an_inertia_scale_below_one_is_refused() {
    let c = feldspar_config::parse_str(
        "[specimen]\nshape = \"lattice\"\nwidth = \"4 mm\"\nheight = \"8 mm\"\nrmin = \"0.2 mm\"\n",
        "lattice",
        &[],
    )
    .unwrap();
    let spec = feldspar_specimen::build(&specimen_params(&c)).unwrap();
    let mut tp = test_params(&c).unwrap();
    tp.inertia_scale = 0.5;
    let Err(e) = LabTest::new(spec, tp) else {
        panic!("an inertia scale of 0.5 was accepted")
    };
    assert!(e.to_string().contains("inertia scale"), "{e}");
}
