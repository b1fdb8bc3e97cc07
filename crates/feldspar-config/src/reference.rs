//! The reference of the job-file keys (docs/job-keys.md), generated from the code so that it
//! cannot drift:
//!
//! * the keys, their types, units and choices: the schema walk of the raw structs
//!   (`schema.rs`);
//! * the defaults: the resolved default configuration as `to_toml_string` writes it, and what
//!   changes under the [`SCENARIOS`] (a Brazilian test, the paper resolution, ...);
//! * the ranges: the validator's own messages, drawn by probing each number with a value far
//!   out of range (and again under each scenario where the first probe passes);
//! * the descriptions: [`DESCRIPTIONS`], by hand, one per key; a test holds its keys to be
//!   exactly the schema's.

use std::fmt::Write as _;

use crate::schema::{walk, KeyKind};
use crate::units::QuantityKind;
use crate::{parse_str, ConfigError, ErrorKind};

/// The placeholder of a collapsed table's name in a displayed key (`minerals.NAME.pb_ten`).
const NAME: &str = "NAME";
/// The placeholder of an array element's index in a displayed key.
const INDEX: &str = "[N]";

/// The `--set` overrides whose effect on the defaults the reference shows, as (key, value in
/// TOML).
const SCENARIOS: [(&str, &str); 4] = [
    ("test.kind", "\"bts\""),
    ("test.kind", "\"tension\""),
    ("specimen.resolution", "\"paper\""),
    ("specimen.shape", "\"lattice\""),
];

/// A number far out of any range, to draw a key's range from the validator's message.
const PROBE_NUMBER: &str = "-1e300";
/// A whole number out of range for a count or seed.
const PROBE_INTEGER: &str = "-1";
/// A string no choice is named, to draw a string key's allowed values.
const PROBE_TEXT: &str = "\"?\"";

