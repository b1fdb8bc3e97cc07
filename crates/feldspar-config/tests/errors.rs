//! Error messages: one line, file, key, allowed values, line and column.

use feldspar_config::{default_config, parse_str, AdaptiveRamp, ConfigError, ErrorKind, Location};

fn err(text: &str) -> ConfigError {
    parse_str(text, "jobs/x.toml", &[]).unwrap_err()
}

#[test]
fn syntax_errors_give_line_and_column() {
    let e = err("seed = 1\n[specimen\nwidth = 1\n");
    assert!(matches!(e, ConfigError::Syntax { .. }));
    let m = e.to_string();
    assert!(m.starts_with("jobs/x.toml: TOML syntax error: "), "{m}");
    assert!(m.contains("(line 2, column"), "{m}");
    assert!(!m.contains('\n'));

    let e = err("a = \"unterminated\n");
    assert!(
        matches!(e.location(), Location::File { line: 1, .. }),
        "{e}"
    );
}

#[test]
fn columns_count_characters() {
    // "µ" is two bytes; the column of the value must count it as one character.
    let e = err("[minerals.quartz]\n\"µ\" = 1\n");
    assert_eq!(e.location(), &Location::File { line: 2, column: 1 });
    let e = err("[specimen]\nwidth     =   \"5 µs\"\n");
    assert_eq!(
        e.location(),
        &Location::File {
            line: 2,
            column: 15
        }
    );
    assert_eq!(e.key(), Some("specimen.width"));
}

#[test]
fn kinds() {
    assert_eq!(
        err("[specimen]\nfoo = 1\n").kind(),
        Some(ErrorKind::UnknownKey)
    );
    assert_eq!(
        err("[specimen]\nwidth = []\n").kind(),
        Some(ErrorKind::WrongType)
    );
    assert_eq!(
        err("[specimen]\nwidth = \"1 s\"\n").kind(),
        Some(ErrorKind::InvalidValue)
    );
    assert_eq!(
        err("[specimen]\nwidth = -1\n").kind(),
        Some(ErrorKind::OutOfRange)
    );
    assert_eq!(
        err("material = \"none\"\n").kind(),
        Some(ErrorKind::Missing)
    );
    assert_eq!(
        err("[test]\nloading_rate = 1\nstrain_rate = 1\n").kind(),
        Some(ErrorKind::Conflict)
    );
}

#[test]
fn range_errors_point_at_the_value() {
    let e = err("[test]\nkind = \"ucs\"\nstop_fraction = 0\n");
    assert_eq!(
        e.to_string(),
        "jobs/x.toml: key test.stop_fraction: 0 is out of range: must be in (0, 1) (line 3, column 17)"
    );
    let e = err("[test]\nstop_fraction = 1\n");
    assert!(
        e.to_string()
            .contains("1 is out of range: must be in (0, 1)"),
        "{e}"
    );
}

#[test]
fn ramp_steps_must_be_a_whole_number() {
    let e = err("[test]\nadaptive_ramp_steps = 2.5\n");
    assert_eq!(
        e.to_string(),
        "jobs/x.toml: key test.adaptive_ramp_steps: 2.5 is out of range: must be a whole number of steps, 0 to 1e12 (line 2, column 23)"
    );
    assert_eq!(
        err("[test]\nadaptive_ramp_steps = -1\n").kind(),
        Some(ErrorKind::OutOfRange)
    );
    let ok =
        feldspar_config::parse_str("[test]\nadaptive_ramp_steps = 0\n", "x.toml", &[]).unwrap();
    assert_eq!(ok.test.adaptive_ramp, AdaptiveRamp::Steps(0));
}

#[test]
fn ramp_strain_is_a_strain_and_excludes_ramp_steps() {
    let e = err("[test]\nadaptive_ramp_strain = 1.5\n");
    assert_eq!(
        e.to_string(),
        "jobs/x.toml: key test.adaptive_ramp_strain: 1.5 is out of range: must be an axial strain, 0 to 1 (line 2, column 24)"
    );
    let e = err("[test]\nadaptive_ramp_strain = 1e-3\nadaptive_ramp_steps = 100\n");
    assert_eq!(e.kind(), Some(ErrorKind::Conflict));
    assert!(
        e.to_string()
            .contains("give either test.adaptive_ramp_strain"),
        "{e}"
    );
    let ok =
        feldspar_config::parse_str("[test]\nadaptive_ramp_strain = 1e-3\n", "x.toml", &[]).unwrap();
    assert_eq!(ok.test.adaptive_ramp, AdaptiveRamp::Strain(1e-3));
}

