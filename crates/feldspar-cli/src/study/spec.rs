//! The study file: parsing, validation and the plan of runs it stands for.
//!
//! A study file is TOML (see `docs/studies.md`):
//!
//! ```toml
//! name = "pb-ten"
//! tests = ["ucs", "bts"]
//! seeds = [1, 2]                        # or realizations = 2 (seeds 1..=2)
//! set = { "specimen.resolution" = "quick" }   # for every run
//!
//! [base]                                # one job per test
//! ucs = "example:alashan-ucs"           # a built-in example, or a path relative to this file
//! bts = "bts.toml"
//!
//! [[case]]
//! name = "A"
//! set = { "grains.preset" = "A" }       # overrides exactly as `--set` takes them
//!
//! [grid]                                # the cartesian product, crossed with the cases
//! "minerals.quartz.pb_ten" = ["100 MPa", "150 MPa"]
//! ```
//!
//! [`load`] resolves every run's configuration (base job, the study's `set`, the case's
//! overrides, the seed) with `feldspar_config`, so that a bad key or value anywhere is reported
//! before any run starts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feldspar_config::{Config, TestKind};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use toml::Spanned;

use crate::error::CliError;

/// The prefix of a built-in base job or study: `example:NAME`.
pub const EXAMPLE_PREFIX: &str = "example:";

/// The tests a study may run, in the order they are listed by default: every test kind of
/// feldspar-lab but `"none"` ([`TestKind::name`]).
pub const TESTS: [&str; 4] = ["ucs", "bts", "biaxial", "tension"];

