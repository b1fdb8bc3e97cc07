//! Unit parsing: every unit of every kind, bare numbers, errors.

use feldspar_config::parse_str;
use feldspar_config::units::{parse_quantity, QuantityKind as K};

fn q(text: &str, kind: K) -> f64 {
    parse_quantity(text, kind).unwrap_or_else(|e| panic!("{text}: {e}"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1e-300)
}

#[test]
fn lengths() {
    assert_eq!(q("1 m", K::Length), 1.0);
    assert_eq!(q("0.1 mm", K::Length), 1e-4);
    assert_eq!(q("0.1mm", K::Length), 1e-4);
    assert_eq!(q("400 um", K::Length), 4e-4);
    assert_eq!(q("400 µm", K::Length), 4e-4);
    assert_eq!(q("4 cm", K::Length), 0.04);
    assert_eq!(q("  40   mm ", K::Length), 0.04);
    assert_eq!(q("4e1 mm", K::Length), 0.04);
    assert_eq!(q("4E-2 m", K::Length), 0.04);
    assert_eq!(q("0.04", K::Length), 0.04);
    assert_eq!(q("-3 mm", K::Length), -3e-3);
    assert_eq!(q("+3 mm", K::Length), 3e-3);
    assert_eq!(q(".5 mm", K::Length), 5e-4);
}

#[test]
fn stresses() {
    assert_eq!(q("1 Pa", K::Stress), 1.0);
    assert_eq!(q("100 kPa", K::Stress), 1e5);
    assert_eq!(q("0.1 MPa", K::Stress), 1e5);
    assert_eq!(q("60 GPa", K::Stress), 6e10);
    assert_eq!(q("49.5 GPa", K::Stress), 49.5e9);
    assert_eq!(q("inf MPa", K::Stress), f64::INFINITY);
    assert_eq!(q("inf", K::Stress), f64::INFINITY);
}

#[test]
fn velocities_and_strain_rates() {
    assert_eq!(q("0.01 m/s", K::Velocity), 0.01);
    assert_eq!(q("10 mm/s", K::Velocity), 0.01);
    assert!(close(q("0.06 mm/min", K::Velocity), 1e-6));
    assert!(close(q("600 mm/min", K::Velocity), 0.01));
    assert_eq!(q("0.5 1/s", K::StrainRate), 0.5);
    assert_eq!(q("0.5 /s", K::StrainRate), 0.5);
    assert_eq!(q("0.5/s", K::StrainRate), 0.5);
    assert_eq!(q("5e-2 1/s", K::StrainRate), 0.05);
}

#[test]
fn angles_densities_times() {
    assert_eq!(q("50 deg", K::Angle), 50.0);
    assert_eq!(q("50", K::Angle), 50.0);
    assert_eq!(q("40°", K::Angle), 40.0);
    assert_eq!(q("2650 kg/m3", K::Density), 2650.0);
    assert_eq!(q("2.65 g/cm3", K::Density), 2650.0);
    assert_eq!(q("2.65 g/cm^3", K::Density), 2650.0);
    assert_eq!(q("300 s", K::Time), 300.0);
    assert_eq!(q("5 min", K::Time), 300.0);
    assert_eq!(q("0.5 h", K::Time), 1800.0);
    assert_eq!(q("0.7", K::Dimensionless), 0.7);
}

#[test]
fn wrong_units_name_the_kind_and_the_units() {
    let e = parse_quantity("5 MPa", K::Velocity).unwrap_err();
    assert_eq!(e, "\"5 MPa\" is not a velocity; use m/s, mm/s or mm/min");
    let e = parse_quantity("5 mm/s", K::Length).unwrap_err();
    assert_eq!(e, "\"5 mm/s\" is not a length; use m, mm, um or cm");
    let e = parse_quantity("5 mpa", K::Stress).unwrap_err();
    assert_eq!(e, "\"5 mpa\" is not a stress; use Pa, kPa, MPa or GPa");
    let e = parse_quantity("1 rad", K::Angle).unwrap_err();
    assert_eq!(e, "\"1 rad\" is not an angle; use deg");
    let e = parse_quantity("1 kg", K::Density).unwrap_err();
    assert!(e.contains("kg/m3 or g/cm3"), "{e}");
    let e = parse_quantity("1 day", K::Time).unwrap_err();
    assert!(e.contains("s, min or h"), "{e}");
    let e = parse_quantity("0.5 mm", K::Dimensionless).unwrap_err();
    assert!(e.contains("is not a plain number"), "{e}");
    let e = parse_quantity("1 s", K::StrainRate).unwrap_err();
    assert!(e.contains("1/s or /s"), "{e}");
}

#[test]
fn malformed_numbers() {
    for text in [
        "", "mm", " mm", ".", ". mm", "e5 mm", "1.2.3 mm", "--1 mm", "nan", "nan mm",
    ] {
        assert!(parse_quantity(text, K::Length).is_err(), "{text:?} parsed");
    }
    let e = parse_quantity("mm", K::Length).unwrap_err();
    assert!(e.contains("is not a length"), "{e}");
}

#[test]
fn units_in_a_job_file() {
    let c = parse_str(
        "[specimen]\nrmin = \"100 um\"\nwidth = 0.05\nheight = 100\n\
         [test]\nloading_rate = \"0.06 mm/min\"\n[minerals.quartz]\npb_fa = \"51 deg\"\n\
         density = \"2.6 g/cm3\"\n[output]\ncheckpoint_interval = \"2 min\"\n",
        "u.toml",
        &[],
    )
    .unwrap();
    assert_eq!(c.rmin(), 1e-4);
    assert_eq!(c.specimen.width, 0.05);
    assert_eq!(c.specimen.height, 100.0, "an integer is SI too");
    assert!(close(c.platen_velocity(), 1e-6));
    assert_eq!(c.minerals["quartz"].bond.pb_fa, 51.0);
    assert_eq!(c.minerals["quartz"].linear.density, 2600.0);
    assert_eq!(c.output.checkpoint_interval, 120.0);
}

#[test]
fn a_wrong_unit_in_a_file_names_file_key_units_and_line() {
    let e = parse_str(
        "seed = 3\n\n[test]\nloading_rate = \"5 MPa\"\n",
        "jobs/ucs.toml",
        &[],
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "jobs/ucs.toml: key test.loading_rate: \"5 MPa\" is not a velocity; use m/s, mm/s or \
         mm/min (line 4, column 16)"
    );
}
