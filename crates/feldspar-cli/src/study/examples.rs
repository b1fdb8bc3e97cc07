//! Built-in study files (`feldspar study example [NAME]`, `feldspar study example:NAME`).

/// The studies: (name, one-line description, TOML text).
static STUDIES: [(&str, &str, &str); 3] = [
    (
        "alashan-grain-size",
        "grain-size series A-E of Alashan granite, paper resolution, 4 seeds, UCS + BTS (40 long runs)",
        include_str!("examples/alashan-grain-size.toml"),
    ),
    (
        "alashan-grain-size-quick",
        "series D and E at rmin 0.3 mm, 4 seeds, UCS + BTS: a small version (its header says what it gives up)",
        include_str!("examples/alashan-grain-size-quick.toml"),
    ),
    (
        "alashan-envelope",
        "failure envelope: UCS and biaxial tests at sigma_3 = 5, 10, 20 MPa, quick resolution (Mohr-Coulomb c, phi; Hoek-Brown m_i)",
        include_str!("examples/alashan-envelope.toml"),
    ),
];

/// The built-in studies: (name, one-line description, TOML text).
pub fn studies() -> &'static [(&'static str, &'static str, &'static str)] {
    &STUDIES
}

/// The text of built-in study `name`.
pub fn study_example(name: &str) -> Option<&'static str> {
    STUDIES
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, _, t)| *t)
}

/// The names of the built-in studies.
pub fn names() -> Vec<&'static str> {
    STUDIES.iter().map(|(n, _, _)| *n).collect()
}
