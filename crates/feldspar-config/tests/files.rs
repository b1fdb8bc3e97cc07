//! The job files under tests/configs: every good file loads (and round-trips); every bad file
//! fails with the message its first line announces (`# expect: <substring>`), naming the file.

use std::fs;
use std::path::{Path, PathBuf};

use feldspar_config::{examples, load, parse_str};

fn dir(kind: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/configs")
        .join(kind)
}

fn toml_files(kind: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = fs::read_dir(dir(kind))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn good_files_load_and_round_trip() {
    let files = toml_files("good");
    assert!(files.len() >= 10, "expected at least 10 good files");
    for path in files {
        let config = load(&path, &[]).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let text = config.to_toml_string();
        let again = parse_str(&text, "written.toml", &[]).unwrap_or_else(|e| {
            panic!(
                "{}: written form does not load: {e}\n{text}",
                path.display()
            )
        });
        assert_eq!(config, again, "{}: round trip differs", path.display());
    }
}

#[test]
fn bad_files_fail_with_the_expected_message() {
    let files = toml_files("bad");
    assert!(files.len() >= 12, "expected at least 12 bad files");
    for path in files {
        let text = fs::read_to_string(&path).unwrap();
        let first = text.lines().next().unwrap_or_default();
        let expect = first
            .strip_prefix("# expect: ")
            .unwrap_or_else(|| panic!("{}: first line must be `# expect: ...`", path.display()))
            .trim();
        match load(&path, &[]) {
            Ok(_) => panic!(
                "{}: loaded, expected an error with {expect:?}",
                path.display()
            ),
            Err(e) => {
                let message = e.to_string();
                assert!(
                    message.contains(expect),
                    "{}:\n  message: {message}\n  expected to contain: {expect}",
                    path.display()
                );
                let name = path.file_name().unwrap().to_str().unwrap();
                assert!(message.contains(name), "{message}: does not name the file");
                assert!(!message.contains('\n'), "{message}: more than one line");
            }
        }
    }
}

#[test]
fn every_example_is_written_out_as_a_good_file() {
    let names: Vec<&str> = examples().iter().map(|e| e.0).collect();
    for required in ["alashan-ucs", "alashan-bts", "lattice-ucs"] {
        assert!(names.contains(&required), "missing example {required}");
    }
    for (name, description, text) in examples() {
        assert!(!description.is_empty() && !description.contains('\n'));
        let path = dir("good").join(format!("example-{name}.toml"));
        let file = fs::read_to_string(&path)
            .unwrap_or_else(|_| panic!("{} is missing: copy the example there", path.display()));
        assert_eq!(
            &file,
            text,
            "{} differs from the built-in example",
            path.display()
        );
        let comments = text.lines().filter(|l| l.contains('#')).count();
        assert!(comments >= 5, "example {name} is not commented enough");
    }
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let e = load(Path::new("no/such/job.toml"), &[]).unwrap_err();
    let message = e.to_string();
    assert!(
        message.starts_with("no/such/job.toml: cannot read the job file"),
        "{message}"
    );
}