/// One line per key: what it is for (the rest of its row is generated). Keys as displayed,
/// `NAME` for a mineral's name and `[N]` for an element of an array.
pub(crate) const DESCRIPTIONS: &[(&str, &str)] = &[
    (
        "seed",
        "Seed of every random draw: packing, grain structure, mineral placement.",
    ),
    (
        "material",
        "Material preset that fills `[minerals.*]` and `[smooth_joint]` (the study's \
         micro-parameters); every key in the file overrides the preset's value. `\"none\"`: \
         every mineral and joint property must be given.",
    ),
    (
        "specimen",
        "The specimen: shape, size, particle sizes and genesis.",
    ),
    (
        "specimen.shape",
        "Specimen shape: a rectangle of packed disks (UCS, biaxial, tension), a disk carved \
         from a packed rectangle (Brazilian test), or a regular triangular lattice of equal \
         disks of radius `rmin` (verification).",
    ),
    (
        "specimen.resolution",
        "Particle resolution preset; sets `rmin` unless `rmin` is given (quick 0.4 mm, paper \
         0.1 mm as in the study).",
    ),
    ("specimen.rmin", "Minimum particle radius R_min."),
    (
        "specimen.rmax_ratio",
        "R_max / R_min; radii are uniform in [rmin, rmin * rmax_ratio] unless `radius_bins` \
         are given.",
    ),
    (
        "specimen.radius_bins",
        "Radius size distribution (PFC `ball distribute ... bin`): an array of bins, inline \
         or as `[[specimen.radius_bins]]` tables; none means uniform radii. Not for a lattice.",
    ),
    (
        "specimen.radius_bins[N]",
        "One radius bin: radii uniform in [lo, hi] x rmin, covering `volume_fraction` of the \
         solid area; each bin needs all three keys and the fractions sum to 1 (within 1e-6).",
    ),
    (
        "specimen.radius_bins[N].lo",
        "Smallest radius of the bin, in multiples of `rmin`.",
    ),
    (
        "specimen.radius_bins[N].hi",
        "Largest radius of the bin, in multiples of `rmin` (at least `lo`).",
    ),
    (
        "specimen.radius_bins[N].volume_fraction",
        "Fraction of the solid area (PFC's volume fraction in 2D) held by the bin's disks.",
    ),
    ("specimen.width", "Width (x) of a rectangle or lattice."),
    (
        "specimen.height",
        "Height (y, the loading axis) of a rectangle or lattice.",
    ),
    ("specimen.diameter", "Diameter of a disk specimen."),
    (
        "specimen.installation_stress",
        "Isotropic locked-in stress of genesis (PFC `pk_Pm`).",
    ),
    (
        "specimen.packing",
        "Packing procedure (PFC `pk_procCode`): radius scaling to the installation stress; \
         `boundary_contraction` (servo walls) is refused as not implemented.",
    ),
    (
        "specimen.packing_relaxation",
        "How the packing relaxes: FIRE, or PFC's local damping.",
    ),
    (
        "specimen.cloud_porosity",
        "Porosity of genesis' initial cloud of disks, drawn before the relaxation and the grain \
         scaling to the installation stress (fistPkg's PB example: 0.08).",
    ),
    (
        "specimen.installation_gap",
        "Bonding gap (PFC `pbm_igap`): pairs whose gap is at most this are bonded at \
         installation; 0 bonds touching pairs only.",
    ),
    (
        "specimen.eliminate_floaters",
        "Whether genesis grows floaters (disks with fewer than three contacts) until they have \
         three, as fistPkg does before bonding.",
    ),
    (
        "specimen.load",
        "A saved specimen (`specimen.bin`) to load instead of generating one; a relative path \
         is taken from the working directory of the run.",
    ),
    (
        "grains",
        "The grain structure overlaid on the particles (Potyondy's disk-packing GBM).",
    ),
    (
        "grains.enabled",
        "Whether a grain structure is built (smooth joints on the grain boundaries).",
    ),
    (
        "grains.preset",
        "A grain-size series of the study (mean 1.0, 1.2, 2.0, 2.8, 4.0 mm); sets \
         `min_diameter` and `max_diameter` (A 0.6-1.4, B 0.7-1.7, C 1.2-2.8, D 1.6-4.0, \
         E 2.4-5.6 mm).",
    ),
    (
        "grains.min_diameter",
        "Minimum grain diameter (ignored with `preset`).",
    ),
    (
        "grains.max_diameter",
        "Maximum grain diameter, at least `min_diameter` (ignored with `preset`).",
    ),
    (
        "minerals",
        "Micro-properties per mineral, one table per mineral name. The preset gives its \
         minerals; a table for another mineral must give every property.",
    ),
    (
        "minerals.NAME",
        "One mineral: its area fraction, its linear contact and its intra-grain parallel \
         bond (PFC names).",
    ),
    (
        "minerals.NAME.fraction",
        "Area fraction of the specimen; the fractions of all minerals sum to 1 (within 1e-6).",
    ),
    ("minerals.NAME.density", "Particle density."),
    (
        "minerals.NAME.emod",
        "Linear contact effective modulus E* (`emod`).",
    ),
    (
        "minerals.NAME.kratio",
        "Linear contact normal-to-shear stiffness ratio kn/ks (`kratio`).",
    ),
    (
        "minerals.NAME.fric",
        "Linear contact friction coefficient (`fric`).",
    ),
    (
        "minerals.NAME.pb_emod",
        "Parallel-bond effective modulus (`pb_emod`).",
    ),
    (
        "minerals.NAME.pb_kratio",
        "Parallel-bond stiffness ratio kn/ks (`pb_kratio`).",
    ),
    (
        "minerals.NAME.pb_ten",
        "Parallel-bond tensile strength (`pb_ten`); `inf` never breaks in tension.",
    ),
    (
        "minerals.NAME.pb_coh",
        "Parallel-bond cohesion (`pb_coh`); `inf` never breaks in shear.",
    ),
    (
        "minerals.NAME.pb_fa",
        "Parallel-bond friction angle (`pb_fa`).",
    ),
    (
        "minerals.NAME.pb_rmul",
        "Parallel-bond radius multiplier (`pb_rmul`).",
    ),
    (
        "minerals.NAME.pb_mcf",
        "Parallel-bond moment-contribution factor (`pb_mcf`).",
    ),
    (
        "minerals.NAME.min_diameter",
        "Minimum grain diameter of this mineral; none: `grains.min_diameter`.",
    ),
    (
        "minerals.NAME.max_diameter",
        "Maximum grain diameter of this mineral; none: `grains.max_diameter`.",
    ),
    (
        "smooth_joint",
        "The bonded smooth joints on the grain boundaries (PFC names), one set for every \
         boundary. With `material = \"none\"` and grains enabled every property must be given.",
    ),
    (
        "smooth_joint.sj_kn_factor",
        "Normal stiffness factor on the reference stiffness (see `stiffness_reading`); > 0 \
         with grains, >= 0 without.",
    ),
    (
        "smooth_joint.sj_ks_factor",
        "Shear stiffness factor on the reference stiffness; > 0 with grains, >= 0 without.",
    ),
    (
        "smooth_joint.stiffness_reading",
        "Reading of the stiffness factors: A, on the parallel-bond stiffness per area; B, on \
         the bond plus linear stiffness per bond area (docs/fidelity.md).",
    ),
    (
        "smooth_joint.sj_ten",
        "Joint bond tensile strength (`sj_ten`); `inf` is unbreakable in tension.",
    ),
    (
        "smooth_joint.sj_coh",
        "Joint bond cohesion (`sj_coh`); `inf` is unbreakable in shear.",
    ),
    ("smooth_joint.sj_fa", "Joint bond friction angle (`sj_fa`)."),
    (
        "smooth_joint.sj_fric",
        "Friction coefficient of the unbonded joint (`sj_fric`).",
    ),
    ("smooth_joint.sj_da", "Joint dilation angle (`sj_da`)."),
    (
        "smooth_joint.sj_rmul",
        "Joint radius multiplier (`sj_rmul`).",
    ),
    (
        "smooth_joint.kinematics",
        "Which relative motion the joints see: at the contact point (PFC), or of the centres \
         (YADE JCFpm; docs/fidelity.md).",
    ),
    (
        "smooth_joint.normal",
        "A joint's normal: the grain edge the contact's centre line crosses (PFC), or the \
         direction between the two grains' sites.",
    ),
    (
        "smooth_joint.between",
        "Which boundaries are joints: every grain boundary, or only those between two \
         minerals (a boundary within one mineral gets its parallel bond).",
    ),
    ("test", "The laboratory test and its control."),
    (
        "test.kind",
        "Which test: UCS, Brazilian (disk), biaxial, direct tension, or none (the specimen \
         only).",
    ),
    (
        "test.loading_rate",
        "Speed of each platen; give this or `strain_rate`, not both.",
    ),
    (
        "test.strain_rate",
        "Axial strain rate instead of `loading_rate`: each platen moves at 1/2 x rate x the \
         loaded length.",
    ),
    (
        "test.seating_stress",
        "Stress the platens are servoed to before loading (a Brazilian test: times the \
         diameter, per unit thickness).",
    ),
    (
        "test.stop_fraction",
        "Stop when, after the peak, the stress (force for bts) falls below this fraction of \
         the peak.",
    ),
    ("test.max_strain", "Stop at this axial strain in any case."),
    (
        "test.platen_emod",
        "Effective modulus E* of the grain-platen contacts; by default the largest mineral \
         `emod`.",
    ),
    (
        "test.platen_fric",
        "Friction coefficient of the grain-platen contacts.",
    ),
    (
        "test.modulus_method",
        "How Young's modulus is read: secant or tangent at 50 % of the peak, or a linear fit.",
    ),
    (
        "test.adaptive_rate",
        "Whether the platens move `adaptive_fast_factor` times faster until the first crack, \
         then slow down to the loading rate over the ramp (docs/loading-rate.md).",
    ),
    (
        "test.adaptive_fast_factor",
        "With `adaptive_rate`: how many times faster than the loading rate the platens move \
         until the first crack.",
    ),
    (
        "test.record_every",
        "Steps between the recorded points of the curve: curve.csv, the figures, and the \
         points that E and Poisson's ratio are read from.",
    ),
    (
        "test.adaptive_ramp_steps",
        "The slow-down ramp in steps (its physical length changes with the time step); give \
         this or `adaptive_ramp_strain`, not both.",
    ),
    (
        "test.adaptive_ramp_strain",
        "The slow-down ramp as the axial strain over which the platens slow down (0: at once).",
    ),
    (
        "test.lateral_strain",
        "How the lateral strain (and Poisson's ratio) is read: three measurement circles on \
         the axis (fistPkg), or the outermost particle of each band.",
    ),
    (
        "test.confining_stress",
        "Biaxial test: the confining stress sigma_3 held by the side walls (> 0 for \
         `kind = \"biaxial\"`); the other tests do not read it, and their resolved job \
         (`config.toml`) has 0.",
    ),
    (
        "test.grip_length",
        "Direct tension: the length of each rigid grip at either end, below half the height; \
         by default 10 % of `specimen.height`. The other tests do not read it, and their \
         resolved job has 0.",
    ),
    (
        "test.crack_initiation",
        "How the crack-initiation stress CI of a UCS or biaxial test is read: the crack \
         volumetric strain, or the crack count (docs/lab-tests.md).",
    ),
    ("numerics", "Numerical settings of the time stepping."),
    ("numerics.damping", "Local damping coefficient alpha."),
    (
        "numerics.damping_velocity",
        "Which velocity's sign the damping force takes: the half-step velocity (PFC) or the \
         predicted one.",
    ),
    (
        "numerics.timestep_safety",
        "Safety factor on the critical time step.",
    ),
    (
        "numerics.timestep_method",
        "How the critical time step is found: the stiffness matrix's largest eigenvalue, or \
         PFC's per-particle estimate.",
    ),
    (
        "numerics.rotational_inertia_scale",
        "Factor on every disk's moment of inertia during a test (rotational inertia \
         scaling; docs/loading-rate.md).",
    ),
    (
        "numerics.skin",
        "Verlet-list skin, as a fraction of `rmin`.",
    ),
    (
        "numerics.active_skin",
        "Inner skin of the two-level contact list, a fraction of `rmin`: open candidates \
         farther apart sleep (the results are identical); >= `skin` turns it off.",
    ),
    (
        "numerics.energy",
        "Whether the energy terms (strain, kinetic, damping, friction, bond) are tracked.",
    ),
    (
        "numerics.max_overlap_ratio",
        "The largest overlap, as a fraction of the smaller radius, before a run stops as \
         numerically unstable (an overlap of half a radius is far beyond any quasi-static \
         contact).",
    ),
    ("output", "What is written to disk."),
    ("output.png", "Whether the PNG figures are drawn."),
    (
        "output.vtk",
        "Whether the VTK (ParaView) files are written.",
    ),
    (
        "output.checkpoint_interval",
        "Wall-clock time between checkpoints of a run.",
    ),
];

