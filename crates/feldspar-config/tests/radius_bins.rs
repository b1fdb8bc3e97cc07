//! `specimen.radius_bins`: PFC `ball distribute ... bin` radii, in multiples of `rmin`.

use feldspar_config::{
    default_config, parse_str, ConfigError, ErrorKind, Location, RadiusBin, Resolution, Shape,
};
use proptest::prelude::*;

const TWO_BINS: &str = "[specimen]\nrmax_ratio = 1.55\nradius_bins = [ \
    { lo = 1.0, hi = 1.2, volume_fraction = 0.6 }, \
    { lo = 1.2, hi = 1.55, volume_fraction = 0.4 } ]\n";

fn bin(lo: f64, hi: f64, volume_fraction: f64) -> RadiusBin {
    RadiusBin {
        lo,
        hi,
        volume_fraction,
    }
}

fn err(text: &str) -> ConfigError {
    parse_str(text, "jobs/bins.toml", &[]).unwrap_err()
}

/// A `[specimen]` table with the given `radius_bins` value.
fn bins(value: &str) -> String {
    format!("[specimen]\nradius_bins = {value}\n")
}

#[test]
fn bins_parse_and_resolve() {
    let c = parse_str(TWO_BINS, "bins.toml", &[]).unwrap();
    assert_eq!(
        c.specimen.radius_bins,
        [bin(1.0, 1.2, 0.6), bin(1.2, 1.55, 0.4)]
    );
    assert_eq!(c.specimen.rmax_ratio, 1.55);
    // multiples of rmin: the resolution preset scales rmin, the bins stay as written
    let paper = parse_str(TWO_BINS, "bins.toml", &["specimen.resolution=paper".into()]).unwrap();
    assert_eq!(paper.specimen.resolution, Resolution::Paper);
    assert_eq!(paper.rmin(), 0.1e-3);
    assert_eq!(paper.specimen.radius_bins, c.specimen.radius_bins);
    // everything else is the default
    let mut back = c.clone();
    back.specimen.radius_bins.clear();
    assert_eq!(back, default_config());
}

#[test]
fn bins_as_an_array_of_tables_or_an_override() {
    let text = "[specimen]\nshape = \"disk\"\n\n[[specimen.radius_bins]]\nlo = 1\nhi = 1\n\
        volume_fraction = 0.25\n\n[[specimen.radius_bins]]\nlo = 1.0\nhi = 1.55\n\
        volume_fraction = 0.75\n\n[test]\nkind = \"bts\"\n";
    let c = parse_str(text, "aot.toml", &[]).unwrap();
    assert_eq!(c.specimen.shape, Shape::Disk);
    assert_eq!(
        c.specimen.radius_bins,
        [bin(1.0, 1.0, 0.25), bin(1.0, 1.55, 0.75)]
    );
    let c = parse_str(
        "",
        "job.toml",
        &["specimen.radius_bins=[{lo=1, hi=1.3, volume_fraction=1}]".into()],
    )
    .unwrap();
    assert_eq!(c.specimen.radius_bins, [bin(1.0, 1.3, 1.0)]);
    // an override of rmax_ratio below the bins is caught
    let e = parse_str(TWO_BINS, "job.toml", &["specimen.rmax_ratio=1.5".into()]).unwrap_err();
    assert_eq!(e.key(), Some("specimen.radius_bins[1].hi"));
}

#[test]
fn no_bins_or_empty_bins_is_uniform() {
    assert!(default_config().specimen.radius_bins.is_empty());
    let c = parse_str(&bins("[]"), "x", &[]).unwrap();
    assert!(c.specimen.radius_bins.is_empty());
    assert_eq!(c, default_config());
    // empty bins are fine on a lattice too
    parse_str(&bins("[]"), "x", &["specimen.shape=lattice".into()]).unwrap();
}

#[test]
fn bins_round_trip_through_the_written_form() {
    let c = parse_str(TWO_BINS, "bins.toml", &[]).unwrap();
    let text = c.to_toml_string();
    assert!(
        text.contains(
            "radius_bins = [{ lo = 1.0, hi = 1.2, volume_fraction = 0.6 }, \
             { lo = 1.2, hi = 1.55, volume_fraction = 0.4 }]"
        ),
        "{text}"
    );
    let again = parse_str(&text, "written.toml", &[]).unwrap();
    assert_eq!(c, again);
    assert_eq!(text, again.to_toml_string());
    // without bins the key is not written
    assert!(!default_config().to_toml_string().contains("radius_bins"));
}

