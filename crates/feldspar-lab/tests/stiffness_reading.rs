//! Settles the two readings of the smooth-joint stiffness factors
//! (docs/reference/grain-structure-and-genesis.md)
//! with an elastic test: with factors f_n = f_s = 1, a grain boundary should be as stiff as the
//! grain interior, so the Young's modulus of a grain-based specimen should equal that of the same
//! packing bonded throughout by parallel bonds. Reading B (factor times bond + linear stiffness
//! per bond area) has this continuity; reading A (factor times the bond stiffness alone) makes
//! every boundary softer by the missing linear spring.
//!
//! Continuity is a property of B, not the study's choice: the default is A since 2026-12-18,
//! because at the study's resolution A comes closer to the study's model (docs/fidelity.md, "Which
//! stiffness reading"). This test keeps both readings what their names say.

use feldspar_lab::{LabTest, LateralStrain, ModulusMethod, TestKind, TestParams};
use feldspar_specimen::specimen::{build, StiffnessReading};

fn modulus(grains: bool, reading: StiffnessReading) -> f64 {
    let small = [
        "specimen.width=0.008".into(),
        "specimen.height=0.016".into(),
        "specimen.rmin=0.0002".into(),
        "grains.min_diameter=0.002".into(),
        "grains.max_diameter=0.003".into(),
    ];
    elastic_modulus(&small, Some(1.0), grains, reading, 0.02)
}

/// Young's modulus (linear fit over 10-50 % of the stress at 3e-4 axial strain) of the
/// configuration `overrides` with unbreakable bonds and joints, both joint stiffness factors
/// set to `factors` if given (else the configuration's), and the given reading.
fn elastic_modulus(
    overrides: &[String],
    factors: Option<f64>,
    grains: bool,
    reading: StiffnessReading,
    platen_velocity: f64,
) -> f64 {
    let c = feldspar_config::parse_str("", "stiffness-reading", overrides).unwrap();
    let mut sp = feldspar_config::specimen_params(&c);
    for m in &mut sp.minerals {
        m.bond.pb_ten = f64::INFINITY;
        m.bond.pb_coh = f64::INFINITY;
    }
    sp.joint.sj_ten = f64::INFINITY;
    sp.joint.sj_coh = f64::INFINITY;
    if let Some(f) = factors {
        sp.joint.sj_kn_factor = f;
        sp.joint.sj_ks_factor = f;
    }
    sp.joint.reading = reading;
    if !grains {
        sp.grains = None;
    }
    let s = build(&sp).unwrap();
    let tp = TestParams {
        kind: TestKind::Ucs,
        platen_velocity,
        seating_stress: 0.1e6,
        stop_fraction: 0.8,
        max_strain: 3e-4,
        platen_emod: 60e9,
        platen_fric: 0.0,
        modulus_method: ModulusMethod::LinearFit,
        record_every: 50,
        fast_factor: 1.0,
        ramp: feldspar_lab::SlowdownRamp::Steps(0),
        inertia_scale: 1.0,
        lateral_strain: LateralStrain::Circles,
        confining_stress: 0.0,
        grip_length: 0.0,
        crack_initiation: Default::default(),
    };
    let mut t = LabTest::new(s, tp).unwrap();
    t.run(5000, |_| {}).unwrap();
    // slope of the curve between 1e-4 and 3e-4 strain (the test stops at the strain limit,
    // so the peak is the last point and LinearFit covers 10-50 % of it)
    let r = t.result();
    r.youngs_modulus.unwrap()
}

#[test]
fn reading_b_keeps_the_modulus_continuous_at_unit_factors() {
    let e0 = modulus(false, StiffnessReading::A);
    let eb = modulus(true, StiffnessReading::B);
    let ea = modulus(true, StiffnessReading::A);
    eprintln!("E bonded throughout {e0:.4e}, reading B {eb:.4e}, reading A {ea:.4e}");
    assert!((eb - e0).abs() / e0 < 0.06, "B: {eb} vs {e0}");
    assert!(ea < 0.95 * e0, "A: {ea} vs {e0}");
}

/// The decision of the default (A), at the study's resolution: R_min 0.1 mm, the 40 x 80 mm
/// specimen, 3-5 mm grains, the study's factors 0.5 and 0.8. The study's model has E = 49.7 GPa
/// (docs/reference/alashan-granite.md); reading A must come closer to it than B. Measured
/// 2026-12-18 (seed 1,
/// 0.04 m/s to 5e-4 strain, secant): 62.9 GPa without grains, 58.3 with B, 53.9 with A; this
/// test (unbreakable contacts, linear fit to 3e-4): A 54.0 GPa, B 58.7 GPa. Three to five
/// minutes: `cargo test --release -p feldspar-lab --test stiffness_reading -- --ignored`.
#[test]
#[ignore = "paper resolution (56,722 disks, built twice): three to five minutes in release"]
fn reading_a_is_closer_to_the_study_modulus_at_its_resolution() {
    let paper = ["specimen.resolution=\"paper\"".to_string()];
    let ea = elastic_modulus(&paper, None, true, StiffnessReading::A, 0.04);
    let eb = elastic_modulus(&paper, None, true, StiffnessReading::B, 0.04);
    let study = 49.7e9;
    eprintln!("paper resolution: E reading A {ea:.4e}, reading B {eb:.4e}, study {study:.3e}");
    assert!(
        (ea - study).abs() < (eb - study).abs(),
        "A {ea} and B {eb} against the study's {study}"
    );
    assert!(eb > ea, "B {eb} is the stiffer reading, A {ea}");
}

/// The configuration's grain-size series and the grain module's are one table.
#[test]
fn grain_series_presets_agree() {
    use feldspar_config::GrainPreset;
    use feldspar_specimen::grains::{series_preset, GrainSizeDistribution};
    for (p, name) in [
        (GrainPreset::A, "A"),
        (GrainPreset::B, "B"),
        (GrainPreset::C, "C"),
        (GrainPreset::D, "D"),
        (GrainPreset::E, "E"),
    ] {
        let (lo, hi) = p.diameters();
        match series_preset(name) {
            Some(GrainSizeDistribution::Uniform {
                min_diameter,
                max_diameter,
            }) => {
                assert!((min_diameter - lo).abs() < 1e-12 && (max_diameter - hi).abs() < 1e-12)
            }
            other => panic!("{name}: {other:?}"),
        }
    }
}
