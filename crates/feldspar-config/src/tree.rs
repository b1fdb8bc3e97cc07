//! The parsed document as a tree that remembers where each key and value came from (a byte span
//! in the file, or a `--set` override), so that errors can name the line.

use std::ops::Range;

use toml_edit::{Item, Value};

use crate::error::{ConfigError, Location};

/// Where a node came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum At {
    /// Nothing known (an implicit table).
    None,
    /// A byte span in the file.
    Span(Range<usize>),
    /// A `--set` override (as written).
    Override(String),
}

#[derive(Debug, Clone)]
pub(crate) enum Kind {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Array(Vec<Node>),
    Table(Vec<Entry>),
    /// A value type the schema never uses (date-time); the name is for messages.
    Other(&'static str),
}

#[derive(Debug, Clone)]
pub(crate) struct Node {
    pub kind: Kind,
    pub at: At,
}

#[derive(Debug, Clone)]
pub(crate) struct Entry {
    pub key: String,
    pub key_at: At,
    pub value: Node,
}

fn span(s: Option<Range<usize>>) -> At {
    s.map_or(At::None, At::Span)
}

fn from_value(v: &Value) -> Node {
    let kind = match v {
        Value::String(s) => Kind::Str(s.value().clone()),
        Value::Integer(i) => Kind::Int(*i.value()),
        Value::Float(f) => Kind::Float(*f.value()),
        Value::Boolean(b) => Kind::Bool(*b.value()),
        Value::Datetime(_) => Kind::Other("a date-time"),
        Value::Array(a) => Kind::Array(a.iter().map(from_value).collect()),
        Value::InlineTable(t) => Kind::Table(
            t.iter()
                .map(|(k, v)| Entry {
                    key: k.to_string(),
                    key_at: span(t.key(k).and_then(|k| k.span())),
                    value: from_value(v),
                })
                .collect(),
        ),
    };
    Node {
        kind,
        at: span(v.span()),
    }
}

fn from_table(t: &toml_edit::Table) -> Node {
    Node {
        kind: Kind::Table(
            t.iter()
                .filter(|(_, item)| !item.is_none())
                .map(|(k, item)| Entry {
                    key: k.to_string(),
                    key_at: span(t.key(k).and_then(|k| k.span())),
                    value: from_item(item),
                })
                .collect(),
        ),
        at: span(t.span()),
    }
}

fn from_item(item: &Item) -> Node {
    match item {
        Item::Value(v) => from_value(v),
        Item::Table(t) => from_table(t),
        Item::ArrayOfTables(a) => Node {
            kind: Kind::Array(a.iter().map(from_table).collect()),
            at: span(a.span()),
        },
        Item::None => Node {
            kind: Kind::Other("nothing"),
            at: At::None,
        },
    }
}

/// Converts a byte offset into a 1-based (line, column in characters).
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |k| k + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// Turns a node origin into a user-facing location.
pub(crate) fn location(text: &str, at: &At) -> Location {
    match at {
        At::None => Location::Unknown,
        At::Span(r) => {
            let (line, column) = line_col(text, r.start);
            Location::File { line, column }
        }
        At::Override(s) => Location::Override(s.clone()),
    }
}

/// Parses the document text into a tree.
pub(crate) fn parse(text: &str, origin: &str) -> Result<Node, ConfigError> {
    match toml_edit::ImDocument::parse(text) {
        Ok(doc) => Ok(from_table(doc.as_table())),
        Err(e) => {
            let message = e
                .message()
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .collect::<Vec<_>>()
                .join("; ");
            let location = e
                .span()
                .map_or(Location::Unknown, |r| location(text, &At::Span(r)));
            Err(ConfigError::Syntax {
                origin: origin.to_string(),
                message,
                location,
            })
        }
    }
}

fn mark_override(node: &mut Node, text: &str) {
    node.at = At::Override(text.to_string());
    match &mut node.kind {
        Kind::Array(items) => items.iter_mut().for_each(|n| mark_override(n, text)),
        Kind::Table(entries) => entries.iter_mut().for_each(|e| {
            e.key_at = At::Override(text.to_string());
            mark_override(&mut e.value, text);
        }),
        _ => {}
    }
}

fn is_bare_key(s: &str) -> bool {
    !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

/// Keys that exclude each other. An override of one removes the other where the job file gives
/// it, so that `--set test.strain_rate=...` works on a file that sets `test.loading_rate`; two
/// overrides that give both are still a conflict.
const ALTERNATIVES: &[(&str, &str)] = &[
    ("test.loading_rate", "test.strain_rate"),
    ("test.adaptive_ramp_strain", "test.adaptive_ramp_steps"),
];

/// Applies one `dotted.key=value` override to the document.
pub(crate) fn apply_override(root: &mut Node, text: &str, origin: &str) -> Result<(), ConfigError> {
    let bad = |message: String| ConfigError::BadOverride {
        origin: origin.to_string(),
        text: text.to_string(),
        message,
    };
    let Some((key, value)) = text.split_once('=') else {
        return Err(bad(
            "expected dotted.key=value, e.g. specimen.resolution=paper".into(),
        ));
    };
    let key = key.trim();
    let value = value.trim();
    let segments: Vec<&str> = key.split('.').map(str::trim).collect();
    if let Some(s) = segments.iter().find(|s| !is_bare_key(s)) {
        return Err(bad(format!(
            "{s:?} is not a key part; keys are dotted names of letters, digits, '_' and '-'"
        )));
    }
    // A TOML value if it parses as one, otherwise the text itself as a string.
    let mut node = match value.parse::<Value>() {
        Ok(v) => from_value(&v),
        Err(_) => Node {
            kind: Kind::Str(value.to_string()),
            at: At::None,
        },
    };
    mark_override(&mut node, text);

    let mut table = root;
    let (last, parents) = segments
        .split_last()
        .expect("split yields at least one part");
    for (depth, seg) in parents.iter().enumerate() {
        let Kind::Table(entries) = &mut table.kind else {
            unreachable!("only tables are descended into")
        };
        let pos = match entries.iter().position(|e| e.key == *seg) {
            Some(pos) => pos,
            None => {
                entries.push(Entry {
                    key: seg.to_string(),
                    key_at: At::Override(text.to_string()),
                    value: Node {
                        kind: Kind::Table(Vec::new()),
                        at: At::Override(text.to_string()),
                    },
                });
                entries.len() - 1
            }
        };
        let child = &mut entries[pos].value;
        if !matches!(child.kind, Kind::Table(_)) {
            return Err(bad(format!(
                "key {} is not a table, so it has no key {}",
                segments[..=depth].join("."),
                segments[depth + 1]
            )));
        }
        table = child;
    }
    let Kind::Table(entries) = &mut table.kind else {
        unreachable!("only tables are descended into")
    };
    let entry = Entry {
        key: last.to_string(),
        key_at: At::Override(text.to_string()),
        value: node,
    };
    match entries.iter_mut().find(|e| e.key == *last) {
        Some(e) => *e = entry,
        None => entries.push(entry),
    }
    let full = segments.join(".");
    for &(a, b) in ALTERNATIVES {
        let other = match full.as_str() {
            k if k == a => b,
            k if k == b => a,
            _ => continue,
        };
        let other_last = other.rsplit('.').next().unwrap_or(other);
        entries.retain(|e| e.key != other_last || matches!(e.key_at, At::Override(_)));
    }
    Ok(())
}

/// The best origin to show for a dotted key: the value's own position if the key is in the
/// document, else the nearest enclosing table that has one.
pub(crate) fn find_at(root: &Node, key: &str) -> At {
    let mut best = At::None;
    let mut node = root;
    if key.is_empty() {
        return At::None;
    }
    for (depth, seg) in key.split('.').enumerate() {
        let Kind::Table(entries) = &node.kind else {
            return best;
        };
        // The position of the table itself (its header), or failing that of its first key;
        // not for the document root, whose first key says nothing about a missing one.
        if depth > 0 {
            let table_at = if node.at != At::None {
                node.at.clone()
            } else {
                entries.first().map_or(At::None, |e| e.key_at.clone())
            };
            if table_at != At::None {
                best = table_at;
            }
        }
        // `name[2]` (an element of an array, as in `specimen.radius_bins[2].hi`), unless a key
        // is spelled that way.
        let (name, indices) = match entries.iter().any(|e| e.key == seg) {
            true => (seg, ""),
            false => split_indices(seg),
        };
        match entries.iter().find(|e| e.key == name) {
            Some(e) => {
                if e.key_at != At::None {
                    best = e.key_at.clone();
                }
                node = &e.value;
            }
            None => return best,
        }
        for index in indices
            .split(']')
            .filter_map(|p| p.strip_prefix('['))
            .map(str::parse::<usize>)
        {
            let (Kind::Array(items), Ok(index)) = (&node.kind, index) else {
                return best;
            };
            let Some(item) = items.get(index) else {
                return best;
            };
            if item.at != At::None {
                best = item.at.clone();
            }
            node = item;
        }
    }
    if node.at != At::None && !matches!(node.kind, Kind::Table(_)) {
        node.at.clone()
    } else {
        best
    }
}

/// `"name[1][2]"` -> (`"name"`, `"[1][2]"`); a segment without a trailing index is all name.
fn split_indices(seg: &str) -> (&str, &str) {
    match seg.find('[') {
        Some(k) if k > 0 && seg.ends_with(']') => seg.split_at(k),
        _ => (seg, ""),
    }
}
