//! The calibration file: parsing and validation, before any run starts (docs/calibration.md).
//!
//! ```toml
//! name = "my-granite"
//! realizations = 2                   # seeds 1..=2 per evaluation (or seeds = [...])
//! validation_seeds = [11, 12]        # the result measured again on seeds it never saw
//! budget = 30                        # evaluations at most, all stages together
//! set = { "specimen.resolution" = "quick" }
//!
//! [base]
//! ucs = "example:alashan-ucs"
//! bts = "example:alashan-bts"
//!
//! [targets]
//! youngs_modulus = { value = "49.5 GPa", tolerance = 0.05 }
//! ucs = { value = "136 MPa", tolerance = 0.05 }
//!
//! [[parameter]]
//! name = "stiffness"                 # one factor on every mineral's two moduli
//! scale = ["minerals.*.emod", "minerals.*.pb_emod"]
//! bounds = [0.5, 3.0]
//!
//! [[parameter]]
//! key = "smooth_joint.sj_ten"        # a key's own value, with units
//! bounds = ["2 MPa", "40 MPa"]
//!
//! [[stage]]
//! targets = ["youngs_modulus"]
//! parameters = ["stiffness"]
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use feldspar_calibrate::{Binding, Method, Metric, Parameter, Problem, Role, Stage, Target};
use feldspar_config::Config;
use serde::Deserialize;
use toml::Spanned;

use crate::error::CliError;
use crate::study::spec::{read_base_job, Errors, EXAMPLE_PREFIX};

/// The keys of a calibration file, for messages.
const KEYS: &str = "name, description, base, set, targets, parameter, stage, seeds, \
                    realizations, validation_seeds, budget, method, batch, optimizer_seed, \
                    newton_steps";

