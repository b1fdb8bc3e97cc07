//! The specimen loader never panics: arbitrary bytes and random corruptions of a valid file give
//! either a specimen that passes the consistency checks or a clear error.

use feldspar_specimen::specimen::*;
use proptest::prelude::*;
use std::sync::OnceLock;

fn valid_file() -> &'static Vec<u8> {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let c = feldspar_config::parse_str(
            "",
            "fuzz",
            &[
                "specimen.width=0.004".into(),
                "specimen.height=0.008".into(),
                "specimen.rmin=0.0003".into(),
                "grains.min_diameter=0.0015".into(),
                "grains.max_diameter=0.002".into(),
            ],
        )
        .unwrap();
        let s = build(&feldspar_lab_free_params(&c)).unwrap();
        let dir = std::env::temp_dir().join(format!("feldspar-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("v.bin");
        s.save(&f).unwrap();
        let b = std::fs::read(&f).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        b
    })
}

/// Specimen parameters for the fuzz specimen without depending on feldspar-lab.
fn feldspar_lab_free_params(c: &feldspar_config::Config) -> SpecimenParams {
    let m = &c.minerals["quartz"];
    SpecimenParams {
        shape: SpecimenShape::Rectangle {
            width: c.specimen.width,
            height: c.specimen.height,
        },
        rmin: c.rmin(),
        rmax_ratio: c.specimen.rmax_ratio,
        installation_stress: c.specimen.installation_stress,
        cloud_porosity: 0.08,
        minerals: vec![
            MineralSpec {
                name: "quartz".into(),
                linear: m.linear,
                bond: m.bond,
                fraction: 0.5,
                grain_diameters: None,
            },
            MineralSpec {
                name: "biotite".into(),
                linear: feldspar_core::LinearMaterial {
                    emod: 23e9,
                    kratio: 3.0,
                    fric: 0.8,
                    density: 2850.0,
                },
                bond: feldspar_core::BondMaterial {
                    pb_emod: 23e9,
                    pb_kratio: 3.0,
                    pb_ten: 40e6,
                    pb_coh: 125e6,
                    pb_fa: 45.0,
                    pb_rmul: 1.0,
                    pb_mcf: 0.2,
                },
                fraction: 0.5,
                grain_diameters: None,
            },
        ],
        joint: JointSpec {
            sj_kn_factor: 0.5,
            sj_ks_factor: 0.8,
            reading: StiffnessReading::B,
            kinematics: feldspar_core::JointKinematics::ContactPoint,
            normal: JointNormal::CrossedEdge,
            between: JointsBetween::Grains,
            sj_ten: 10e6,
            sj_coh: 60e6,
            sj_fa: 40.0,
            sj_fric: 0.8,
            sj_da: 0.0,
            sj_rmul: 1.0,
        },
        grains: Some((c.grains.min_diameter, c.grains.max_diameter)),
        installation_gap: 0.0,
        radii: feldspar_specimen::genesis::RadiusDistribution::Uniform,
        eliminate_floaters: true,
        packing_relaxation: feldspar_specimen::genesis::PackingRelaxation::Fire,
        seed: 3,
        settings: Default::default(),
    }
}

fn try_load(bytes: &[u8]) -> Result<Specimen, SpecimenError> {
    let dir = std::env::temp_dir().join(format!(
        "feldspar-fuzz-load-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("x.bin");
    std::fs::write(&f, bytes).unwrap();
    let r = Specimen::load(&f);
    std::fs::remove_dir_all(&dir).ok();
    r
}

#[test]
fn the_valid_file_loads() {
    let s = try_load(valid_file()).unwrap();
    assert!(s.engine.particles().len() > 10);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let mut b = MAGIC.to_vec();
        b.extend_from_slice(&bytes);
        let _ = try_load(&b);
        let _ = try_load(&bytes);
    }

    #[test]
    fn corrupted_files_never_panic(edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8),
                                   cut in any::<usize>()) {
        let mut b = valid_file().clone();
        for (pos, val) in edits {
            let k = pos % b.len();
            b[k] = val;
        }
        let keep = b.len() - cut % (b.len() / 2);
        b.truncate(keep);
        if let Ok(s) = try_load(&b) {
            // whatever loaded passed the consistency checks: stepping it must not panic either
            let mut e = s.engine;
            let _ = e.cycle(3);
        }
    }
}
