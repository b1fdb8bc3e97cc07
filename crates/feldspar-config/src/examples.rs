//! Commented example job files, shipped in the binary.

/// The examples: (name, one-line description, TOML text).
static EXAMPLES: [(&str, &str, &str); 7] = [
    (
        "alashan-ucs",
        "UCS of Alashan granite, grain-based model, quick resolution; every key spelled out",
        include_str!("examples/alashan-ucs.toml"),
    ),
    (
        "alashan-bts",
        "Brazilian test of a 40 mm Alashan granite disk, grain-based model",
        include_str!("examples/alashan-bts.toml"),
    ),
    (
        "alashan-biaxial",
        "biaxial (confined) compression of Alashan granite at sigma_3 = 10 MPa, quick resolution",
        include_str!("examples/alashan-biaxial.toml"),
    ),
    (
        "alashan-tension",
        "direct tension of Alashan granite between particle grips, quick resolution",
        include_str!("examples/alashan-tension.toml"),
    ),
    (
        "lattice-ucs",
        "verification: triangular lattice, one mineral, unbreakable bonds, no grains",
        include_str!("examples/lattice-ucs.toml"),
    ),
    (
        "alashan-ucs-paper",
        "UCS of Alashan granite at the study's resolution (rmin = 0.1 mm, ~55,560 disks)",
        include_str!("examples/alashan-ucs-paper.toml"),
    ),
    (
        "grain-series-a",
        "UCS of the study's finest grain-size series A (mean grain 1.0 mm), paper resolution",
        include_str!("examples/grain-series-a.toml"),
    ),
];

/// Commented example job files: (name, one-line description, TOML text). Each teaches the keys
/// it uses; `"alashan-ucs"` spells out every key with its default.
pub fn examples() -> &'static [(&'static str, &'static str, &'static str)] {
    &EXAMPLES
}
