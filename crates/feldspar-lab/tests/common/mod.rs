//! Shared set-up of the lab tests.

/// The `lattice-ucs` example at a fifth of its size (8 x 16 mm at rmin 0.2 mm, 20 disks
/// across) loaded 20x faster to 4e-4 axial strain, with the overrides `extra` on top.
pub fn small_lattice(extra: &[String]) -> feldspar_config::Config {
    let (_, _, text) = *feldspar_config::examples()
        .iter()
        .find(|(n, _, _)| *n == "lattice-ucs")
        .unwrap();
    let mut sets = vec![
        "specimen.width=8 mm".to_string(),
        "specimen.height=16 mm".to_string(),
        "specimen.rmin=0.2 mm".to_string(),
        "test.max_strain=4e-4".to_string(),
        "test.strain_rate=1.0".to_string(),
    ];
    sets.extend_from_slice(extra);
    feldspar_config::parse_str(text, "lattice-ucs", &sets).unwrap()
}