/// [`TESTS`] for messages: `"ucs", "bts", "biaxial", "tension"`.
fn tests_list() -> String {
    TESTS
        .iter()
        .map(|t| format!("{t:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Characters allowed in a case name (they become part of a folder name).
const NAME_CHARS: &str = "letters, digits, '.', '_' and '-'";

/// A validated study: what to run and how to show it.
#[derive(Debug, Clone)]
pub struct Study {
    /// The study's name (`name`, default the file's stem).
    pub name: String,
    /// Free text (`description`).
    pub description: String,
    /// Where the study came from: the path as given, or `example:NAME`.
    pub source: String,
    /// The study file's text.
    pub text: String,
    /// The tests, in order ("ucs", "bts").
    pub tests: Vec<String>,
    /// The base job of each test, as written in the study file.
    pub bases: Vec<(String, String)>,
    /// The keys that differ between cases, in order of first appearance.
    pub varied: Vec<String>,
    /// The cases, in order.
    pub cases: Vec<Case>,
    /// Published values to show beside the results.
    pub reference: Option<Reference>,
    /// Every run, in order: cases, then tests, then seeds.
    pub runs: Vec<PlannedRun>,
}

/// One case: a name and its overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// The case's name (from `[[case]]`, or generated from the grid point).
    pub name: String,
    /// The value of each varied key as the study gives it (TOML text), "" where the case
    /// leaves the key at the base job's value.
    pub values: Vec<String>,
    /// The overrides `key=value` of this case (the study's `set` not included).
    pub overrides: Vec<String>,
}

/// Published values (`[reference]`): per case name, a mean UCS and BTS in MPa.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// Where the values come from.
    #[serde(default)]
    pub source: String,
    /// Mean UCS per case, MPa.
    #[serde(default)]
    pub ucs_mpa: BTreeMap<String, f64>,
    /// Mean BTS per case, MPa.
    #[serde(default)]
    pub bts_mpa: BTreeMap<String, f64>,
}

/// One run of the study, fully resolved.
#[derive(Debug, Clone)]
pub struct PlannedRun {
    /// Index of its case in [`Study::cases`].
    pub case: usize,
    /// "ucs" or "bts".
    pub test: String,
    /// The seed.
    pub seed: u64,
    /// The resolved configuration the run gets.
    pub config: Config,
    /// SHA-256 (hex) of the canonical resolved configuration.
    pub hash: String,
    /// Its folder's name under `runs/`: `<case>-<test>-s<seed>-<hash12>`.
    pub dir: String,
}

/// The key that identifies a run: SHA-256 of a format tag and the resolved configuration
/// serialised as TOML (field order fixed by the type, maps sorted, floats in their shortest
/// round-trip form; comments and layout play no part). Stable across Rust versions and runs.
pub fn config_hash(config: &Config) -> Result<String, CliError> {
    let canonical = toml::to_string(config).map_err(|e| {
        CliError::Runtime(format!("cannot serialise a configuration for its key: {e}"))
    })?;
    let mut h = Sha256::new();
    h.update(b"feldspar-study-run 1\n");
    h.update(canonical.as_bytes());
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// A name made safe for a folder: characters other than letters, digits, '.', '_' and '-'
/// become '_'.
pub fn folder_safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStudy {
    name: Option<Spanned<String>>,
    description: Option<String>,
    base: Option<Spanned<toml::Value>>,
    tests: Option<Spanned<Vec<Spanned<String>>>>,
    seeds: Option<Spanned<Vec<Spanned<i64>>>>,
    realizations: Option<Spanned<i64>>,
    set: Option<Spanned<toml::Table>>,
    #[serde(default)]
    case: Vec<RawCase>,
    grid: Option<Spanned<toml::Table>>,
    reference: Option<Spanned<Reference>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCase {
    name: Spanned<String>,
    set: Option<Spanned<toml::Table>>,
}

/// Formats study-file errors as the job files do: `FILE: key KEY: MESSAGE (line L, column C)`.
pub(crate) struct Errors<'a> {
    /// The file as named in messages.
    pub origin: &'a str,
    /// Its text.
    pub text: &'a str,
}

impl Errors<'_> {
    /// An input error about `key`, at `span` of the file when known.
    pub(crate) fn at(
        &self,
        key: &str,
        message: impl AsRef<str>,
        span: Option<std::ops::Range<usize>>,
    ) -> CliError {
        let loc = span.map_or(String::new(), |r| {
            let (l, c) = line_col(self.text, r.start);
            format!(" (line {l}, column {c})")
        });
        let key = if key.is_empty() {
            String::new()
        } else {
            format!("key {key}: ")
        };
        CliError::Input(format!("{}: {key}{}{loc}", self.origin, message.as_ref()))
    }

    /// A TOML or schema error of the file: its first line, at the key written last before the
    /// error, followed by `hint(message)`.
    pub(crate) fn toml_error(
        &self,
        err: &toml::de::Error,
        hint: impl FnOnce(&str) -> String,
    ) -> CliError {
        let message = err
            .message()
            .lines()
            .next()
            .unwrap_or("")
            .trim()
            .to_string();
        let key = err
            .span()
            .and_then(|r| key_at(self.text, r.start))
            .unwrap_or_default();
        let hint = hint(&message);
        self.at(&key, format!("{message}{hint}"), err.span())
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |k| k + 1);
    (line, before[start..].chars().count() + 1)
}

/// The dotted key (`tests`, `case.name`, ...) written last at or before byte `offset` of a
/// study file: the key whose value a parse error at `offset` is about.
pub(crate) fn key_at(text: &str, offset: usize) -> Option<String> {
    fn walk(t: &toml_edit::Table, prefix: &str, out: &mut Vec<(usize, String)>) {
        for (k, item) in t.iter() {
            let path = if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            };
            if let Some(r) = t.key(k).and_then(|key| key.span()) {
                out.push((r.start, path.clone()));
            }
            match item {
                toml_edit::Item::Table(sub) => walk(sub, &path, out),
                toml_edit::Item::ArrayOfTables(a) => {
                    for sub in a.iter() {
                        walk(sub, &path, out);
                    }
                }
                _ => {}
            }
        }
    }
    let doc = toml_edit::ImDocument::parse(text).ok()?;
    let mut keys = Vec::new();
    walk(doc.as_table(), "", &mut keys);
    keys.into_iter()
        .filter(|(start, _)| *start <= offset)
        .max_by_key(|(start, _)| *start)
        .map(|(_, k)| k)
}