#[test]
fn bad_values_name_the_key_and_the_allowed_range() {
    let cases: &[(&str, &str, ErrorKind, &str)] = &[
        (
            "[{ lo = 0.9, hi = 1.2, volume_fraction = 1 }]",
            "specimen.radius_bins[0].lo",
            ErrorKind::OutOfRange,
            "0.9 is out of range: must be in [1, 1.55] (a multiple of specimen.rmin",
        ),
        (
            "[{ lo = 1.6, hi = 1.6, volume_fraction = 1 }]",
            "specimen.radius_bins[0].lo",
            ErrorKind::OutOfRange,
            "1.6 is out of range: must be in [1, 1.55]",
        ),
        (
            "[{ lo = 1.0, hi = 1.2, volume_fraction = 0.5 }, { lo = 1.3, hi = 1.2, volume_fraction = 0.5 }]",
            "specimen.radius_bins[1].hi",
            ErrorKind::OutOfRange,
            "1.2 is out of range: must be in [1.3, 1.55] (a multiple of specimen.rmin, from this \
             bin's lo to specimen.rmax_ratio = 1.55)",
        ),
        (
            "[{ lo = 1.0, hi = 1.56, volume_fraction = 1 }]",
            "specimen.radius_bins[0].hi",
            ErrorKind::OutOfRange,
            "1.56 is out of range: must be in [1, 1.55]",
        ),
        (
            "[{ lo = 1.0, hi = inf, volume_fraction = 1 }]",
            "specimen.radius_bins[0].hi",
            ErrorKind::OutOfRange,
            "inf is out of range",
        ),
        (
            "[{ lo = 1.0, hi = 1.2, volume_fraction = 0 }, { lo = 1.2, hi = 1.5, volume_fraction = 1 }]",
            "specimen.radius_bins[0].volume_fraction",
            ErrorKind::OutOfRange,
            "0 is out of range: must be in (0, 1]",
        ),
        (
            "[{ lo = 1.0, hi = 1.2, volume_fraction = 1.5 }]",
            "specimen.radius_bins[0].volume_fraction",
            ErrorKind::OutOfRange,
            "1.5 is out of range: must be in (0, 1]",
        ),
        (
            "[{ lo = 1.0, hi = 1.2, volume_fraction = 0.5 }, { lo = 1.2, hi = 1.5, volume_fraction = 0.4 }]",
            "specimen.radius_bins",
            ErrorKind::OutOfRange,
            "the volume fractions of the radius bins sum to 0.9, not 1 (within 1e-6): 0.5 + 0.4",
        ),
        (
            "[{ lo = 1.0, volume_fraction = 1 }]",
            "specimen.radius_bins[0].hi",
            ErrorKind::Missing,
            "missing value; each radius bin needs lo, hi and volume_fraction",
        ),
        (
            "[{ lo = 1.0, hi = 1.2, fraction = 1 }]",
            "specimen.radius_bins[0].fraction",
            ErrorKind::UnknownKey,
            "unknown key; allowed keys here: lo, hi or volume_fraction",
        ),
        (
            "[{ lo = \"1 mm\", hi = 1.2, volume_fraction = 1 }]",
            "specimen.radius_bins[0].lo",
            ErrorKind::InvalidValue,
            "",
        ),
        (
            "[{ lo = 1.0, hi = true, volume_fraction = 1 }]",
            "specimen.radius_bins[0].hi",
            ErrorKind::WrongType,
            "found the boolean true, expected a plain number",
        ),
        (
            "{ lo = 1.0, hi = 1.2, volume_fraction = 1 }",
            "specimen.radius_bins",
            ErrorKind::WrongType,
            "found a table, expected an array of bins such as [{ lo = 1.0",
        ),
        (
            "[1.0, 1.2]",
            "specimen.radius_bins[0]",
            ErrorKind::WrongType,
            "found the float 1, expected a table { lo = ..., hi = ..., volume_fraction = ... }",
        ),
    ];
    for (value, key, kind, message) in cases {
        let e = err(&bins(value));
        let m = e.to_string();
        assert_eq!(e.key(), Some(*key), "{value}: {m}");
        assert_eq!(e.kind(), Some(*kind), "{value}: {m}");
        assert!(
            m.starts_with(&format!("jobs/bins.toml: key {key}: ")),
            "{m}"
        );
        assert!(
            m.contains(message),
            "{value}:\n  {m}\n  expected: {message}"
        );
        assert!(!m.contains('\n'), "{m}");
        assert!(
            matches!(e.location(), Location::File { line: 2, .. }),
            "{value}: {m}"
        );
    }
}

#[test]
fn fractions_within_1e6_are_fine() {
    parse_str(
        &bins("[{ lo = 1, hi = 1.2, volume_fraction = 0.6 }, { lo = 1.2, hi = 1.55, volume_fraction = 0.4000005 }]"),
        "x",
        &[],
    )
    .unwrap();
}