/// One key as the reference shows it.
#[derive(Debug, Clone)]
pub(crate) struct Entry {
    /// The displayed key (`minerals.NAME.pb_ten`, `specimen.radius_bins[N].lo`).
    pub key: String,
    /// What it holds.
    pub kind: KeyKind,
    /// Under a table whose tables all have one layout (`[minerals.*]`): the table, the names
    /// `NAME` stands for, and the rest of the key after the name.
    collapsed: Option<(String, Vec<String>, String)>,
}

impl Entry {
    /// The concrete keys the entry stands for (one per name of a collapsed table).
    fn concrete(&self) -> Vec<String> {
        match &self.collapsed {
            None => vec![self.key.clone()],
            Some((table, names, rest)) => {
                names.iter().map(|n| format!("{table}.{n}{rest}")).collect()
            }
        }
    }

    /// The key's parent in the displayed form (`specimen.radius_bins[N]` for a bin's key);
    /// empty at the top level.
    fn parent(&self) -> &str {
        if let Some(k) = self.key.strip_suffix(INDEX) {
            return k;
        }
        self.key.rsplit_once('.').map_or("", |(p, _)| p)
    }

    fn is_table(&self) -> bool {
        matches!(self.kind, KeyKind::Table { .. })
    }
}

/// The schema's keys as the reference shows them: a table whose subtables all have one struct
/// (the minerals) collapsed to `table.NAME`, array elements as `[N]`.
pub(crate) fn entries() -> Vec<Entry> {
    let keys = walk().unwrap_or_else(|e| panic!("the job-file schema cannot be walked: {e}"));
    // tables whose direct children are all tables of one struct, with their names
    let mut collapse: Vec<(String, Vec<String>)> = Vec::new();
    for t in &keys {
        let KeyKind::Table { .. } = t.kind else {
            continue;
        };
        let prefix = format!("{}.", t.key);
        let children: Vec<_> = keys
            .iter()
            .filter(|k| {
                k.key
                    .strip_prefix(&prefix)
                    .is_some_and(|rest| !rest.contains('.') && !rest.contains('['))
            })
            .collect();
        let first = children.first().map(|c| c.kind);
        if children.len() > 1
            && matches!(first, Some(KeyKind::Table { .. }))
            && children.iter().all(|c| Some(c.kind) == first)
        {
            let names = children
                .iter()
                .map(|c| c.key[prefix.len()..].to_string())
                .collect();
            collapse.push((t.key.clone(), names));
        }
    }
    let mut out: Vec<Entry> = Vec::new();
    'keys: for k in keys {
        for (table, names) in &collapse {
            for (i, name) in names.iter().enumerate() {
                let head = format!("{table}.{name}");
                if let Some(rest) = k.key.strip_prefix(&head) {
                    if rest.is_empty() || rest.starts_with('.') {
                        if i == 0 {
                            out.push(Entry {
                                key: format!("{table}.{NAME}{rest}").replace("[]", INDEX),
                                kind: k.kind,
                                collapsed: Some((table.clone(), names.clone(), rest.to_string())),
                            });
                        }
                        continue 'keys;
                    }
                }
            }
        }
        let is_array = k.kind == KeyKind::Array;
        let key = k.key.replace("[]", INDEX);
        out.push(Entry {
            key: key.clone(),
            kind: k.kind,
            collapsed: None,
        });
        if is_array {
            // the element, as a heading of its own keys
            out.push(Entry {
                key: format!("{key}{INDEX}"),
                kind: KeyKind::Table {
                    struct_name: "element",
                },
                collapsed: None,
            });
        }
    }
    out
}

