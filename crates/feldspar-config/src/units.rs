//! Quantities with units.
//!
//! In a job file every physical quantity is either a TOML number, taken in SI units (angles: in
//! degrees), or a string `"<number> <unit>"` (the space is optional), e.g. `"0.1 mm"`, `"60GPa"`,
//! `"0.06 mm/min"`. [`parse_quantity`] turns such a string into the SI value.
//!
//! Decimal prefixes are applied by shifting the decimal exponent of the number as written, so
//! `"0.1 mm"` gives exactly the `f64` nearest to 1e-4 (not `0.1 * 0.001`).

use std::fmt;

/// The physical kind of a quantity: which units a value of that kind may carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QuantityKind {
    /// Length, SI unit m; also mm, um (µm), cm.
    Length,
    /// Stress, pressure or modulus, SI unit Pa; also kPa, MPa, GPa.
    Stress,
    /// Velocity, SI unit m/s; also mm/s, mm/min.
    Velocity,
    /// Strain rate, SI unit 1/s; also written /s.
    StrainRate,
    /// Angle, stored in degrees as PFC does; unit deg (a bare number is degrees).
    Angle,
    /// Density, SI unit kg/m3; also g/cm3.
    Density,
    /// Time, SI unit s; also min, h.
    Time,
    /// A plain number without unit (ratios, factors, coefficients).
    Dimensionless,
}

/// How a unit converts to the stored unit: `value * 10^pow10 * num / den`.
#[derive(Debug, Clone, Copy)]
struct Scale {
    pow10: i32,
    num: f64,
    den: f64,
}

const fn p10(pow10: i32) -> Scale {
    Scale {
        pow10,
        num: 1.0,
        den: 1.0,
    }
}

const LENGTH: &[(&str, Scale)] = &[
    ("m", p10(0)),
    ("mm", p10(-3)),
    ("um", p10(-6)),
    ("µm", p10(-6)),
    ("μm", p10(-6)),
    ("cm", p10(-2)),
];
const STRESS: &[(&str, Scale)] = &[
    ("Pa", p10(0)),
    ("kPa", p10(3)),
    ("MPa", p10(6)),
    ("GPa", p10(9)),
];
const VELOCITY: &[(&str, Scale)] = &[
    ("m/s", p10(0)),
    ("mm/s", p10(-3)),
    (
        "mm/min",
        Scale {
            pow10: -3,
            num: 1.0,
            den: 60.0,
        },
    ),
];
const STRAIN_RATE: &[(&str, Scale)] = &[("1/s", p10(0)), ("/s", p10(0)), ("s^-1", p10(0))];
const ANGLE: &[(&str, Scale)] = &[("deg", p10(0)), ("°", p10(0))];
const DENSITY: &[(&str, Scale)] = &[
    ("kg/m3", p10(0)),
    ("kg/m^3", p10(0)),
    ("kg/m³", p10(0)),
    ("g/cm3", p10(3)),
    ("g/cm^3", p10(3)),
    ("g/cm³", p10(3)),
];
const TIME: &[(&str, Scale)] = &[
    ("s", p10(0)),
    (
        "min",
        Scale {
            pow10: 0,
            num: 60.0,
            den: 1.0,
        },
    ),
    (
        "h",
        Scale {
            pow10: 0,
            num: 3600.0,
            den: 1.0,
        },
    ),
];

impl QuantityKind {
    /// Every kind, in the order the key reference lists them.
    pub const ALL: [QuantityKind; 8] = [
        QuantityKind::Length,
        QuantityKind::Stress,
        QuantityKind::Velocity,
        QuantityKind::StrainRate,
        QuantityKind::Angle,
        QuantityKind::Density,
        QuantityKind::Time,
        QuantityKind::Dimensionless,
    ];