#[test]
fn errors_point_at_the_bin() {
    let text =
        "[specimen]\n\n[[specimen.radius_bins]]\nlo = 1\nhi = 1.2\nvolume_fraction = 0.5\n\n\
        [[specimen.radius_bins]]\nlo = 1.2\nhi = 1.7\nvolume_fraction = 0.5\n";
    let e = err(text);
    assert_eq!(
        e.to_string(),
        "jobs/bins.toml: key specimen.radius_bins[1].hi: 1.7 is out of range: must be in \
         [1.2, 1.55] (a multiple of specimen.rmin, from this bin's lo to specimen.rmax_ratio = \
         1.55) (line 10, column 6)"
    );
    // a missing key points at its bin's table
    let text =
        "[specimen]\n\n[[specimen.radius_bins]]\nlo = 1\nhi = 1.2\nvolume_fraction = 0.5\n\n\
        [[specimen.radius_bins]]\nlo = 1.2\nhi = 1.5\n";
    let e = err(text);
    assert_eq!(e.key(), Some("specimen.radius_bins[1].volume_fraction"));
    assert_eq!(e.kind(), Some(ErrorKind::Missing));
    assert!(
        matches!(e.location(), Location::File { line: 8 | 9, .. }),
        "{e}"
    );
}

#[test]
fn no_bins_on_a_lattice() {
    let e = err("[specimen]\nshape = \"lattice\"\nradius_bins = [{ lo = 1, hi = 1, volume_fraction = 1 }]\n");
    assert_eq!(e.key(), Some("specimen.radius_bins"));
    assert_eq!(e.kind(), Some(ErrorKind::Conflict));
    assert!(
        e.to_string()
            .contains("a lattice has equal radii rmin, so radius_bins must be absent or empty"),
        "{e}"
    );
    assert_eq!(
        e.location(),
        &Location::File {
            line: 3,
            column: 15
        }
    );
}

#[test]
fn validate_checks_bins_set_in_code() {
    let mut c = default_config();
    c.specimen.radius_bins = vec![bin(1.0, 1.55, 1.0)];
    c.validate().unwrap();
    c.specimen.radius_bins = vec![bin(1.0, f64::NAN, 1.0)];
    assert_eq!(
        c.validate().unwrap_err().key(),
        Some("specimen.radius_bins[0].hi")
    );
    c.specimen.radius_bins = vec![bin(1.0, 1.2, f64::NAN)];
    assert_eq!(
        c.validate().unwrap_err().key(),
        Some("specimen.radius_bins[0].volume_fraction")
    );
    c.specimen.radius_bins = vec![bin(1.0, 1.0, 1.0)];
    c.specimen.shape = Shape::Lattice;
    c.specimen.rmax_ratio = 1.0;
    assert_eq!(
        c.validate().unwrap_err().key(),
        Some("specimen.radius_bins")
    );
}

proptest! {
    /// Any numbers (or none) in any number of bins: Ok or a one-line error about a bin key,
    /// never a panic; whatever loads round-trips.
    #[test]
    fn any_bins_never_panic(
        raw in prop::collection::vec(
            (
                prop::option::of(-2.0f64..3.0),
                prop::option::of(-2.0f64..3.0),
                prop::option::of(-0.5f64..1.5),
            ),
            0..5,
        ),
        rmax in 0.5f64..2.0,
    ) {
        let items: Vec<String> = raw
            .iter()
            .map(|(lo, hi, f)| {
                let mut keys = Vec::new();
                if let Some(x) = lo { keys.push(format!("lo = {x:?}")); }
                if let Some(x) = hi { keys.push(format!("hi = {x:?}")); }
                if let Some(x) = f { keys.push(format!("volume_fraction = {x:?}")); }
                format!("{{ {} }}", keys.join(", "))
            })
            .collect();
        let text = format!(
            "[specimen]\nrmax_ratio = {rmax:?}\nradius_bins = [{}]\n",
            items.join(", ")
        );
        match parse_str(&text, "fuzz.toml", &[]) {
            Ok(c) => {
                let again = parse_str(&c.to_toml_string(), "w.toml", &[]).unwrap();
                prop_assert_eq!(c, again);
            }
            Err(e) => {
                let m = e.to_string();
                prop_assert!(!m.contains('\n'), "{}", m);
                let key = e.key().unwrap_or_default();
                prop_assert!(
                    key.starts_with("specimen.radius_bins") || key == "specimen.rmax_ratio",
                    "{}", m
                );
            }
        }
    }
}