/// Looks up a dotted schema key (`[N]` for the first element of an array) in a written job
/// file.
fn lookup<'a>(doc: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut v: Option<&toml::Value> = None;
    let mut table = doc;
    for part in key.split('.') {
        let (name, element) = match part.strip_suffix(INDEX) {
            Some(n) => (n, true),
            None => (part, false),
        };
        let mut value = table.get(name)?;
        if element {
            value = value.as_array()?.first()?;
        }
        v = Some(value);
        if let toml::Value::Table(t) = value {
            table = t;
        }
    }
    v
}

/// A number as the reference prints it: exact (it reads back as the same `f64`), with an
/// exponent for very large or small values.
fn number(x: f64) -> String {
    let a = x.abs();
    if x.is_finite() && x != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{x:e}")
    } else {
        crate::toml_number(x)
    }
}

fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => number(*x),
        other => other.to_string(),
    }
}

/// The value(s) an entry has in a written configuration: `` `0.7` ``, or per name of a
/// collapsed table (`` `2600.0` for quartz; `2650.0` for alkali_feldspar, plagioclase; ... ``).
fn cell(doc: &toml::Table, e: &Entry) -> String {
    let shown = |v: Option<&toml::Value>| match v {
        Some(v) => format!("`{}`", value_text(v)),
        None => "none".to_string(),
    };
    match &e.collapsed {
        None => shown(lookup(doc, &e.key)),
        Some((_, names, _)) => {
            let mut groups: Vec<(String, Vec<&str>)> = Vec::new();
            for (name, key) in names.iter().zip(e.concrete()) {
                let v = shown(lookup(doc, &key));
                match groups.iter_mut().find(|(g, _)| *g == v) {
                    Some((_, members)) => members.push(name),
                    None => groups.push((v, vec![name])),
                }
            }
            if groups.len() == 1 {
                return groups.remove(0).0;
            }
            let parts: Vec<String> = groups
                .iter()
                .map(|(v, members)| format!("{v} for {}", members.join(", ")))
                .collect();
            parts.join("; ")
        }
    }
}

