//! A serde `Deserializer` over the document tree that keeps track of the dotted key and the
//! origin of every value, so that the derived (`deny_unknown_fields`) raw structs produce errors
//! naming the key, what is allowed, and the line.

use std::fmt;

use serde::de::{
    self, DeserializeSeed, IntoDeserializer, MapAccess, SeqAccess, Unexpected, Visitor,
};

use crate::error::ErrorKind;
use crate::tree::{At, Entry, Kind, Node};

/// A deserialization error before it is tied to a file.
#[derive(Debug, Clone)]
pub(crate) struct DeError {
    pub kind: ErrorKind,
    pub message: String,
    pub key: Option<String>,
    pub at: Option<At>,
}

impl DeError {
    fn new(kind: ErrorKind, message: String) -> Self {
        DeError {
            kind,
            message,
            key: None,
            at: None,
        }
    }

    /// Sets the key and origin unless a deeper level already did.
    fn locate(mut self, key: &str, at: &At) -> Self {
        if self.key.is_none() {
            self.key = Some(key.to_string());
            self.at = Some(at.clone());
        }
        self
    }
}

impl fmt::Display for DeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for DeError {}

/// "the integer 5", "the string \"x\"", "a table".
fn describe(u: &Unexpected<'_>) -> String {
    match u {
        Unexpected::Bool(b) => format!("the boolean {b}"),
        Unexpected::Signed(i) => format!("the integer {i}"),
        Unexpected::Unsigned(i) => format!("the integer {i}"),
        Unexpected::Float(x) => format!("the float {x}"),
        Unexpected::Str(s) => format!("the string {s:?}"),
        Unexpected::Map => "a table".to_string(),
        Unexpected::Seq => "an array".to_string(),
        Unexpected::Other(s) => s.to_string(),
        other => other.to_string(),
    }
}

fn quoted_list(items: &[&str]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| format!("\"{s}\"")).collect();
    crate::units::or_list(quoted.iter().map(String::as_str))
}

impl de::Error for DeError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        DeError::new(ErrorKind::InvalidValue, msg.to_string())
    }

    fn invalid_type(unexp: Unexpected<'_>, exp: &dyn de::Expected) -> Self {
        DeError::new(
            ErrorKind::WrongType,
            format!("found {}, expected {exp}", describe(&unexp)),
        )
    }

    fn invalid_value(unexp: Unexpected<'_>, exp: &dyn de::Expected) -> Self {
        DeError::new(
            ErrorKind::InvalidValue,
            format!("{} is not allowed; expected {exp}", describe(&unexp)),
        )
    }

    fn unknown_variant(variant: &str, expected: &'static [&'static str]) -> Self {
        DeError::new(
            ErrorKind::InvalidValue,
            format!("{variant:?} is not allowed; use {}", quoted_list(expected)),
        )
    }

    fn unknown_field(_field: &str, expected: &'static [&'static str]) -> Self {
        DeError::new(
            ErrorKind::UnknownKey,
            format!(
                "unknown key; allowed keys here: {}",
                crate::units::or_list(expected.iter().copied())
            ),
        )
    }

    fn missing_field(field: &'static str) -> Self {
        DeError::new(ErrorKind::Missing, format!("missing key {field}"))
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn unexpected(node: &Node) -> Unexpected<'_> {
    match &node.kind {
        Kind::Bool(b) => Unexpected::Bool(*b),
        Kind::Int(i) => Unexpected::Signed(*i),
        Kind::Float(x) => Unexpected::Float(*x),
        Kind::Str(s) => Unexpected::Str(s),
        Kind::Array(_) => Unexpected::Seq,
        Kind::Table(_) => Unexpected::Map,
        Kind::Other(name) => Unexpected::Other(name),
    }
}

/// Deserializes one node; `path` is its dotted key.
pub(crate) struct NodeDe<'a> {
    pub node: &'a Node,
    pub path: String,
}

impl<'de> de::Deserializer<'de> for NodeDe<'_> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let node = self.node;
        let result = match &node.kind {
            Kind::Bool(b) => visitor.visit_bool(*b),
            Kind::Int(i) => visitor.visit_i64(*i),
            Kind::Float(x) => visitor.visit_f64(*x),
            Kind::Str(s) => visitor.visit_str(s),
            Kind::Array(items) => visitor.visit_seq(SeqDe {
                items: items.iter(),
                path: &self.path,
                index: 0,
            }),
            Kind::Table(entries) => visitor.visit_map(MapDe {
                entries: entries.iter(),
                path: &self.path,
                pending: None,
            }),
            Kind::Other(_) => Err(de::Error::invalid_type(unexpected(node), &visitor)),
        };
        result.map_err(|e| e.locate(&self.path, &node.at))
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor.visit_some(self)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        let node = self.node;
        let result = match &node.kind {
            Kind::Str(s) => {
                visitor.visit_enum(IntoDeserializer::<DeError>::into_deserializer(s.as_str()))
            }
            _ => Err(de::Error::invalid_type(unexpected(node), &visitor)),
        };
        result.map_err(|e| e.locate(&self.path, &node.at))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf unit unit_struct newtype_struct seq tuple
        tuple_struct map struct identifier ignored_any
    }
}

struct SeqDe<'a> {
    items: std::slice::Iter<'a, Node>,
    path: &'a str,
    index: usize,
}

impl<'de> SeqAccess<'de> for SeqDe<'_> {
    type Error = DeError;

    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, DeError> {
        match self.items.next() {
            None => Ok(None),
            Some(node) => {
                let path = format!("{}[{}]", self.path, self.index);
                self.index += 1;
                seed.deserialize(NodeDe { node, path }).map(Some)
            }
        }
    }
}

struct MapDe<'a> {
    entries: std::slice::Iter<'a, Entry>,
    path: &'a str,
    pending: Option<&'a Entry>,
}

impl<'de> MapAccess<'de> for MapDe<'_> {
    type Error = DeError;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, DeError> {
        let Some(entry) = self.entries.next() else {
            return Ok(None);
        };
        self.pending = Some(entry);
        let key_de: de::value::StrDeserializer<'_, DeError> =
            entry.key.as_str().into_deserializer();
        seed.deserialize(key_de).map(Some).map_err(|mut e| {
            if e.kind == ErrorKind::UnknownKey {
                if self.path == "minerals" {
                    e.message = format!(
                        "unknown mineral {:?}; allowed minerals: {}",
                        entry.key,
                        crate::units::or_list(crate::MINERAL_NAMES.iter().copied())
                    );
                } else if self.path.is_empty() {
                    e.message = e
                        .message
                        .replace("allowed keys here", "allowed top-level keys");
                }
            }
            e.locate(&join(self.path, &entry.key), &entry.key_at)
        })
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, DeError> {
        let Some(entry) = self.pending.take() else {
            return Err(de::Error::custom("internal error: value without key"));
        };
        seed.deserialize(NodeDe {
            node: &entry.value,
            path: join(self.path, &entry.key),
        })
    }
}