/// A base job named by a study or calibration file at `key`: `example:NAME` or a path relative
/// to the file's folder `dir`; returns its origin (for messages) and its text. `what` names the
/// file's kind in the message ("study", "calibration").
pub(crate) fn read_base_job(
    spec: &str,
    dir: &Path,
    key: &str,
    what: &str,
    e: &Errors<'_>,
    span: std::ops::Range<usize>,
) -> Result<(String, String), CliError> {
    if let Some(n) = spec.strip_prefix(EXAMPLE_PREFIX) {
        let t = example_job(n).ok_or_else(|| {
            e.at(
                key,
                format!(
                    "no built-in example {n:?}; the examples are {}",
                    example_names()
                ),
                Some(span.clone()),
            )
        })?;
        Ok((spec.to_string(), t.to_string()))
    } else {
        let p = dir.join(spec);
        let t = std::fs::read_to_string(&p).map_err(|err| {
            e.at(
                key,
                format!(
                    "cannot read the job file {} ({err}); a path is relative to the {what} \
                     file, or use \"example:NAME\" ({})",
                    p.display(),
                    example_names()
                ),
                Some(span.clone()),
            )
        })?;
        Ok((p.display().to_string(), t))
    }
}

/// The text of a built-in example job, if `name` is one.
pub(crate) fn example_job(name: &str) -> Option<&'static str> {
    feldspar_config::examples()
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, _, t)| *t)
}