/// A resolved configuration, written and read back as a table.
fn written(overrides: &[String]) -> Result<toml::Table, ConfigError> {
    let c = parse_str("", "<reference>", overrides)?;
    Ok(c.to_toml_string()
        .parse()
        .expect("to_toml_string writes valid TOML"))
}

fn scenario_override((key, value): (&str, &str)) -> String {
    format!("{key}={value}")
}

/// "`x` (`y` with test.kind = "bts" or "tension"; ...)": the default and what changes it.
fn default_cell(e: &Entry, base: &toml::Table, scenarios: &[toml::Table]) -> String {
    let here = cell(base, e);
    let mut notes: Vec<(String, &str, Vec<&str>)> = Vec::new();
    for ((skey, sval), doc) in SCENARIOS.iter().zip(scenarios) {
        if *skey == e.key {
            continue;
        }
        let there = cell(doc, e);
        if there == here {
            continue;
        }
        match notes
            .iter_mut()
            .find(|(v, k, _)| *v == there && *k == *skey)
        {
            Some((_, _, values)) => values.push(sval),
            None => notes.push((there, skey, vec![sval])),
        }
    }
    if notes.is_empty() {
        return here;
    }
    let notes: Vec<String> = notes
        .iter()
        .map(|(v, k, values)| format!("{v} with `{k}` = `{}`", values.join("` or `")))
        .collect();
    format!("{here}; {}", notes.join("; "))
}

