//! The built-in examples and the default configuration.

use feldspar_config::{
    default_config, examples, parse_str, AdaptiveRamp, GrainPreset, LoadingRate, Resolution, Shape,
    TestKind,
};

fn example(name: &str) -> &'static str {
    examples()
        .iter()
        .find(|e| e.0 == name)
        .unwrap_or_else(|| panic!("no example {name}"))
        .2
}

#[test]
fn alashan_ucs_spells_out_the_defaults() {
    let c = parse_str(example("alashan-ucs"), "alashan-ucs.toml", &[]).unwrap();
    assert_eq!(c, default_config());
    let empty = parse_str("", "empty.toml", &[]).unwrap();
    assert_eq!(c, empty);
}

#[test]
fn default_config_is_the_study() {
    let c = default_config();
    assert_eq!(c.seed, 1);
    assert_eq!(c.material, "alashan-granite");
    assert_eq!(c.specimen.shape, Shape::Rectangle);
    assert_eq!(c.specimen.resolution, Resolution::Quick);
    assert_eq!(c.rmin(), 0.4e-3);
    assert_eq!(c.specimen.rmax_ratio, 1.55);
    assert_eq!((c.specimen.width, c.specimen.height), (0.04, 0.08));
    assert_eq!(c.specimen.installation_stress, 0.1e6);
    assert!(c.grains.enabled);
    assert_eq!((c.grains.min_diameter, c.grains.max_diameter), (3e-3, 5e-3));
    let names: Vec<&str> = c.minerals_in_order().iter().map(|m| m.0).collect();
    assert_eq!(
        names,
        ["quartz", "alkali_feldspar", "plagioclase", "biotite"]
    );
    let q = &c.minerals["quartz"];
    assert_eq!(
        (
            q.fraction,
            q.linear.density,
            q.linear.emod,
            q.linear.kratio,
            q.linear.fric
        ),
        (0.25, 2600.0, 60e9, 1.0, 0.8)
    );
    assert_eq!(
        (
            q.bond.pb_emod,
            q.bond.pb_kratio,
            q.bond.pb_ten,
            q.bond.pb_coh
        ),
        (60e9, 1.0, 50e6, 90e6)
    );
    assert_eq!(
        (q.bond.pb_fa, q.bond.pb_rmul, q.bond.pb_mcf),
        (50.0, 1.0, 0.2)
    );
    let b = &c.minerals["biotite"];
    assert_eq!(
        (b.fraction, b.linear.density, b.linear.emod, b.linear.kratio),
        (0.10, 2850.0, 23e9, 3.0)
    );
    assert_eq!(
        (b.bond.pb_ten, b.bond.pb_coh, b.bond.pb_fa),
        (40e6, 125e6, 45.0)
    );
    let f = &c.minerals["alkali_feldspar"];
    assert_eq!(
        (f.fraction, f.linear.emod, f.bond.pb_coh, f.bond.pb_fa),
        (0.5, 45e9, 113e6, 48.0)
    );
    let j = &c.smooth_joint;
    assert_eq!((j.sj_kn_factor, j.sj_ks_factor), (0.5, 0.8));
    assert_eq!(
        (j.sj_ten, j.sj_coh, j.sj_fa, j.sj_fric),
        (10e6, 60e6, 40.0, 0.8)
    );
    assert_eq!((j.sj_da, j.sj_rmul), (0.0, 1.0));
    assert_eq!(c.test.kind, TestKind::Ucs);
    // the converged rate of docs/loading-rate.md (the study itself quotes 0.01 m/s)
    assert_eq!(c.test.loading_rate, LoadingRate::PlatenVelocity(0.02));
    assert!(c.test.adaptive_rate);
    assert_eq!(c.test.platen_emod, 60e9, "largest mineral emod");
    assert_eq!(c.test.stop_fraction, 0.8);
    assert_eq!(c.numerics.damping, 0.7);
    assert_eq!(c.output.checkpoint_interval, 300.0);
    assert_eq!(c.platen_velocity(), 0.02);
    c.validate().unwrap();
    // the Brazilian test loads at the study's rate, adaptive (with a shorter ramp, job.rs)
    let b = feldspar_config::parse_str("", "<bts>", &["test.kind=bts".to_string()]).unwrap();
    assert_eq!(b.test.loading_rate, LoadingRate::PlatenVelocity(0.01));
    assert!(b.test.adaptive_rate);
    // the ramps as axial strain
    assert_eq!(c.test.adaptive_ramp, AdaptiveRamp::Strain(4e-4));
    assert_eq!(b.test.adaptive_ramp, AdaptiveRamp::Strain(2e-4));
}