#[test]
fn an_override_of_one_alternative_replaces_the_other_from_the_file() {
    let file = "[test]\nadaptive_ramp_strain = 1e-3\nloading_rate = 0.01\n";
    let sets = [
        "test.adaptive_ramp_steps=700".to_string(),
        "test.strain_rate=0.5".to_string(),
    ];
    let c = parse_str(file, "x.toml", &sets).unwrap();
    assert_eq!(c.test.adaptive_ramp, AdaptiveRamp::Steps(700));
    assert_eq!(
        c.test.loading_rate,
        feldspar_config::LoadingRate::StrainRate(0.5)
    );
    // two overrides that give both are still a conflict
    let sets = [
        "test.adaptive_ramp_steps=700".to_string(),
        "test.adaptive_ramp_strain=1e-4".to_string(),
    ];
    let e = parse_str("", "x.toml", &sets).unwrap_err();
    assert_eq!(e.kind(), Some(ErrorKind::Conflict));
}

#[test]
fn missing_values_point_at_the_table() {
    let text =
        "material = \"none\"\n[grains]\nenabled = false\n\n[minerals.quartz]\nfraction = 1\n";
    let e = err(text);
    assert_eq!(e.key(), Some("minerals.quartz.density"));
    assert_eq!(e.location(), &Location::File { line: 5, column: 1 });
}

#[test]
fn fraction_sum_is_stated() {
    let e = err("[minerals.quartz]\nfraction = 0.2\n");
    let m = e.to_string();
    assert!(
        m.contains("the mineral fractions sum to 0.95, not 1 (within 1e-6)"),
        "{m}"
    );
    assert!(
        m.contains("quartz 0.2 + alkali_feldspar 0.5 + plagioclase 0.15 + biotite 0.1"),
        "{m}"
    );
    // within 1e-6 is fine
    parse_str("[minerals.quartz]\nfraction = 0.2500005\n", "x", &[]).unwrap();
}

#[test]
fn material_none_and_grains_disabled_needs_no_smooth_joint() {
    let text = "material = \"none\"\n[grains]\nenabled = false\n[minerals.calcite]\n\
        fraction = 1\ndensity = 2710\nemod = \"35 GPa\"\nkratio = 2\nfric = 0.6\n\
        pb_emod = \"35 GPa\"\npb_kratio = 2\npb_ten = \"20 MPa\"\npb_coh = \"40 MPa\"\n\
        pb_fa = 30\npb_rmul = 1\npb_mcf = 0.5\n";
    let c = parse_str(text, "x", &[]).unwrap();
    assert_eq!(c.smooth_joint.sj_rmul, 1.0);
    assert_eq!(c.test.platen_emod, 35e9);
    // with grains enabled, [smooth_joint] is required
    let e = parse_str(text, "x.toml", &["grains.enabled=true".into()]).unwrap_err();
    assert_eq!(e.key(), Some("smooth_joint.sj_kn_factor"));
}

#[test]
fn validate_on_a_config_built_in_code() {
    let mut c = default_config();
    c.validate().unwrap();
    c.numerics.damping = 1.0;
    let e = c.validate().unwrap_err();
    assert_eq!(
        e.to_string(),
        "key numerics.damping: 1 is out of range: must be in [0, 1)"
    );
    let mut c = default_config();
    c.minerals
        .insert("granite".into(), c.minerals["quartz"].clone());
    assert!(c
        .validate()
        .unwrap_err()
        .to_string()
        .contains("unknown mineral \"granite\""));
    let mut c = default_config();
    c.specimen.rmin = 0.02;
    assert!(c.validate().unwrap_err().to_string().contains("do not fit"));
    let mut c = default_config();
    c.seed = u64::MAX;
    assert!(c.validate().is_err());
}

#[test]
fn preset_beats_sizes_and_per_mineral_sizes_beat_grains() {
    let c = parse_str(
        "[grains]\npreset = \"C\"\nmin_diameter = \"9 mm\"\n[minerals.quartz]\nmax_diameter = \"2 mm\"\n",
        "x",
        &[],
    )
    .unwrap();
    assert_eq!(
        (c.grains.min_diameter, c.grains.max_diameter),
        (1.2e-3, 2.8e-3)
    );
    assert_eq!(c.grain_diameters("quartz"), Some((1.2e-3, 2e-3)));
    assert_eq!(c.grain_diameters("biotite"), Some((1.2e-3, 2.8e-3)));
    assert_eq!(c.grain_diameters("calcite"), None);
}

#[test]
fn packing_relaxation_is_fire_unless_local_damping_is_asked_for() {
    use feldspar_config::PackingRelaxation;
    let c = feldspar_config::parse_str("", "x.toml", &[]).unwrap();
    assert_eq!(c.specimen.packing_relaxation, PackingRelaxation::Fire);
    let c = feldspar_config::parse_str(
        "[specimen]\npacking_relaxation = \"local_damping\"\n",
        "x.toml",
        &[],
    )
    .unwrap();
    assert_eq!(
        c.specimen.packing_relaxation,
        PackingRelaxation::LocalDamping
    );
    let e = err("[specimen]\npacking_relaxation = \"fire2\"\n");
    assert_eq!(e.key(), Some("specimen.packing_relaxation"));
    assert_eq!(e.kind(), Some(ErrorKind::InvalidValue));
}