/// The probe overrides that set the concrete `key` to `value` (an array element inside an
/// otherwise valid array of one element whose numbers are all 1).
fn probe_override(key: &str, value: &str, all: &[Entry]) -> (String, String) {
    if let Some((array, field)) = key.split_once(&format!("{INDEX}.")) {
        let element = format!("{array}{INDEX}");
        let fields: Vec<String> = all
            .iter()
            .filter(|e| e.parent() == element)
            .map(|e| {
                let name = &e.key[element.len() + 1..];
                format!("{name} = {}", if name == field { value } else { "1" })
            })
            .collect();
        (
            format!("{array}=[{{ {} }}]", fields.join(", ")),
            format!("{array}[0].{field}"),
        )
    } else {
        (format!("{key}={value}"), key.to_string())
    }
}

/// What the validator allows for a key, from its message for a value out of range (or, for a
/// string, an unknown choice); tried on the defaults and then under each scenario.
fn allowed_by_probe(e: &Entry, all: &[Entry]) -> Option<String> {
    let (value, kinds, marker) = match e.kind {
        KeyKind::Quantity(_) => (PROBE_NUMBER, ErrorKind::OutOfRange, "is out of range: "),
        KeyKind::Integer => (PROBE_INTEGER, ErrorKind::OutOfRange, "is out of range: "),
        KeyKind::Text => (PROBE_TEXT, ErrorKind::InvalidValue, "; use "),
        _ => return None,
    };
    let key = e.concrete().remove(0);
    let (probe, expected_key) = probe_override(&key, value, all);
    let mut contexts: Vec<Option<(&str, &str)>> = vec![None];
    contexts.extend(SCENARIOS.iter().map(|s| Some(*s)));
    for context in contexts {
        let mut overrides: Vec<String> = context.map(scenario_override).into_iter().collect();
        overrides.push(probe.clone());
        let Err(err) = parse_str("", "<probe>", &overrides) else {
            continue;
        };
        let ConfigError::Key { message, kind, .. } = &err else {
            continue;
        };
        if *kind != kinds || err.key() != Some(expected_key.as_str()) {
            continue;
        }
        let Some((_, range)) = message.split_once(marker) else {
            continue;
        };
        let range = range.strip_prefix("must be ").unwrap_or(range);
        return Some(match context {
            None => range.to_string(),
            Some((k, v)) => format!("{range} (with `{k}` = `{v}`)"),
        });
    }
    None
}

