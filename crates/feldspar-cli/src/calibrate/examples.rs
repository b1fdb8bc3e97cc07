//! Built-in calibration files (`feldspar calibrate example [NAME]`, `example:NAME`).

/// The calibrations: (name, one-line description, TOML text).
static CALIBRATIONS: [(&str, &str, &str); 1] = [(
    "alashan-calibrate",
    "Table 1 of the Alashan study to the laboratory E, nu, UCS and BTS, quick resolution, 2 seeds (about an hour on 2 cores)",
    include_str!("examples/alashan-calibrate.toml"),
)];

/// The built-in calibrations: (name, one-line description, TOML text).
pub fn calibrations() -> &'static [(&'static str, &'static str, &'static str)] {
    &CALIBRATIONS
}

/// The text of built-in calibration `name`.
pub fn example(name: &str) -> Option<&'static str> {
    CALIBRATIONS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, _, t)| *t)
}

/// The names of the built-in calibrations.
pub fn names() -> Vec<&'static str> {
    CALIBRATIONS.iter().map(|(n, _, _)| *n).collect()
}