/// Default evaluations per calibration.
pub const DEFAULT_BUDGET: usize = 30;
/// Default quasi-Newton steps per stage.
pub const DEFAULT_NEWTON_STEPS: usize = 4;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCalibration {
    name: Option<String>,
    description: Option<String>,
    base: Option<Spanned<BTreeMap<String, Spanned<String>>>>,
    set: Option<Spanned<toml::Table>>,
    targets: Option<Spanned<BTreeMap<String, Spanned<RawTarget>>>>,
    #[serde(default)]
    parameter: Vec<Spanned<RawParameter>>,
    #[serde(default)]
    stage: Vec<Spanned<RawStage>>,
    seeds: Option<Spanned<Vec<u64>>>,
    realizations: Option<Spanned<u64>>,
    validation_seeds: Option<Spanned<Vec<u64>>>,
    budget: Option<Spanned<usize>>,
    method: Option<Spanned<String>>,
    batch: Option<Spanned<usize>>,
    optimizer_seed: Option<u64>,
    newton_steps: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTarget {
    value: toml::Value,
    tolerance: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParameter {
    name: Option<String>,
    key: Option<String>,
    scale: Option<Vec<String>>,
    bounds: Vec<toml::Value>,
    log: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStage {
    name: Option<String>,
    targets: Vec<String>,
    parameters: Vec<String>,
    budget: Option<usize>,
}

/// A base job: its test, where it came from, its text.
#[derive(Debug, Clone)]
pub struct BaseJob {
    /// "ucs" or "bts".
    pub test: String,
    /// Its origin for messages (a path or `example:NAME`).
    pub origin: String,
    /// Its text.
    pub text: String,
}

/// A validated calibration.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// Its name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The calibration file's text.
    pub text: String,
    /// Where it came from.
    pub source: String,
    /// The base jobs ("ucs", "bts").
    pub bases: Vec<BaseJob>,
    /// Overrides for every run (`set`).
    pub common: Vec<String>,
    /// The seeds of every evaluation.
    pub seeds: Vec<u64>,
    /// Seeds the result is measured on afterwards (none: no check).
    pub validation_seeds: Vec<u64>,
    /// Evaluations at most.
    pub budget: usize,
    /// The problem for the optimizer.
    pub problem: Problem,
}

impl Calibration {
    /// The base job of a test.
    pub fn base(&self, test: &str) -> Option<&BaseJob> {
        self.bases.iter().find(|b| b.test == test)
    }

    /// The resolved job of `test` at point `x` with `seed`.
    pub fn job(&self, test: &str, x: &[f64], seed: u64) -> Result<Config, CliError> {
        let b = self
            .base(test)
            .ok_or_else(|| CliError::Input(format!("{}: no base job for {test}", self.source)))?;
        let mut ov = self.common.clone();
        ov.extend(overrides(self.problem.settings(x)));
        ov.push(format!("seed={seed}"));
        feldspar_config::parse_str(&b.text, &b.origin, &ov).map_err(|e| {
            CliError::Input(format!(
                "{}: the {test} job at {}: {e}",
                self.source,
                self.describe(x)
            ))
        })
    }

    /// `name=value` of every parameter, for messages.
    pub fn describe(&self, x: &[f64]) -> String {
        self.problem
            .parameters
            .iter()
            .zip(x)
            .map(|(p, v)| format!("{}={}", p.name, short(*v)))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

/// A value with 4 significant digits.
pub fn short(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-3) {
        format!("{v:.3e}")
    } else {
        format!("{}", (v * 1e4).round() / 1e4)
    }
}

/// Reads and validates a calibration: `source` is a path or `example:NAME`.
pub fn load(source: &str) -> Result<Calibration, CliError> {
    let (text, dir, stem) = if let Some(name) = source.strip_prefix(EXAMPLE_PREFIX) {
        let text = super::examples::example(name).ok_or_else(|| {
            CliError::Input(format!(
                "no built-in calibration named {name:?}; the calibrations are {}",
                super::examples::names().join(", ")
            ))
        })?;
        (text.to_string(), PathBuf::from("."), name.to_string())
    } else {
        let path = Path::new(source);
        let text = std::fs::read_to_string(path).map_err(|e| {
            CliError::Input(format!("{source}: cannot read the calibration file: {e}"))
        })?;
        let dir = path
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        (text, dir, crate::stem(path))
    };
    parse(&text, source, &dir, &stem)
}

/// `key=value` overrides of job-file keys set to SI numbers, each number written so that the
/// job file's reader gets back exactly the same `f64`.
pub fn overrides(settings: Vec<(String, f64)>) -> Vec<String> {
    settings
        .into_iter()
        .map(|(key, v)| format!("{key}={}", feldspar_config::toml_number(v)))
        .collect()
}

/// The value at a dotted job-file key of a resolved configuration (SI), if the key holds a
/// number. Read from the configuration as a job file writes it (`to_toml_string`), so the keys
/// are the job file's own (`minerals.quartz.pb_coh`), whatever the layout of the structs.
pub fn value_at(config: &Config, key: &str) -> Option<f64> {
    let doc: toml::Table = config.to_toml_string().parse().ok()?;
    let mut parts = key.split('.');
    let mut v = doc.get(parts.next()?)?;
    for part in parts {
        v = v.get(part)?;
    }
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// Validates a calibration given as text; `dir` is the folder that base paths are relative to.
pub fn parse(text: &str, origin: &str, dir: &Path, stem: &str) -> Result<Calibration, CliError> {
    let e = Errors { origin, text };
    let raw: RawCalibration = toml::from_str(text).map_err(|err| {
        e.toml_error(&err, |_| {
            format!(" (a calibration file has the keys {KEYS})")
        })
    })?;
    let name = raw.name.clone().unwrap_or_else(|| stem.to_string());

    // base jobs
    let Some(base) = &raw.base else {
        return Err(e.at(
            "base",
            "missing: name a job per test, e.g. [base] ucs = \"example:alashan-ucs\", bts = \"example:alashan-bts\"",
            None,
        ));
    };
    let mut bases = Vec::new();
    for (test, spec) in base.get_ref() {
        let key = format!("base.{test}");
        if test != "ucs" && test != "bts" {
            return Err(e.at(
                &key,
                format!("unknown test {test:?}; allowed: \"ucs\", \"bts\""),
                Some(spec.span()),
            ));
        }
        let s = spec.get_ref();
        let (origin_b, text_b) = read_base_job(s, dir, &key, "calibration", &e, spec.span())?;
        let cfg = feldspar_config::parse_str(&text_b, &origin_b, &[])
            .map_err(|err| CliError::Input(format!("{origin}: {key} = {s:?}: {err}")))?;
        let kind = cfg.test.kind.name();
        if kind != test {
            return Err(e.at(
                &key,
                format!("{s} is a {kind} job (test.kind), not {test}"),
                Some(spec.span()),
            ));
        }
        bases.push(BaseJob {
            test: test.clone(),
            origin: origin_b,
            text: text_b,
        });
    }

    // overrides for every run
    let mut common = Vec::new();
    if let Some(set) = &raw.set {
        for (k, v) in set.get_ref() {
            if k == "seed" || k == "test.kind" {
                return Err(e.at(
                    "set",
                    format!("{k} is set by the calibration itself (seeds, base), not by `set`"),
                    Some(set.span()),
                ));
            }
            common.push(format!("{k}={v}"));
        }
    }
    let resolve = |test: &str, extra: &[String]| -> Result<Config, String> {
        let b = bases.iter().find(|b| b.test == test).expect("known test");
        let mut ov = common.clone();
        ov.extend(extra.iter().cloned());
        feldspar_config::parse_str(&b.text, &b.origin, &ov).map_err(|err| err.to_string())
    };
    let first_test = bases.first().map(|b| b.test.clone()).ok_or_else(|| {
        e.at(
            "base",
            "an empty table: give a job per test",
            Some(base.span()),
        )
    })?;
    let base_config = resolve(&first_test, &[])
        .map_err(|m| e.at("set", m, raw.set.as_ref().map(|s| s.span())))?;

    // seeds
    let seeds: Vec<u64> = match (&raw.seeds, &raw.realizations) {
        (Some(_), Some(r)) => {
            return Err(e.at(
                "seeds",
                "give seeds or realizations, not both",
                Some(r.span()),
            ))
        }
        (Some(s), None) => {
            let v = s.get_ref().clone();
            if v.is_empty() {
                return Err(e.at("seeds", "empty; give at least one seed", Some(s.span())));
            }
            let mut sorted = v.clone();
            sorted.sort_unstable();
            sorted.dedup();
            if sorted.len() != v.len() {
                return Err(e.at("seeds", "a seed is listed twice", Some(s.span())));
            }
            v
        }
        (None, Some(r)) => {
            let n = *r.get_ref();
            if !(1..=1000).contains(&n) {
                return Err(e.at(
                    "realizations",
                    format!("{n} is out of range; allowed 1 to 1000 (seeds 1..=N)"),
                    Some(r.span()),
                ));
            }
            (1..=n).collect()
        }
        (None, None) => vec![1],
    };
    let validation_seeds = match &raw.validation_seeds {
        None => Vec::new(),
        Some(v) => {
            if let Some(s) = v.get_ref().iter().find(|s| seeds.contains(s)) {
                return Err(e.at(
                    "validation_seeds",
                    format!("seed {s} is one of the calibration's seeds; validation seeds must be new ones"),
                    Some(v.span()),
                ));
            }
            v.get_ref().clone()
        }
    };

    // targets
    let Some(traw) = &raw.targets else {
        return Err(e.at(
            "targets",
            format!(
                "missing: give at least one, e.g. [targets] ucs = {{ value = \"136 MPa\", tolerance = 0.05 }}; the targets are {}",
                metric_names()
            ),
            None,
        ));
    };
    let mut targets: Vec<Target> = Vec::new();
    for (tname, t) in traw.get_ref() {
        let key = format!("targets.{tname}");
        let Some(metric) = Metric::from_name(tname) else {
            return Err(e.at(
                &key,
                format!("unknown target {tname:?}; allowed: {}", metric_names()),
                Some(t.span()),
            ));
        };
        let n = metric.needs();
        for (need, test) in [(n.ucs, "ucs"), (n.bts, "bts")] {
            if need && !bases.iter().any(|b| b.test == test) {
                return Err(e.at(
                    &key,
                    format!("{tname} is measured by the {test} test, and [base] has no {test} job"),
                    Some(t.span()),
                ));
            }
        }
        let value =
            quantity(&t.get_ref().value, metric).map_err(|m| e.at(&key, m, Some(t.span())))?;
        let tol = t.get_ref().tolerance;
        if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
            return Err(e.at(
                &format!("{key}.tolerance"),
                format!(
                    "{tol} is not a relative tolerance; allowed: 0 < tolerance < 1 (0.05 = 5 %)"
                ),
                Some(t.span()),
            ));
        }
        targets.push(Target {
            metric,
            value,
            tolerance: tol,
        });
    }
    // in the order of tables (E, nu, UCS, BTS, ...), whatever the file's order
    targets.sort_by_key(|t| Metric::ALL.iter().position(|m| *m == t.metric));
    if targets.is_empty() {
        return Err(e.at(
            "targets",
            format!("empty; the targets are {}", metric_names()),
            Some(traw.span()),
        ));
    }

    // parameters
    if raw.parameter.is_empty() {
        return Err(e.at(
            "parameter",
            "missing: give at least one [[parameter]] with key = \"...\" or scale = [...] and bounds",
            None,
        ));
    }
    let minerals: Vec<String> = base_config.minerals.keys().cloned().collect();
    let mut parameters: Vec<Parameter> = Vec::new();
    for p in &raw.parameter {
        let span = Some(p.span());
        let p = p.get_ref();
        let (binding, label) = match (&p.key, &p.scale) {
            (Some(_), Some(_)) | (None, None) => {
                return Err(e.at(
                    "parameter",
                    "give either key = \"...\" (the key's own value) or scale = [\"...\", ...] (a factor on the base values)",
                    span,
                ))
            }
            (Some(k), None) => {
                let v = value_at(&base_config, k).ok_or_else(|| {
                    e.at(
                        "parameter.key",
                        format!("{k:?} is not a numeric key of the base job (e.g. \"smooth_joint.sj_ten\", \"minerals.quartz.pb_coh\")"),
                        span.clone(),
                    )
                })?;
                (Binding::Key { key: k.clone() }, (k.clone(), v))
            }
            (None, Some(keys)) => {
                if keys.is_empty() {
                    return Err(e.at("parameter.scale", "empty; name the keys the factor multiplies", span));
                }
                let mut expanded: Vec<(String, f64)> = Vec::new();
                for k in keys {
                    let list: Vec<String> = if let Some(rest) = k.strip_prefix("minerals.*.") {
                        minerals.iter().map(|m| format!("minerals.{m}.{rest}")).collect()
                    } else {
                        vec![k.clone()]
                    };
                    for kk in list {
                        let v = value_at(&base_config, &kk).ok_or_else(|| {
                            e.at(
                                "parameter.scale",
                                format!("{kk:?} is not a numeric key of the base job (\"minerals.*.KEY\" stands for every mineral: {})", minerals.join(", ")),
                                span.clone(),
                            )
                        })?;
                        if !(v.is_finite() && v > 0.0) {
                            return Err(e.at(
                                "parameter.scale",
                                format!("{kk} is {v} in the base job; a factor needs a finite positive base value"),
                                span.clone(),
                            ));
                        }
                        if !expanded.iter().any(|(x, _)| *x == kk) {
                            expanded.push((kk, v));
                        }
                    }
                }
                let label = format!("factor on {}", keys.join(", "));
                (Binding::Scale { keys: expanded }, (label, 1.0))
            }
        };
        let pname = p.name.clone().unwrap_or_else(|| match &binding {
            Binding::Key { key } => key.clone(),
            Binding::Scale { keys } => keys[0].0.clone(),
        });
        if parameters.iter().any(|q| q.name == pname) {
            return Err(e.at(
                "parameter.name",
                format!("{pname:?} names two parameters"),
                span,
            ));
        }
        if p.bounds.len() != 2 {
            return Err(e.at(
                &format!("parameter.{pname}.bounds"),
                "expected two values [low, high]",
                span,
            ));
        }
        let bound = |v: &toml::Value| -> Result<f64, String> {
            match &binding {
                Binding::Scale { .. } => v
                    .as_float()
                    .or_else(|| v.as_integer().map(|i| i as f64))
                    .ok_or_else(|| {
                        format!("{v} is not a number; a factor's bounds are plain numbers")
                    }),
                Binding::Key { key } => {
                    // the job file's own reader: units, allowed values
                    let c = resolve(&first_test, &[format!("{key}={v}")])?;
                    value_at(&c, key).ok_or_else(|| format!("{v} does not give {key} a number"))
                }
            }
        };
        let bkey = format!("parameter.{pname}.bounds");
        let lo = bound(&p.bounds[0]).map_err(|m| e.at(&bkey, m, span.clone()))?;
        let hi = bound(&p.bounds[1]).map_err(|m| e.at(&bkey, m, span.clone()))?;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(e.at(&bkey, format!("[{lo}, {hi}]: need finite low < high"), span));
        }
        let start = label.1;
        if !(lo..=hi).contains(&start) {
            return Err(e.at(
                &bkey,
                format!(
                    "[{lo}, {hi}] excludes the start {start} ({}: the base job's value); widen the bounds or change the base job",
                    label.0
                ),
                span,
            ));
        }
        let log = p.log.unwrap_or(lo > 0.0);
        if log && lo <= 0.0 {
            return Err(e.at(
                &bkey,
                "a log-scale parameter needs bounds > 0 (or log = false)",
                span,
            ));
        }
        let roles: Vec<Role> = match &binding {
            Binding::Key { key } => vec![Role::of_key(key)],
            Binding::Scale { keys } => keys.iter().map(|(k, _)| Role::of_key(k)).collect(),
        };
        // every key must actually be accepted at both bounds
        for v in [lo, hi] {
            let probe = Parameter {
                name: pname.clone(),
                binding: binding.clone(),
                lo,
                hi,
                log,
                start,
                roles: roles.clone(),
            };
            for t in bases.iter().map(|b| b.test.as_str()) {
                resolve(t, &overrides(probe.settings(v))).map_err(|m| {
                    e.at(
                        &bkey,
                        format!("the base {t} job does not take the bound {v}: {m}"),
                        span.clone(),
                    )
                })?;
            }
        }
        parameters.push(Parameter {
            name: pname,
            binding,
            lo,
            hi,
            log,
            start,
            roles,
        });
    }
    // two parameters on one key would fight
    for (i, a) in parameters.iter().enumerate() {
        for b in &parameters[..i] {
            for k in keys_of(a) {
                if keys_of(b).contains(&k) {
                    return Err(e.at(
                        "parameter",
                        format!("{k} is set by both {:?} and {:?}", b.name, a.name),
                        None,
                    ));
                }
            }
        }
    }

    // stages
    let budget = raw.budget.as_ref().map_or(DEFAULT_BUDGET, |b| *b.get_ref());
    if budget == 0 {
        return Err(e.at(
            "budget",
            "0; allowed: 1 evaluation or more",
            raw.budget.as_ref().map(|b| b.span()),
        ));
    }
    let mut stages: Vec<Stage> = Vec::new();
    if raw.stage.is_empty() {
        stages.push(Stage {
            name: "all".into(),
            targets: (0..targets.len()).collect(),
            parameters: (0..parameters.len()).collect(),
            budget,
        });
    } else {
        let given: usize = raw.stage.iter().filter_map(|s| s.get_ref().budget).sum();
        let without = raw
            .stage
            .iter()
            .filter(|s| s.get_ref().budget.is_none())
            .count();
        if given > budget || (without > 0 && given + without > budget) {
            return Err(e.at(
                "stage.budget",
                format!("the stages' budgets ({given}, plus at least 1 for each stage without one) exceed budget = {budget}"),
                None,
            ));
        }
        let share = (budget - given).checked_div(without).unwrap_or(0);
        for (i, s) in raw.stage.iter().enumerate() {
            let span = Some(s.span());
            let s = s.get_ref();
            let sname = s.name.clone().unwrap_or_else(|| format!("stage{}", i + 1));
            let mut ts = Vec::new();
            for t in &s.targets {
                let k = targets
                    .iter()
                    .position(|x| x.metric.name() == t)
                    .ok_or_else(|| {
                        e.at(
                            "stage.targets",
                            format!("{t:?} is not one of [targets]"),
                            span.clone(),
                        )
                    })?;
                ts.push(k);
            }
            let mut ps = Vec::new();
            for p in &s.parameters {
                let k = parameters
                    .iter()
                    .position(|x| &x.name == p)
                    .ok_or_else(|| {
                        e.at(
                            "stage.parameters",
                            format!(
                                "{p:?} is not a parameter; the parameters are {}",
                                parameters
                                    .iter()
                                    .map(|x| format!("{:?}", x.name))
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                            span.clone(),
                        )
                    })?;
                ps.push(k);
            }
            if ts.is_empty() || ps.is_empty() {
                return Err(e.at(
                    "stage",
                    format!("stage {sname:?} needs targets and parameters"),
                    span,
                ));
            }
            stages.push(Stage {
                name: sname,
                targets: ts,
                parameters: ps,
                budget: s.budget.unwrap_or(share),
            });
        }
        for (k, t) in targets.iter().enumerate() {
            if !stages.iter().any(|s| s.targets.contains(&k)) {
                return Err(e.at(
                    "stage",
                    format!("the target {} is in no stage", t.metric.name()),
                    None,
                ));
            }
        }
    }
    // a target no parameter of its stage can move
    for s in &stages {
        for &k in &s.targets {
            let m = targets[k].metric;
            if !s.parameters.iter().any(|&p| parameters[p].affects(m)) {
                return Err(e.at(
                    "stage",
                    format!(
                        "no parameter of stage {:?} moves {}: {}; free a stiffness (emod, pb_emod, kratio, pb_kratio, sj_kn_factor, sj_ks_factor) there",
                        s.name,
                        m.name(),
                        if m.is_elastic() {
                            "strengths and friction do not change the elastic response"
                        } else {
                            "its parameters are none"
                        }
                    ),
                    None,
                ));
            }
        }
    }

    let method = match raw.method.as_ref().map(|m| m.get_ref().as_str()) {
        None | Some("ego") => Method::Ego,
        Some("newton") => Method::Newton,
        Some(other) => {
            return Err(e.at(
                "method",
                format!("unknown method {other:?}; allowed: \"ego\" (quasi-Newton steps, then efficient global optimization), \"newton\" (the steps only)"),
                raw.method.as_ref().map(|m| m.span()),
            ))
        }
    };
    let batch = raw.batch.as_ref().map_or(2, |b| *b.get_ref());
    if !(1..=16).contains(&batch) {
        return Err(e.at(
            "batch",
            format!("{batch}; allowed 1 to 16"),
            raw.batch.as_ref().map(|b| b.span()),
        ));
    }
    let stiffness_ratio = effective_kratio(&base_config);
    Ok(Calibration {
        name,
        description: raw.description.unwrap_or_default(),
        text: text.to_string(),
        source: origin.to_string(),
        bases,
        common,
        seeds,
        validation_seeds,
        budget,
        problem: Problem {
            targets,
            parameters,
            stages,
            method,
            batch,
            seed: raw.optimizer_seed.unwrap_or(1),
            newton_steps: raw.newton_steps.unwrap_or(DEFAULT_NEWTON_STEPS),
            stiffness_ratio,
        },
    })
}

/// The keys a parameter sets.
fn keys_of(p: &Parameter) -> Vec<String> {
    match &p.binding {
        Binding::Key { key } => vec![key.clone()],
        Binding::Scale { keys } => keys.iter().map(|(k, _)| k.clone()).collect(),
    }
}

/// The area-weighted mean parallel-bond stiffness ratio of the minerals (the bonds carry
/// most of an intact specimen's stiffness): the r of the first guess.
fn effective_kratio(c: &Config) -> f64 {
    let (mut s, mut w) = (0.0, 0.0);
    for m in c.minerals.values() {
        s += m.fraction * m.bond.pb_kratio;
        w += m.fraction;
    }
    if w > 0.0 {
        s / w
    } else {
        2.0
    }
}

fn metric_names() -> String {
    Metric::ALL
        .iter()
        .map(|m| format!("{:?}", m.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A target's value: a number (SI) or, for stresses, a string with a unit ("49.5 GPa").
fn quantity(v: &toml::Value, metric: Metric) -> Result<f64, String> {
    let x = match v {
        toml::Value::Float(f) => *f,
        toml::Value::Integer(i) => *i as f64,
        toml::Value::String(s) if metric.is_stress() => {
            feldspar_config::units::parse_quantity(s, feldspar_config::units::QuantityKind::Stress)?
        }
        other => {
            return Err(format!(
                "{other} is not a value; give a number{}",
                if metric.is_stress() {
                    " (Pa) or a string with a unit, e.g. \"49.5 GPa\""
                } else {
                    ""
                }
            ))
        }
    };
    if !(x.is_finite() && x > 0.0) {
        return Err(format!("{x} is not a positive value"));
    }
    Ok(x)
}