/// The "allowed" cell of a key.
fn allowed_cell(e: &Entry, all: &[Entry]) -> String {
    match e.kind {
        KeyKind::Choice(variants) => variants
            .iter()
            .map(|v| format!("`\"{v}\"`"))
            .collect::<Vec<_>>()
            .join(", "),
        KeyKind::Bool => "`true`, `false`".into(),
        KeyKind::Array => format!("tables with the keys of `[[{}]]` below", e.key),
        _ => allowed_by_probe(e, all).unwrap_or_else(|| match e.kind {
            KeyKind::Text => "a string".into(),
            _ => "any".into(),
        }),
    }
}

/// "length (m)", "number", "choice", ...
fn type_cell(kind: KeyKind) -> String {
    match kind {
        KeyKind::Quantity(QuantityKind::Dimensionless) => "number".into(),
        KeyKind::Quantity(k) => {
            let name = k.description();
            let name = name
                .strip_prefix("an ")
                .or_else(|| name.strip_prefix("a "))
                .unwrap_or(name);
            format!("{name} ({})", k.base_unit())
        }
        KeyKind::Bool => "boolean".into(),
        KeyKind::Integer => "integer".into(),
        KeyKind::Text => "string".into(),
        KeyKind::Choice(_) => "choice".into(),
        KeyKind::Array => "array of tables".into(),
        KeyKind::Table { .. } => "table".into(),
    }
}

fn description(key: &str) -> &'static str {
    DESCRIPTIONS
        .iter()
        .find(|(k, _)| *k == key)
        .map(|(_, d)| *d)
        .unwrap_or_else(|| panic!("no description of the job key {key} in reference.rs"))
}

fn escape(cell: &str) -> String {
    cell.replace('|', "\\|")
}