    /// Every unit string [`parse_quantity`] accepts for this kind, aliases included
    /// (`"um"`, `"µm"`, ...); empty for a plain number.
    pub fn accepted_units(self) -> Vec<&'static str> {
        self.table().iter().map(|(name, _)| *name).collect()
    }

    /// The name used in messages, with its article ("a length", "an angle").
    pub fn description(self) -> &'static str {
        match self {
            QuantityKind::Length => "a length",
            QuantityKind::Stress => "a stress",
            QuantityKind::Velocity => "a velocity",
            QuantityKind::StrainRate => "a strain rate",
            QuantityKind::Angle => "an angle",
            QuantityKind::Density => "a density",
            QuantityKind::Time => "a time",
            QuantityKind::Dimensionless => "a plain number",
        }
    }

    /// The unit of a bare number of this kind (SI, except degrees for angles); "" if none.
    pub fn base_unit(self) -> &'static str {
        match self {
            QuantityKind::Length => "m",
            QuantityKind::Stress => "Pa",
            QuantityKind::Velocity => "m/s",
            QuantityKind::StrainRate => "1/s",
            QuantityKind::Angle => "deg",
            QuantityKind::Density => "kg/m3",
            QuantityKind::Time => "s",
            QuantityKind::Dimensionless => "",
        }
    }

    /// The units a user is told about in messages (aliases such as `µm` are accepted too).
    pub fn listed_units(self) -> &'static [&'static str] {
        match self {
            QuantityKind::Length => &["m", "mm", "um", "cm"],
            QuantityKind::Stress => &["Pa", "kPa", "MPa", "GPa"],
            QuantityKind::Velocity => &["m/s", "mm/s", "mm/min"],
            QuantityKind::StrainRate => &["1/s", "/s"],
            QuantityKind::Angle => &["deg"],
            QuantityKind::Density => &["kg/m3", "g/cm3"],
            QuantityKind::Time => &["s", "min", "h"],
            QuantityKind::Dimensionless => &[],
        }
    }

    /// An example string of this kind, for messages.
    pub fn example(self) -> &'static str {
        match self {
            QuantityKind::Length => "40 mm",
            QuantityKind::Stress => "60 GPa",
            QuantityKind::Velocity => "0.01 m/s",
            QuantityKind::StrainRate => "0.5 1/s",
            QuantityKind::Angle => "50 deg",
            QuantityKind::Density => "2650 kg/m3",
            QuantityKind::Time => "5 min",
            QuantityKind::Dimensionless => "0.5",
        }
    }

    fn table(self) -> &'static [(&'static str, Scale)] {
        match self {
            QuantityKind::Length => LENGTH,
            QuantityKind::Stress => STRESS,
            QuantityKind::Velocity => VELOCITY,
            QuantityKind::StrainRate => STRAIN_RATE,
            QuantityKind::Angle => ANGLE,
            QuantityKind::Density => DENSITY,
            QuantityKind::Time => TIME,
            QuantityKind::Dimensionless => &[],
        }
    }

    /// "m, mm, um or cm".
    pub fn unit_list(self) -> String {
        or_list(self.listed_units().iter().copied())
    }
}

impl fmt::Display for QuantityKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.description())
    }
}

/// Joins items as "a, b or c".
pub(crate) fn or_list<'a>(items: impl IntoIterator<Item = &'a str>) -> String {
    let items: Vec<&str> = items.into_iter().collect();
    match items.len() {
        0 => String::new(),
        1 => items[0].to_string(),
        n => format!("{} or {}", items[..n - 1].join(", "), items[n - 1]),
    }
}

/// Splits `text` (already trimmed) into the leading number and the rest.
/// The number is `[+-]` then `inf`/`infinity` or digits with an optional `.` and exponent.
fn split_number(text: &str) -> (&str, &str) {
    let bytes = text.as_bytes();
    let mut i = 0;
    if i < bytes.len() && (bytes[i] == b'+' || bytes[i] == b'-') {
        i += 1;
    }
    let rest = &text[i..];
    for word in ["infinity", "inf"] {
        if rest.len() >= word.len()
            && rest.is_char_boundary(word.len())
            && rest[..word.len()].eq_ignore_ascii_case(word)
        {
            let end = i + word.len();
            return (&text[..end], &text[end..]);
        }
    }
    while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.') {
        i += 1;
    }
    if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
        let mut j = i + 1;
        if j < bytes.len() && (bytes[j] == b'+' || bytes[j] == b'-') {
            j += 1;
        }
        if j < bytes.len() && bytes[j].is_ascii_digit() {
            while j < bytes.len() && bytes[j].is_ascii_digit() {
                j += 1;
            }
            i = j;
        }
    }
    (&text[..i], &text[i..])
}