#[test]
fn lateral_strain_is_measured_by_circles_unless_outermost_is_asked_for() {
    use feldspar_config::LateralStrain;
    let c = feldspar_config::parse_str("", "x.toml", &[]).unwrap();
    assert_eq!(c.test.lateral_strain, LateralStrain::Circles);
    let c = feldspar_config::parse_str("[test]\nlateral_strain = \"outermost\"\n", "x.toml", &[])
        .unwrap();
    assert_eq!(c.test.lateral_strain, LateralStrain::Outermost);
    let e = err("[test]\nlateral_strain = \"gauges\"\n");
    assert_eq!(e.key(), Some("test.lateral_strain"));
    assert_eq!(e.kind(), Some(ErrorKind::InvalidValue));
}

#[test]
fn damping_takes_the_half_step_velocity_unless_predicted_is_asked_for() {
    use feldspar_config::DampingVelocity;
    let c = feldspar_config::parse_str("", "x.toml", &[]).unwrap();
    assert_eq!(c.numerics.damping_velocity, DampingVelocity::HalfStep);
    let c = feldspar_config::parse_str(
        "[numerics]\ndamping_velocity = \"predicted\"\n",
        "x.toml",
        &[],
    )
    .unwrap();
    assert_eq!(c.numerics.damping_velocity, DampingVelocity::Predicted);
    let e = err("[numerics]\ndamping_velocity = \"centred\"\n");
    assert_eq!(e.key(), Some("numerics.damping_velocity"));
    assert_eq!(e.kind(), Some(ErrorKind::InvalidValue));
    assert!(
        e.to_string().contains("\"half_step\" or \"predicted\""),
        "{e}"
    );
}

#[test]
fn rotational_inertia_scale_is_one_to_a_hundred() {
    let c = feldspar_config::parse_str("", "x.toml", &[]).unwrap();
    assert_eq!(c.numerics.rotational_inertia_scale, 1.0);
    let c = feldspar_config::parse_str("[numerics]\nrotational_inertia_scale = 2\n", "x.toml", &[])
        .unwrap();
    assert_eq!(c.numerics.rotational_inertia_scale, 2.0);
    let e = err("[numerics]\nrotational_inertia_scale = 0.5\n");
    assert_eq!(
        e.to_string(),
        "jobs/x.toml: key numerics.rotational_inertia_scale: 0.5 is out of range: must be in [1, 100] (line 2, column 28)"
    );
    assert_eq!(
        err("[numerics]\nrotational_inertia_scale = \"fast\"\n").key(),
        Some("numerics.rotational_inertia_scale")
    );
}

/// Bad biaxial and tension set-ups: one line naming the file, the key and what is allowed.
#[test]
fn biaxial_and_tension_errors_name_the_key() {
    let cases = [
        (
            "[test]\nkind = \"biaxial\"\n",
            "test.confining_stress",
            "a biaxial test needs a confining stress > 0",
        ),
        (
            "[test]\nkind = \"biaxial\"\nconfining_stress = \"-5 MPa\"\n",
            "test.confining_stress",
            "must be a finite number >= 0 Pa",
        ),
        (
            "[specimen]\nshape = \"disk\"\n[test]\nkind = \"biaxial\"\nconfining_stress = \"5 MPa\"\n",
            "test.kind",
            "a biaxial test needs specimen.shape = \"rectangle\" or \"lattice\", not \"disk\"",
        ),
        (
            "[specimen]\nshape = \"disk\"\n[test]\nkind = \"tension\"\n",
            "test.kind",
            "a tension test needs specimen.shape",
        ),
        (
            "[test]\nkind = \"tension\"\ngrip_length = \"40 mm\"\n",
            "test.grip_length",
            "below half the height (0.04 m)",
        ),
        (
            "[test]\nkind = \"triaxial\"\n",
            "test.kind",
            "use \"ucs\", \"bts\", \"none\", \"biaxial\" or \"tension\"",
        ),
        (
            "[test]\ncrack_initiation = \"acoustic\"\n",
            "test.crack_initiation",
            "\"volumetric\" or \"crack_count\"",
        ),
    ];
    for (text, key, want) in cases {
        let e = err(text);
        let m = e.to_string();
        assert_eq!(e.key(), Some(key), "{m}");
        assert!(m.starts_with("jobs/x.toml: "), "{m}");
        assert!(m.contains(want), "{m}");
        assert!(!m.contains('\n'), "{m}");
    }
}