/// The reference of every job-file key as Markdown (docs/job-keys.md): for each table, its
/// keys with their type and unit, allowed values, default and a description. Generated from
/// the job-file schema, the resolved defaults and the validator, so it matches the code it
/// is built from; `feldspar keys` prints it.
pub fn key_reference() -> String {
    let all = entries();
    let base = written(&[]).expect("the defaults are valid");
    let scenarios: Vec<toml::Table> = SCENARIOS
        .iter()
        .map(|s| {
            written(&[scenario_override(*s)])
                .unwrap_or_else(|e| panic!("the reference's scenario {s:?} is not valid: {e}"))
        })
        .collect();

    let mut out = String::new();
    out.push_str(
        "# Job-file keys\n\n\
         <!-- Generated from the code by `feldspar keys` (feldspar_config::key_reference); do \
         not edit. Regenerate with `feldspar keys > docs/job-keys.md` or \
         `FELDSPAR_BLESS=1 cargo test -p feldspar-config --test key_reference`; that test \
         fails while this file differs from the code. -->\n\n",
    );
    out.push_str(
        "Every key of a job file (TOML), table by table. Every key is optional: a key not \
         given takes the default shown, which is that of the resolved default job \
         (`material = \"alashan-granite\"`, quick resolution, UCS test) and, where another \
         key changes it, what it becomes with that key set (e.g. `test.kind = \"bts\"`). The \
         keys, types, units and choices are read from the job-file schema, the defaults from \
         the resolved configuration and the ranges from the validator's own messages. \
         `feldspar run job.toml --set key=value` sets any key; `config.toml` in a run's \
         output folder spells out every value used. Commented examples: `feldspar example`.\n\n",
    );

    out.push_str("## Quantities and units\n\n");
    out.push_str(
        "A quantity is a TOML number in the unit shown (SI; angles in degrees) or a string \
         of a number and a unit, e.g. `\"0.1 mm\"` (the space is optional; decimal prefixes \
         are exact).\n\n",
    );
    out.push_str("| Kind | A bare number is in | Units in a string | Example |\n");
    out.push_str("|---|---|---|---|\n");
    for k in QuantityKind::ALL {
        if k == QuantityKind::Dimensionless {
            let _ = writeln!(
                out,
                "| number | (no unit) | none: a plain number | `{}` |",
                k.example()
            );
            continue;
        }
        let units: Vec<String> = k
            .accepted_units()
            .iter()
            .map(|u| format!("`{u}`"))
            .collect();
        let _ = writeln!(
            out,
            "| {} | {} | {} | `\"{}\"` |",
            type_cell(KeyKind::Quantity(k)),
            k.base_unit(),
            units.join(", "),
            k.example()
        );
    }

    // sections: the top level, then each table (and array element) in schema order
    let mut sections: Vec<(String, Option<&Entry>)> = vec![(String::new(), None)];
    for e in &all {
        if e.is_table() {
            sections.push((e.key.clone(), Some(e)));
        }
    }
    for (section, table) in sections {
        let rows: Vec<&Entry> = all
            .iter()
            .filter(|e| !e.is_table() && e.parent() == section)
            .collect();
        match table {
            None => out.push_str("\n## Top level\n\n"),
            Some(t) => {
                let heading = match t.key.strip_suffix(INDEX) {
                    Some(array) => format!("[[{array}]]"),
                    None => format!("[{}]", t.key),
                };
                let _ = write!(out, "\n## `{heading}`\n\n{}", description(&t.key));
                if let Some((_, names, _)) = &t.collapsed {
                    let names: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
                    let _ = write!(out, " `{NAME}` is one of {}.", names.join(", "));
                }
                out.push('\n');
                if rows.is_empty() {
                    continue;
                }
                out.push('\n');
            }
        }
        out.push_str("| Key | Type | Allowed | Default | Description |\n");
        out.push_str("|---|---|---|---|---|\n");
        for e in rows {
            let _ = writeln!(
                out,
                "| `{}` | {} | {} | {} | {} |",
                e.key,
                escape(&type_cell(e.kind)),
                escape(&allowed_cell(e, &all)),
                escape(&default_cell(e, &base, &scenarios)),
                escape(description(&e.key)),
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    /// The hand-written descriptions cover exactly the schema's keys: a key added without a
    /// description, or a description of a key that is gone, fails here.
    #[test]
    fn descriptions_match_the_schema_keys() {
        let schema: BTreeSet<String> = entries().into_iter().map(|e| e.key).collect();
        let described: BTreeSet<String> = DESCRIPTIONS.iter().map(|(k, _)| k.to_string()).collect();
        assert_eq!(DESCRIPTIONS.len(), described.len(), "a key described twice");
        let missing: Vec<_> = schema.difference(&described).collect();
        let stale: Vec<_> = described.difference(&schema).collect();
        assert!(
            missing.is_empty() && stale.is_empty(),
            "DESCRIPTIONS in crates/feldspar-config/src/reference.rs: keys without a \
             description: {missing:?}; descriptions of no key: {stale:?}"
        );
    }

    #[test]
    fn the_minerals_collapse_to_one_table() {
        let all = entries();
        let e = all
            .iter()
            .find(|e| e.key == "minerals.NAME.pb_ten")
            .unwrap();
        assert_eq!(e.concrete().len(), crate::MINERAL_NAMES.len());
        assert_eq!(e.concrete()[0], "minerals.quartz.pb_ten");
        assert!(all.iter().all(|e| !e.key.contains("quartz")));
        assert!(all.iter().any(|e| e.key == "specimen.radius_bins[N].lo"));
    }

    #[test]
    fn defaults_ranges_and_dependencies_come_from_the_code() {
        let text = key_reference();
        let row = |key: &str| {
            text.lines()
                .find(|l| l.starts_with(&format!("| `{key}` |")))
                .unwrap_or_else(|| panic!("no row for {key}"))
                .to_string()
        };
        assert!(row("specimen.rmin")
            .contains("`4e-4`; `1e-4` with `specimen.resolution` = `\"paper\"`"));
        assert!(row("specimen.shape").contains("`\"disk\"` with `test.kind` = `\"bts\"`"));
        assert!(row("numerics.damping").contains("in [0, 1)"));
        assert!(row("test.grip_length").contains("(with `test.kind` = `\"tension\"`)"));
        assert!(row("minerals.NAME.density").contains("`2600.0` for quartz;"));
        assert!(row("material").contains("| \"alashan-granite\" or \"none\" |"));
        assert!(row("specimen.radius_bins[N].hi").contains("in [1, 1.55]"));
        assert!(row("seed").contains("the seed must be >= 0"));
    }
}
