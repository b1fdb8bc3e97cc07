//! `--set dotted.key=value` overrides.

use feldspar_config::{parse_str, ConfigError, ErrorKind, Location, Shape, TestKind};

fn set(text: &str, overrides: &[&str]) -> Result<feldspar_config::Config, ConfigError> {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    parse_str(text, "job.toml", &o)
}

#[test]
fn values_are_toml_or_else_strings() {
    let c = set(
        "",
        &[
            "seed=7",
            "specimen.resolution=paper",
            "specimen.width=\"50 mm\"",
            "specimen.height = 100 mm",
            "test.loading_rate=5 mm/s",
            "numerics.damping=0.5",
            "output.png=false",
            "minerals.quartz.pb_ten=inf",
        ],
    )
    .unwrap();
    assert_eq!(c.seed, 7);
    assert_eq!(c.rmin(), 1e-4);
    assert_eq!(c.specimen.width, 0.05);
    assert_eq!(c.specimen.height, 0.1);
    assert_eq!(c.platen_velocity(), 5e-3);
    assert_eq!(c.numerics.damping, 0.5);
    assert!(!c.output.png);
    assert!(c.minerals["quartz"].bond.pb_ten.is_infinite());
}

#[test]
fn overrides_win_over_the_file_and_apply_in_order() {
    let text = "seed = 3\n[specimen]\nwidth = \"30 mm\"\n";
    let c = set(text, &["seed=4", "specimen.width=20 mm", "seed=5"]).unwrap();
    assert_eq!(c.seed, 5);
    assert_eq!(c.specimen.width, 0.02);
    assert_eq!(c.specimen.height, 0.08, "other keys of the table stay");
}

#[test]
fn overrides_may_change_material_and_shape() {
    let c = set("", &["specimen.shape=disk", "test.kind=bts"]).unwrap();
    assert_eq!(c.specimen.shape, Shape::Disk);
    assert_eq!(c.test.kind, TestKind::Bts);

    let c = set("", &["specimen.shape=lattice"]).unwrap();
    assert!(!c.grains.enabled, "lattice default");
    assert_eq!(c.specimen.rmax_ratio, 1.0);

    // Switching the preset off without minerals is an error located at the override.
    let e = set("", &["material=none"]).unwrap_err();
    assert_eq!(e.kind(), Some(ErrorKind::Missing));
    assert_eq!(e.location(), &Location::Override("material=none".into()));
    let e = set("", &["material=granite"]).unwrap_err();
    assert!(
        e.to_string().contains("unknown material \"granite\""),
        "{e}"
    );
}

#[test]
fn override_of_an_unknown_key_lists_the_allowed_keys() {
    let e = set("", &["specimen.widht=40 mm"]).unwrap_err();
    let m = e.to_string();
    assert!(
        m.starts_with("job.toml: key specimen.widht: unknown key; allowed keys here: shape,"),
        "{m}"
    );
    assert!(m.ends_with("(from --set specimen.widht=40 mm)"), "{m}");
    assert_eq!(e.kind(), Some(ErrorKind::UnknownKey));

    let e = set("", &["colour=red"]).unwrap_err();
    assert!(
        e.to_string()
            .contains("key colour: unknown key; allowed top-level keys: seed"),
        "{e}"
    );

    let e = set("", &["minerals.granite.fraction=1"]).unwrap_err();
    assert!(e.to_string().contains("unknown mineral \"granite\""), "{e}");
}

#[test]
fn malformed_overrides() {
    for (o, expect) in [
        ("specimen.width", "expected dotted.key=value"),
        ("=5", "is not a key part"),
        ("specimen..width=5", "is not a key part"),
        ("specimen.wi dth=5", "is not a key part"),
        ("seed.x=1", "key seed is not a table"),
    ] {
        let e = set("seed = 1\n", &[o]).unwrap_err();
        let m = e.to_string();
        assert!(matches!(e, ConfigError::BadOverride { .. }), "{o}: {m}");
        assert!(m.contains(expect), "{o}: {m}");
        assert!(m.starts_with("job.toml: malformed override"), "{m}");
    }
}

#[test]
fn wrong_values_in_overrides_name_the_override() {
    let e = set("", &["test.loading_rate=5 MPa"]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "job.toml: key test.loading_rate: \"5 MPa\" is not a velocity; use m/s, mm/s or mm/min \
         (from --set test.loading_rate=5 MPa)"
    );
    let e = set("", &["numerics.damping=1.5"]).unwrap_err();
    assert!(
        e.to_string().ends_with("(from --set numerics.damping=1.5)"),
        "{e}"
    );
    let e = set("", &["grains.enabled=yes"]).unwrap_err();
    assert!(
        e.to_string()
            .contains("found the string \"yes\", expected a boolean"),
        "{e}"
    );
}

#[test]
fn a_table_can_be_set_inline_and_replaces_the_file_table() {
    let text = "[numerics]\ndamping = 0.3\nskin = 0.2\n";
    let c = set(text, &["numerics={ damping = 0.1 }"]).unwrap();
    assert_eq!(c.numerics.damping, 0.1);
    assert_eq!(c.numerics.skin, 0.5, "the whole table was replaced");
}

#[test]
fn values_that_are_not_toml_keep_their_spaces_trimmed() {
    let c = set("", &["  specimen.load =  my specimen.bin  "]).unwrap();
    assert_eq!(
        c.specimen.load.as_deref(),
        Some(std::path::Path::new("my specimen.bin"))
    );
}
