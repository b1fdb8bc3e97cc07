//! `to_toml_string` writes every value, and loading the output gives back an equal Config.

use feldspar_config::{
    default_config, examples, parse_str, LoadingRate, ModulusMethod, Shape, StiffnessReading,
};

fn round_trip(text: &str, origin: &str, overrides: &[String]) {
    let config = parse_str(text, origin, overrides).unwrap();
    let written = config.to_toml_string();
    let again = parse_str(&written, "written.toml", &[])
        .unwrap_or_else(|e| panic!("{origin}: {e}\n{written}"));
    assert_eq!(config, again, "{origin}\n{written}");
    // writing again gives the same text
    assert_eq!(written, again.to_toml_string());
}

#[test]
fn examples_round_trip() {
    for (name, _, text) in examples() {
        round_trip(text, name, &[]);
    }
}

#[test]
fn overridden_configs_round_trip() {
    let sets: &[&[&str]] = &[
        &["specimen.rmin=0.1 mm", "test.strain_rate=0.5 1/s"],
        &[
            "test.kind=bts",
            "specimen.diameter=50 mm",
            "grains.preset=B",
        ],
        &[
            "smooth_joint.stiffness_reading=B",
            "test.modulus_method=linear_fit",
        ],
        &[
            "specimen.load=some dir/spécimen \"1\".bin",
            "seed=9007199254740993",
        ],
        &[
            "minerals.quartz.min_diameter=1 mm",
            "minerals.quartz.max_diameter=4mm",
        ],
        &["minerals.quartz.pb_ten=inf", "smooth_joint.sj_coh=inf"],
        &["specimen.shape=lattice", "grains.enabled=true"],
        &[
            "specimen.radius_bins=[{lo=1, hi=1.1, volume_fraction=0.3}, {lo=1.1, hi=1.55, volume_fraction=0.7}]",
            "specimen.resolution=paper",
        ],
        &[
            "specimen.installation_stress=0.3e-1 MPa",
            "specimen.rmin=0.123456789 mm",
        ],
    ];
    for set in sets {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        round_trip("", "overrides", &set);
    }
}

/// The writer takes enum names from their serde names: every variant of every enum key must
/// come back as itself.
#[test]
fn every_enum_value_round_trips() {
    let values: &[(&str, &[&str])] = &[
        ("specimen.shape", &["rectangle", "disk", "lattice"]),
        ("specimen.resolution", &["quick", "paper"]),
        ("specimen.packing_relaxation", &["fire", "local_damping"]),
        ("grains.preset", &["A", "B", "C", "D", "E"]),
        ("smooth_joint.stiffness_reading", &["A", "B"]),
        ("test.kind", &["ucs", "none"]),
        ("test.lateral_strain", &["circles", "outermost"]),
        ("numerics.damping_velocity", &["half_step", "predicted"]),
        (
            "test.modulus_method",
            &["secant50", "tangent50", "linear_fit"],
        ),
    ];
    for (key, names) in values {
        for name in *names {
            let mut set = vec![format!("{key}={name}")];
            if *key == "specimen.shape" && *name == "disk" {
                set.push("test.kind=bts".into());
            }
            let written = parse_str("", "enum", &set).unwrap().to_toml_string();
            let leaf = key.rsplit('.').next().unwrap();
            assert!(
                written.contains(&format!("{leaf} = \"{name}\"")),
                "{key}={name} is written as:\n{written}"
            );
            round_trip("", "enum", &set);
        }
    }
    round_trip(
        "",
        "enum",
        &["test.kind=bts".into(), "specimen.shape=disk".into()],
    );
}

#[test]
fn written_form_spells_out_every_value() {
    let text = default_config().to_toml_string();
    for key in [
        "seed = ",
        "material = ",
        "[specimen]",
        "shape = ",
        "resolution = ",
        "rmin = ",
        "rmax_ratio = ",
        "width = ",
        "height = ",
        "diameter = ",
        "installation_stress = ",
        "packing = ",
        "[grains]",
        "enabled = ",
        "min_diameter = ",
        "max_diameter = ",
        "[minerals.quartz]",
        "[minerals.alkali_feldspar]",
        "[minerals.plagioclase]",
        "[minerals.biotite]",
        "fraction = ",
        "density = ",
        "emod = ",
        "kratio = ",
        "fric = ",
        "pb_emod = ",
        "pb_kratio = ",
        "pb_ten = ",
        "pb_coh = ",
        "pb_fa = ",
        "pb_rmul = ",
        "pb_mcf = ",
        "[smooth_joint]",
        "sj_kn_factor = ",
        "sj_ks_factor = ",
        "stiffness_reading = ",
        "sj_ten = ",
        "sj_coh = ",
        "sj_fa = ",
        "sj_fric = ",
        "sj_da = ",
        "sj_rmul = ",
        "[test]",
        "kind = ",
        "loading_rate = ",
        "seating_stress = ",
        "stop_fraction = ",
        "max_strain = ",
        "platen_emod = ",
        "platen_fric = ",
        "modulus_method = ",
        "adaptive_rate = ",
        "adaptive_ramp_strain = ",
        "[numerics]",
        "damping = ",
        "damping_velocity = ",
        "timestep_safety = ",
        "rotational_inertia_scale = ",
        "skin = ",
        "active_skin = ",
        "energy = ",
        "[output]",
        "png = ",
        "vtk = ",
        "checkpoint_interval = ",
    ] {
        assert!(text.contains(key), "{key:?} missing from\n{text}");
    }
    // plain SI numbers: no unit strings
    assert!(!text.contains("\"0.1 MPa\"") && !text.contains("GPa\""));
    assert!(text.contains("installation_stress = 100000.0"));
    assert!(text.contains("rmin = 0.0004"));
}

#[test]
fn written_form_loads_with_material_none_too() {
    // The written form is complete: switching the preset off changes nothing.
    let config = default_config();
    let text = config.to_toml_string();
    let again = parse_str(&text, "w.toml", &["material=none".to_string()]).unwrap();
    assert_eq!(again.minerals, config.minerals);
    assert_eq!(again.smooth_joint, config.smooth_joint);
}

#[test]
fn a_config_changed_in_code_round_trips() {
    let mut c = default_config();
    c.specimen.shape = Shape::Disk;
    c.test.loading_rate = LoadingRate::StrainRate(1e-3);
    c.test.modulus_method = ModulusMethod::Tangent50;
    c.smooth_joint.reading = StiffnessReading::B;
    c.minerals.get_mut("quartz").unwrap().linear.emod = 61.5e9;
    c.validate().unwrap();
    let again = parse_str(&c.to_toml_string(), "w.toml", &[]).unwrap();
    assert_eq!(c, again);
}