#[test]
fn alashan_bts_is_a_disk() {
    let c = parse_str(example("alashan-bts"), "alashan-bts.toml", &[]).unwrap();
    assert_eq!(c.test.kind, TestKind::Bts);
    assert_eq!(c.specimen.shape, Shape::Disk);
    assert_eq!(c.specimen.diameter, 0.04);
    assert_eq!(c.specimen.loaded_length(), 0.04);
}

#[test]
fn lattice_example_is_one_unbreakable_mineral_without_grains() {
    let c = parse_str(example("lattice-ucs"), "lattice-ucs.toml", &[]).unwrap();
    assert_eq!(c.material, "none");
    assert_eq!(c.specimen.shape, Shape::Lattice);
    assert_eq!(c.specimen.rmax_ratio, 1.0);
    assert!(!c.grains.enabled);
    assert_eq!(c.minerals.len(), 1);
    let m = c.minerals.values().next().unwrap();
    assert_eq!(m.fraction, 1.0);
    assert!(m.bond.pb_ten.is_infinite() && m.bond.pb_coh.is_infinite());
    assert_eq!(c.test.loading_rate, LoadingRate::StrainRate(0.05));
    // each platen: half the strain rate times the height
    assert!((c.platen_velocity() - 0.5 * 0.05 * 0.08).abs() < 1e-15);
}

#[test]
fn paper_and_series_examples() {
    let c = parse_str(example("alashan-ucs-paper"), "p.toml", &[]).unwrap();
    assert_eq!(c.rmin(), 0.1e-3);
    assert_eq!(c.output.checkpoint_interval, 600.0);
    let c = parse_str(example("grain-series-a"), "a.toml", &[]).unwrap();
    assert_eq!(c.grains.preset, Some(GrainPreset::A));
    assert_eq!(
        (c.grains.min_diameter, c.grains.max_diameter),
        (0.6e-3, 1.4e-3)
    );
}

#[test]
fn grain_presets_have_the_study_means_and_widening_spread() {
    let means = [1.0e-3, 1.2e-3, 2.0e-3, 2.8e-3, 4.0e-3];
    let presets = [
        GrainPreset::A,
        GrainPreset::B,
        GrainPreset::C,
        GrainPreset::D,
        GrainPreset::E,
    ];
    let mut last_width = 0.0;
    for (p, mean) in presets.iter().zip(means) {
        let (lo, hi) = p.diameters();
        assert!(((lo + hi) / 2.0 - mean).abs() < 1e-12, "{p:?}");
        assert!(hi - lo > last_width, "{p:?}: spread must widen from A to E");
        last_width = hi - lo;
    }
    assert_eq!(GrainPreset::E.diameters(), (2.4e-3, 5.6e-3));
}

/// The biaxial and tension examples: the UCS job's specimen and micro-parameters, their own
/// test, and parameters that reach the lab.
#[test]
fn alashan_biaxial_and_tension_are_the_ucs_specimen() {
    let u = default_config();
    let b = parse_str(example("alashan-biaxial"), "alashan-biaxial.toml", &[]).unwrap();
    assert_eq!(b.test.kind, TestKind::Biaxial);
    assert_eq!(b.test.confining_stress, 10e6);
    let t = parse_str(example("alashan-tension"), "alashan-tension.toml", &[]).unwrap();
    assert_eq!(t.test.kind, TestKind::Tension);
    assert_eq!(t.test.grip_length, 8e-3);
    for c in [&b, &t] {
        assert_eq!(c.specimen, u.specimen);
        assert_eq!(c.grains, u.grains);
        assert_eq!(c.minerals, u.minerals);
        assert_eq!(c.smooth_joint, u.smooth_joint);
    }
    let tp = feldspar_config::test_params(&b).unwrap();
    assert_eq!(
        (tp.kind, tp.confining_stress, tp.grip_length),
        (TestKind::Biaxial, 10e6, 0.0)
    );
    let tp = feldspar_config::test_params(&t).unwrap();
    assert_eq!(
        (tp.kind, tp.confining_stress, tp.grip_length),
        (TestKind::Tension, 0.0, 8e-3)
    );
    // the UCS job's parameters carry no confinement and no grips
    let tp = feldspar_config::test_params(&u).unwrap();
    assert_eq!((tp.confining_stress, tp.grip_length), (0.0, 0.0));
}