/// The built-in examples as `example:NAME`, comma-separated.
pub(crate) fn example_names() -> String {
    feldspar_config::examples()
        .iter()
        .map(|(n, _, _)| format!("{EXAMPLE_PREFIX}{n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The TOML text of a value, as `--set` reads it back.
fn value_text(v: &toml::Value) -> String {
    v.to_string()
}

/// `key=value` overrides from a `set` table, checked for keys the study manages itself.
fn overrides_of(
    table: &Spanned<toml::Table>,
    key: &str,
    e: &Errors<'_>,
) -> Result<Vec<(String, String)>, CliError> {
    let mut out = Vec::new();
    for (k, v) in table.get_ref() {
        check_set_key(k, key, table.span(), e)?;
        out.push((k.clone(), value_text(v)));
    }
    Ok(out)
}

fn check_set_key(
    k: &str,
    key: &str,
    span: std::ops::Range<usize>,
    e: &Errors<'_>,
) -> Result<(), CliError> {
    if k.trim().is_empty() || k.split('.').any(|p| p.trim().is_empty()) {
        return Err(e.at(
            key,
            format!("{k:?} is not a dotted job-file key (e.g. \"grains.preset\")"),
            Some(span),
        ));
    }
    if k == "seed" {
        return Err(e.at(
            key,
            "the seed is set by the study's `seeds` or `realizations`, not by `set`",
            Some(span),
        ));
    }
    if k == "test.kind" {
        return Err(e.at(
            key,
            "test.kind is set by the study's `tests` and `[base]` (one base job per test)",
            Some(span),
        ));
    }
    Ok(())
}

/// Reads and validates a study: `source` is a path or `example:NAME`.
pub fn load(source: &str) -> Result<Study, CliError> {
    let (text, dir, stem) = if let Some(name) = source.strip_prefix(EXAMPLE_PREFIX) {
        let text = super::examples::study_example(name).ok_or_else(|| {
            CliError::Input(format!(
                "no built-in study named {name:?}; the studies are {}",
                super::examples::names().join(", ")
            ))
        })?;
        (text.to_string(), PathBuf::from("."), name.to_string())
    } else {
        let path = Path::new(source);
        let text = std::fs::read_to_string(path)
            .map_err(|e| CliError::Input(format!("{source}: cannot read the study file: {e}")))?;
        let dir = path
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        (text, dir, crate::stem(path))
    };
    parse(&text, source, &dir, &stem)
}

/// Validates a study given as text; `dir` is the folder that base paths are relative to.
pub fn parse(text: &str, origin: &str, dir: &Path, stem: &str) -> Result<Study, CliError> {
    let e = Errors { origin, text };
    let raw: RawStudy = toml::from_str(text).map_err(|err| {
        e.toml_error(&err, |message| {
            if message.contains("expected one of") {
                String::new()
            } else {
                " (a study file has the keys name, description, base, tests, seeds, \
                 realizations, set, [[case]], [grid], [reference])"
                    .to_string()
            }
        })
    })?;

    let name = raw
        .name
        .as_ref()
        .map_or_else(|| stem.to_string(), |n| n.get_ref().clone());

    // the base jobs
    let Some(base) = raw.base else {
        return Err(e.at(
            "base",
            "missing: name the base job, e.g. base = \"job.toml\" (relative to the study file), \
             base = \"example:alashan-ucs\", or one per test: [base] ucs = \"...\", bts = \"...\"",
            None,
        ));
    };
    let base_span = base.span();
    let mut bases: Vec<(Option<String>, String)> = Vec::new();
    match base.get_ref() {
        toml::Value::String(s) => bases.push((None, s.clone())),
        toml::Value::Table(t) => {
            for (k, v) in t {
                if !TESTS.contains(&k.as_str()) {
                    return Err(e.at(
                        &format!("base.{k}"),
                        format!("unknown test {k:?}; the tests are {}", tests_list()),
                        Some(base_span.clone()),
                    ));
                }
                let toml::Value::String(s) = v else {
                    return Err(e.at(
                        &format!("base.{k}"),
                        "expected a string: a path to a job file or \"example:NAME\"",
                        Some(base_span.clone()),
                    ));
                };
                bases.push((Some(k.clone()), s.clone()));
            }
            if bases.is_empty() {
                return Err(e.at(
                    "base",
                    "an empty table: give a job per test, e.g. ucs = \"example:alashan-ucs\"",
                    Some(base_span),
                ));
            }
            bases.sort_by_key(|(k, _)| TESTS.iter().position(|t| Some(*t) == k.as_deref()));
        }
        _ => {
            return Err(e.at(
                "base",
                "expected a string (a job file or \"example:NAME\") or a table of one job per \
                 test ([base] ucs = \"...\", bts = \"...\")",
                Some(base_span),
            ))
        }
    }
    // read each base job
    let mut jobs: Vec<(String, String, String, String)> = Vec::new(); // (test, spec, origin, text)
    for (test, spec) in &bases {
        let key = test
            .as_ref()
            .map_or("base".to_string(), |t| format!("base.{t}"));
        let (origin_b, text_b) = read_base_job(spec, dir, &key, "study", &e, base_span.clone())?;
        // the test a job runs is its test.kind
        let kind = feldspar_config::parse_str(&text_b, &origin_b, &[])
            .map_err(|err| CliError::Input(format!("{origin}: {key} = {spec:?}: {err}")))?
            .test
            .kind;
        if kind == TestKind::None {
            return Err(e.at(
                &key,
                format!(
                    "{spec} has test.kind = \"none\" (specimen only); a study needs a job of \
                     one of {}",
                    tests_list()
                ),
                Some(base_span.clone()),
            ));
        }
        let kind_name = kind.name();
        if let Some(t) = test {
            if t != kind_name {
                return Err(e.at(
                    &key,
                    format!("{spec} is a {kind_name} job (test.kind), not {t}"),
                    Some(base_span.clone()),
                ));
            }
        }
        jobs.push((kind_name.to_string(), spec.clone(), origin_b, text_b));
    }

    // the tests
    let tests: Vec<String> = match &raw.tests {
        None => jobs.iter().map(|j| j.0.clone()).collect(),
        Some(t) => {
            if t.get_ref().is_empty() {
                return Err(e.at(
                    "tests",
                    format!("empty; allowed: {}", tests_list()),
                    Some(t.span()),
                ));
            }
            let mut v: Vec<String> = Vec::new();
            for s in t.get_ref() {
                let name = s.get_ref();
                if !TESTS.contains(&name.as_str()) {
                    return Err(e.at(
                        "tests",
                        format!("unknown test {name:?}; allowed: {}", tests_list()),
                        Some(s.span()),
                    ));
                }
                if v.contains(name) {
                    return Err(e.at("tests", format!("{name:?} is listed twice"), Some(s.span())));
                }
                if !jobs.iter().any(|j| &j.0 == name) {
                    let have = jobs
                        .iter()
                        .map(|j| j.0.as_str())
                        .collect::<Vec<_>>()
                        .join(", ");
                    return Err(e.at(
                        "tests",
                        format!(
                            "no base job runs {name:?} (the base runs {have}); name one per \
                             test: [base] ucs = \"...\", bts = \"...\""
                        ),
                        Some(s.span()),
                    ));
                }
                v.push(name.clone());
            }
            v
        }
    };

    // the seeds
    let seeds: Option<Vec<u64>> = match (&raw.seeds, &raw.realizations) {
        (Some(s), Some(_)) => {
            return Err(e.at(
                "seeds",
                "give seeds or realizations, not both",
                Some(s.span()),
            ))
        }
        (Some(s), None) => {
            if s.get_ref().is_empty() {
                return Err(e.at("seeds", "empty; give at least one seed", Some(s.span())));
            }
            let mut v = Vec::new();
            for x in s.get_ref() {
                let n = *x.get_ref();
                if n < 0 {
                    return Err(e.at(
                        "seeds",
                        format!("{n} is negative; seeds are 0 to 2^63-1"),
                        Some(x.span()),
                    ));
                }
                if v.contains(&(n as u64)) {
                    return Err(e.at("seeds", format!("seed {n} is listed twice"), Some(x.span())));
                }
                v.push(n as u64);
            }
            Some(v)
        }
        (None, Some(r)) => {
            let n = *r.get_ref();
            if !(1..=10_000).contains(&n) {
                return Err(e.at(
                    "realizations",
                    format!("{n} is out of range; allowed 1 to 10000 (seeds 1..=N)"),
                    Some(r.span()),
                ));
            }
            Some((1..=n as u64).collect())
        }
        (None, None) => None,
    };

    // the study-wide overrides
    let common: Vec<(String, String)> = match &raw.set {
        Some(t) => overrides_of(t, "set", &e)?,
        None => Vec::new(),
    };

    // the cases: [[case]] crossed with the [grid]
    let mut named: Vec<(String, Vec<(String, String)>)> = Vec::new();
    for c in &raw.case {
        let n = c.name.get_ref();
        if n.is_empty()
            || n.len() > 64
            || !n
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || matches!(ch, '.' | '_' | '-'))
        {
            return Err(e.at(
                "case.name",
                format!("{n:?} is not a case name: 1 to 64 of {NAME_CHARS}"),
                Some(c.name.span()),
            ));
        }
        if named.iter().any(|(m, _)| m == n) {
            return Err(e.at(
                "case.name",
                format!("{n:?} names two cases; case names must be unique"),
                Some(c.name.span()),
            ));
        }
        let ov = match &c.set {
            Some(t) => overrides_of(t, &format!("case.{n}.set"), &e)?,
            None => Vec::new(),
        };
        named.push((n.clone(), ov));
    }
    let mut grid: Vec<(String, Vec<String>)> = Vec::new();
    if let Some(g) = &raw.grid {
        for (k, v) in g.get_ref() {
            check_set_key(k, "grid", g.span(), &e)?;
            let toml::Value::Array(values) = v else {
                return Err(e.at(
                    &format!("grid.{k}"),
                    "expected an array of values, e.g. [\"100 MPa\", \"150 MPa\"]",
                    Some(g.span()),
                ));
            };
            if values.is_empty() {
                return Err(e.at(
                    &format!("grid.{k}"),
                    "empty; give at least one value",
                    Some(g.span()),
                ));
            }
            grid.push((k.clone(), values.iter().map(value_text).collect()));
        }
    }
    let points = grid_points(&grid);
    let mut cases: Vec<(String, Vec<(String, String)>)> = Vec::new();
    let base_cases = if named.is_empty() {
        vec![(String::new(), Vec::new())]
    } else {
        named
    };
    for (cn, cov) in &base_cases {
        for p in &points {
            let mut ov = cov.clone();
            let mut parts: Vec<String> = Vec::new();
            if !cn.is_empty() {
                parts.push(cn.clone());
            }
            for (k, v) in p {
                ov.retain(|(kk, _)| kk != k);
                ov.push((k.clone(), v.clone()));
                let short = k.rsplit('.').next().unwrap_or(k);
                parts.push(format!("{short}={}", v.trim_matches('"')));
            }
            let name = if parts.is_empty() {
                "base".to_string()
            } else {
                parts.join("+")
            };
            cases.push((name, ov));
        }
    }
    // varied keys
    let mut varied: Vec<String> = Vec::new();
    for (_, ov) in &cases {
        for (k, _) in ov {
            if !varied.contains(k) {
                varied.push(k.clone());
            }
        }
    }
    let cases: Vec<Case> = cases
        .into_iter()
        .map(|(name, ov)| Case {
            values: varied
                .iter()
                .map(|k| {
                    ov.iter()
                        .find(|(kk, _)| kk == k)
                        .map_or(String::new(), |(_, v)| v.clone())
                })
                .collect(),
            overrides: ov.iter().map(|(k, v)| format!("{k}={v}")).collect(),
            name,
        })
        .collect();
    // folder names must stay distinct after making them safe
    for (i, a) in cases.iter().enumerate() {
        if let Some(b) = cases[..i]
            .iter()
            .find(|b| folder_safe(&b.name) == folder_safe(&a.name))
        {
            return Err(e.at(
                "case",
                format!(
                    "cases {:?} and {:?} give the same folder name {:?}; rename one",
                    b.name,
                    a.name,
                    folder_safe(&a.name)
                ),
                None,
            ));
        }
    }

    // the reference
    let reference = match raw.reference {
        None => None,
        Some(r) => {
            let span = r.span();
            let r = r.into_inner();
            for (what, m) in [
                ("reference.ucs_mpa", &r.ucs_mpa),
                ("reference.bts_mpa", &r.bts_mpa),
            ] {
                for (k, v) in m {
                    if !cases.iter().any(|c| &c.name == k) {
                        return Err(e.at(
                            what,
                            format!(
                                "{k:?} is not a case; the cases are {}",
                                cases
                                    .iter()
                                    .map(|c| format!("{:?}", c.name))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                            Some(span.clone()),
                        ));
                    }
                    if !(v.is_finite() && *v > 0.0) {
                        return Err(e.at(
                            what,
                            format!("{k}: {v} is not a positive strength in MPa"),
                            Some(span.clone()),
                        ));
                    }
                }
            }
            Some(r)
        }
    };

    // resolve every run before any starts
    let mut runs = Vec::new();
    for (ci, case) in cases.iter().enumerate() {
        for test in &tests {
            let (_, spec, origin_b, text_b) = jobs
                .iter()
                .find(|j| &j.0 == test)
                .expect("tests were checked against the base jobs");
            let seed_list: Vec<Option<u64>> = match &seeds {
                Some(v) => v.iter().copied().map(Some).collect(),
                None => vec![None],
            };
            for seed in seed_list {
                let mut ov: Vec<String> = common.iter().map(|(k, v)| format!("{k}={v}")).collect();
                ov.extend(case.overrides.iter().cloned());
                if let Some(s) = seed {
                    ov.push(format!("seed={s}"));
                }
                let config = feldspar_config::parse_str(text_b, origin_b, &ov).map_err(|err| {
                    CliError::Input(format!(
                        "{origin}: case {:?}, test {test} ({spec}){}: {err}",
                        case.name,
                        seed.map_or(String::new(), |s| format!(", seed {s}"))
                    ))
                })?;
                let hash = config_hash(&config)?;
                let dir = format!(
                    "{}-{test}-s{}-{}",
                    folder_safe(&case.name),
                    config.seed,
                    &hash[..12]
                );
                runs.push(PlannedRun {
                    case: ci,
                    test: test.clone(),
                    seed: config.seed,
                    config,
                    hash,
                    dir,
                });
            }
        }
    }
    // cases whose jobs resolve alike for a test (a grid over a key that test does not read,
    // such as the confining stress for the UCS test) share one run, named without a case
    let shared: Vec<bool> = runs
        .iter()
        .map(|r| runs.iter().filter(|o| o.hash == r.hash).count() > 1)
        .collect();
    for (r, shared) in runs.iter_mut().zip(shared) {
        if shared {
            r.dir = format!("{}-s{}-{}", r.test, r.seed, &r.hash[..12]);
        }
    }
    Ok(Study {
        name,
        description: raw.description.unwrap_or_default(),
        source: origin.to_string(),
        text: text.to_string(),
        tests,
        bases: jobs.iter().map(|j| (j.0.clone(), j.1.clone())).collect(),
        varied,
        cases,
        reference,
        runs,
    })
}

/// The cartesian product of the grid's values (one empty point without a grid); the keys in
/// alphabetical order (a TOML table's order), the first varying slowest.
fn grid_points(grid: &[(String, Vec<String>)]) -> Vec<Vec<(String, String)>> {
    let mut points: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for (k, values) in grid {
        let mut next = Vec::new();
        for p in &points {
            for v in values {
                let mut q = p.clone();
                q.push((k.clone(), v.clone()));
                next.push(q);
            }
        }
        points = next;
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(text: &str) -> Result<Study, CliError> {
        parse(text, "s.toml", Path::new("."), "s")
    }

    fn err(text: &str) -> String {
        match study(text) {
            Ok(_) => panic!("accepted: {text}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn cases_tests_and_seeds_make_the_plan() {
        let s = study(
            r#"
            tests = ["ucs", "bts"]
            seeds = [3, 4]
            [base]
            ucs = "example:alashan-ucs"
            bts = "example:alashan-bts"
            [[case]]
            name = "A"
            set = { "grains.preset" = "A" }
            [[case]]
            name = "E"
            set = { "grains.preset" = "E" }
            "#,
        )
        .unwrap();
        assert_eq!(s.runs.len(), 8);
        assert_eq!(s.varied, ["grains.preset"]);
        assert_eq!(s.cases[0].values, ["\"A\""]);
        let r = &s.runs[0];
        assert_eq!((r.case, r.test.as_str(), r.seed), (0, "ucs", 3));
        assert!(r.dir.starts_with("A-ucs-s3-"), "{}", r.dir);
        assert_eq!(r.config.grains.min_diameter, 0.6e-3);
        assert_eq!(s.runs[2].test, "bts");
        assert_eq!(s.runs[2].config.test.kind, TestKind::Bts);
        // distinct configurations give distinct keys; the same gives the same
        let mut keys: Vec<&str> = s.runs.iter().map(|r| r.hash.as_str()).collect();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), 8);
        assert_eq!(config_hash(&s.runs[0].config).unwrap(), s.runs[0].hash);
    }

    #[test]
    fn the_run_key_is_stable() {
        // a persisted key: it must not change between builds (update deliberately, with a note
        // in docs/studies.md, if the configuration's fields change)
        let c = feldspar_config::parse_str("", "<defaults>", &[]).unwrap();
        let h = config_hash(&c).unwrap();
        assert_eq!(h.len(), 64);
        let again = feldspar_config::parse_str("seed = 1\n", "x", &[]).unwrap();
        assert_eq!(config_hash(&again).unwrap(), h);
        let other = feldspar_config::parse_str("seed = 2\n", "x", &[]).unwrap();
        assert_ne!(config_hash(&other).unwrap(), h);
    }

    #[test]
    fn a_grid_is_a_cartesian_product() {
        let s = study(
            r#"
            base = "example:lattice-ucs"
            realizations = 2
            [grid]
            "minerals.quartz.pb_emod" = ["50 GPa", "60 GPa"]
            "minerals.quartz.kratio" = [2.0, 2.5, 3.0]
            "#,
        )
        .unwrap();
        assert_eq!(s.cases.len(), 6);
        assert_eq!(s.runs.len(), 12);
        // keys in alphabetical order, the first varying slowest
        assert_eq!(s.cases[0].name, "kratio=2.0+pb_emod=50 GPa");
        assert_eq!(s.cases[1].name, "kratio=2.0+pb_emod=60 GPa");
        assert_eq!(s.cases[5].name, "kratio=3.0+pb_emod=60 GPa");
        assert_eq!(s.runs[0].seed, 1);
        assert_eq!(s.runs[1].seed, 2);
        assert!(s.runs[0]
            .dir
            .starts_with("kratio_2.0_pb_emod_50_GPa-ucs-s1-"));
        assert_eq!(s.runs[0].config.minerals["quartz"].linear.kratio, 2.0);
    }

    #[test]
    fn bad_studies_name_the_key_and_the_allowed_values() {
        let e = err("base = \"example:nope\"\n");
        assert!(
            e.contains("key base") && e.contains("example:alashan-ucs"),
            "{e}"
        );
        let e = err("base = \"example:alashan-ucs\"\ntests = [\"ucs\", \"triaxial\"]\n");
        assert!(
            e.contains("key tests") && e.contains("\"bts\"") && e.contains("line 2"),
            "{e}"
        );
        let e = err("base = \"example:alashan-ucs\"\ntests = [\"bts\"]\n");
        assert!(e.contains("no base job runs \"bts\""), "{e}");
        let e = err("base = \"example:alashan-ucs\"\nseeds = [1]\nrealizations = 2\n");
        assert!(e.contains("not both"), "{e}");
        let e = err("base = \"example:alashan-ucs\"\nsede = [1]\n");
        assert!(
            e.starts_with("error: s.toml: ") && e.contains("sede"),
            "{e}"
        );
        let e = err("base = \"example:alashan-ucs\"\ntests = \"ucs\"\n");
        assert!(e.contains("key tests: ") && e.contains("line 2"), "{e}");
        let e = err("base = \"example:alashan-ucs\"\n[[case]]\nname = 3\n");
        assert!(e.contains("key case.name: "), "{e}");
        let e = err("base = \"example:alashan-ucs\"\n[[case]]\nname = \"a b\"\n");
        assert!(
            e.contains("case.name") && e.contains("letters, digits"),
            "{e}"
        );
        let e = err("base = \"example:alashan-ucs\"\n[[case]]\nname = \"A\"\nset = { \"grains.preset\" = \"F\" }\n");
        assert!(
            e.contains("case \"A\"") && e.contains("grains.preset"),
            "{e}"
        );
        let e = err("base = \"example:alashan-ucs\"\nset = { seed = 3 }\n");
        assert!(e.contains("seeds"), "{e}");
        let e = err("[base]\nucs = \"example:alashan-bts\"\n");
        assert!(e.contains("key base.ucs") && e.contains("bts job"), "{e}");
        let e = err("base = \"missing.toml\"\n");
        assert!(e.contains("cannot read the job file"), "{e}");
        let e = err("base = \"example:alashan-ucs\"\n[reference]\nucs_mpa = { Z = 1.0 }\n");
        assert!(
            e.contains("reference.ucs_mpa") && e.contains("not a case"),
            "{e}"
        );
    }
}
