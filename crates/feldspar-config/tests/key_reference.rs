//! docs/job-keys.md is the generated key reference, byte for byte: after a change to the job
//! file's schema, defaults, ranges or descriptions, regenerate it with
//! `FELDSPAR_BLESS=1 cargo test -p feldspar-config --test key_reference` (or
//! `feldspar keys > docs/job-keys.md`) and commit it.

use std::path::PathBuf;

const REGENERATE: &str = "FELDSPAR_BLESS=1 cargo test -p feldspar-config --test key_reference";

fn page() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/job-keys.md")
}

#[test]
fn docs_job_keys_is_the_generated_reference() {
    let generated = feldspar_config::key_reference();
    let path = page();
    if std::env::var_os("FELDSPAR_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &generated).unwrap();
        return;
    }
    let on_disk = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}; write it with `{REGENERATE}`", path.display()));
    if on_disk != generated {
        let line = on_disk
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .map_or(
                on_disk.lines().count().min(generated.lines().count()),
                |i| i,
            )
            + 1;
        panic!(
            "{} differs from the generated key reference from line {line} on: the job-file \
             schema, defaults, ranges or descriptions changed. Regenerate it with `{REGENERATE}` \
             (or `feldspar keys > docs/job-keys.md`) and commit it",
            path.display()
        );
    }
}