/// Parses a decimal number and scales it by `10^pow10` exactly (by shifting its exponent).
fn parse_scaled(number: &str, pow10: i32) -> Option<f64> {
    if number.is_empty() {
        return None;
    }
    let lower = number.to_ascii_lowercase();
    let unsigned = lower.trim_start_matches(['+', '-']);
    if unsigned.starts_with("inf") {
        return number.parse::<f64>().ok();
    }
    if !unsigned.bytes().any(|b| b.is_ascii_digit()) {
        return None;
    }
    if pow10 == 0 {
        return number.parse::<f64>().ok();
    }
    let (mantissa, exponent) = match lower.find('e') {
        Some(k) => (&lower[..k], lower[k + 1..].parse::<i64>().ok()?),
        None => (lower.as_str(), 0),
    };
    let exponent = exponent.checked_add(i64::from(pow10))?;
    format!("{mantissa}e{exponent}").parse::<f64>().ok()
}

/// Parses a quantity string such as `"0.1 mm"` into the stored unit of `kind` (SI; degrees for
/// angles). A string holding only a number is taken in that stored unit.
///
/// The error is a complete one-line message, e.g.
/// `"5 MPa" is not a velocity; use m/s, mm/s or mm/min`.
pub fn parse_quantity(text: &str, kind: QuantityKind) -> Result<f64, String> {
    let trimmed = text.trim();
    let (number, unit) = split_number(trimmed);
    let unit = unit.trim();
    let scale = if unit.is_empty() {
        p10(0)
    } else {
        match kind.table().iter().find(|(name, _)| *name == unit) {
            Some((_, scale)) => *scale,
            None => {
                return Err(if kind == QuantityKind::Dimensionless {
                    format!("{text:?} is not a plain number; give a number without a unit")
                } else {
                    format!(
                        "{text:?} is not {}; use {}",
                        kind.description(),
                        kind.unit_list()
                    )
                })
            }
        }
    };
    let value = parse_scaled(number, scale.pow10).ok_or_else(|| {
        if kind == QuantityKind::Dimensionless {
            format!("{text:?} is not a number")
        } else {
            format!(
                "{text:?} is not {}: write a number and a unit, e.g. \"{}\" (units: {})",
                kind.description(),
                kind.example(),
                kind.unit_list()
            )
        }
    })?;
    if value.is_nan() {
        return Err(format!("{text:?}: NaN is not allowed"));
    }
    Ok(value * scale.num / scale.den)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split() {
        assert_eq!(split_number("0.1 mm"), ("0.1", " mm"));
        assert_eq!(split_number("5e-3mm"), ("5e-3", "mm"));
        assert_eq!(split_number("5em"), ("5", "em"));
        assert_eq!(split_number("-inf MPa"), ("-inf", " MPa"));
        assert_eq!(split_number("0.5 1/s"), ("0.5", " 1/s"));
        assert_eq!(split_number("abc"), ("", "abc"));
    }

    #[test]
    fn exact_prefixes() {
        assert_eq!(parse_quantity("0.1 mm", QuantityKind::Length), Ok(1e-4));
        assert_eq!(parse_quantity("0.4mm", QuantityKind::Length), Ok(4e-4));
        assert_eq!(parse_quantity("1.5e2 mm", QuantityKind::Length), Ok(0.15));
        assert_eq!(parse_quantity("60 GPa", QuantityKind::Stress), Ok(6e10));
    }
}
