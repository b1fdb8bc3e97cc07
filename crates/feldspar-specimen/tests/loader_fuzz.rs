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
        let s = build(&feldspar_config::specimen_params(&c)).unwrap();
        let dir = std::env::temp_dir().join(format!("feldspar-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("v.bin");
        s.save(&f).unwrap();
        let b = std::fs::read(&f).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        b
    })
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
