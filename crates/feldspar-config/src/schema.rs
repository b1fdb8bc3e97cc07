//! The job file's schema, read from the raw structs' own serde derives: a `Deserializer` that
//! reads no document but drives [`RawConfig::deserialize`] through every field, recording the
//! field lists of `deserialize_struct`, the variants of `deserialize_enum`, the quantity kinds
//! (a [`Q`](crate::raw) deserializes as a newtype struct named after its kind), booleans,
//! strings, integers and arrays. A key added to `raw.rs` is in the schema without more ado;
//! a field of a type the walker does not know fails loudly.

use std::cell::RefCell;
use std::fmt;

use serde::de::{self, DeserializeSeed, IntoDeserializer, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;

use crate::raw::{quantity_kind, RawConfig};
use crate::units::QuantityKind;

/// What a key holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum KeyKind {
    /// A table (`[specimen]`); `struct_name` is the raw struct behind it.
    Table {
        /// The raw struct's name.
        struct_name: &'static str,
    },
    /// An array; its elements' keys follow as `key[].field`.
    Array,
    /// A number or a string with a unit.
    Quantity(QuantityKind),
    /// `true` or `false`.
    Bool,
    /// A TOML integer.
    Integer,
    /// A string.
    Text,
    /// One of the listed strings (the serde names of an enum's variants).
    Choice(&'static [&'static str]),
}

/// One key of the schema, dotted (`specimen.rmin`; an array's elements as
/// `specimen.radius_bins[].lo`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct SchemaKey {
    /// The dotted key.
    pub key: String,
    /// What it holds.
    pub kind: KeyKind,
}

/// Every key of the job file, in the order the raw structs declare them (a table before its
/// keys).
pub(crate) fn walk() -> Result<Vec<SchemaKey>, String> {
    let out = RefCell::new(Vec::new());
    RawConfig::deserialize(Walker {
        path: String::new(),
        out: &out,
    })
    .map_err(|e| e.0)?;
    Ok(out.into_inner())
}

/// An error of the walk: a type it cannot read.
#[derive(Debug)]
pub(crate) struct WalkError(String);

impl fmt::Display for WalkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for WalkError {}

impl de::Error for WalkError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        WalkError(msg.to_string())
    }
}

struct Walker<'a> {
    path: String,
    out: &'a RefCell<Vec<SchemaKey>>,
}

impl Walker<'_> {
    fn record(&self, kind: KeyKind) {
        self.out.borrow_mut().push(SchemaKey {
            key: self.path.clone(),
            kind,
        });
    }

    fn child(&self, path: String) -> Self {
        Walker {
            path,
            out: self.out,
        }
    }

    /// Whether this is an array's element (recorded through its parent, not as a key).
    fn is_element(&self) -> bool {
        self.path.ends_with("[]")
    }
}

impl<'de> de::Deserializer<'de> for Walker<'_> {
    type Error = WalkError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, WalkError> {
        Err(WalkError(format!(
            "the schema walker cannot type the key {:?} (it expects {}): give its raw type a \
             typed deserialize call (struct, enum, option, seq, bool, i64, string or a quantity)",
            self.path, &visitor as &dyn de::Expected
        )))
    }

    fn deserialize_bool<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, WalkError> {
        self.record(KeyKind::Bool);
        visitor.visit_bool(false)
    }

    fn deserialize_i64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, WalkError> {
        self.record(KeyKind::Integer);
        visitor.visit_i64(0)
    }

    fn deserialize_str<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, WalkError> {
        self.record(KeyKind::Text);
        visitor.visit_str("")
    }

    fn deserialize_string<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, WalkError> {
        self.deserialize_str(visitor)
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, WalkError> {
        visitor.visit_some(self)
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        visitor: V,
    ) -> Result<V::Value, WalkError> {
        match quantity_kind(name) {
            Some(kind) => {
                self.record(KeyKind::Quantity(kind));
                visitor.visit_f64(0.0)
            }
            None => self.deserialize_any(visitor),
        }
    }

    fn deserialize_seq<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, WalkError> {
        self.record(KeyKind::Array);
        let element = self.child(format!("{}[]", self.path));
        visitor.visit_seq(OneElement(Some(element)))
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, WalkError> {
        if !self.is_element() && !self.path.is_empty() {
            self.record(KeyKind::Table { struct_name: name });
        }
        visitor.visit_map(Fields {
            walker: self,
            fields: fields.iter(),
            pending: None,
        })
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, WalkError> {
        self.record(KeyKind::Choice(variants));
        let first = variants
            .first()
            .ok_or_else(|| WalkError(format!("the key {:?} has no variants", self.path)))?;
        visitor.visit_enum(IntoDeserializer::<WalkError>::into_deserializer(*first))
    }

    serde::forward_to_deserialize_any! {
        i8 i16 i32 i128 u8 u16 u32 u64 u128 f32 f64 char
        bytes byte_buf unit unit_struct tuple
        tuple_struct map identifier ignored_any
    }
}

/// An array with one element, walked at `key[]`.
struct OneElement<'a>(Option<Walker<'a>>);

impl<'de> SeqAccess<'de> for OneElement<'_> {
    type Error = WalkError;

    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, WalkError> {
        match self.0.take() {
            None => Ok(None),
            Some(w) => seed.deserialize(w).map(Some),
        }
    }
}

/// A table with every field of the struct present.
struct Fields<'a> {
    walker: Walker<'a>,
    fields: std::slice::Iter<'static, &'static str>,
    pending: Option<&'static str>,
}

impl<'de> MapAccess<'de> for Fields<'_> {
    type Error = WalkError;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, WalkError> {
        let Some(field) = self.fields.next() else {
            return Ok(None);
        };
        self.pending = Some(field);
        seed.deserialize(IntoDeserializer::<WalkError>::into_deserializer(*field))
            .map(Some)
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, WalkError> {
        let field = self
            .pending
            .take()
            .ok_or_else(|| WalkError("a value without a key".into()))?;
        let path = if self.walker.path.is_empty() {
            field.to_string()
        } else {
            format!("{}.{field}", self.walker.path)
        };
        seed.deserialize(self.walker.child(path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kind_of(keys: &[SchemaKey], key: &str) -> Option<KeyKind> {
        keys.iter().find(|k| k.key == key).map(|k| k.kind)
    }

    #[test]
    fn the_walk_types_every_kind_of_key() {
        let keys = walk().unwrap();
        assert_eq!(
            kind_of(&keys, "specimen.rmin"),
            Some(KeyKind::Quantity(QuantityKind::Length))
        );
        assert_eq!(
            kind_of(&keys, "minerals.quartz.pb_fa"),
            Some(KeyKind::Quantity(QuantityKind::Angle))
        );
        assert_eq!(
            kind_of(&keys, "specimen.shape"),
            Some(KeyKind::Choice(&["rectangle", "disk", "lattice"]))
        );
        assert_eq!(kind_of(&keys, "seed"), Some(KeyKind::Integer));
        assert_eq!(kind_of(&keys, "material"), Some(KeyKind::Text));
        assert_eq!(kind_of(&keys, "output.png"), Some(KeyKind::Bool));
        assert_eq!(kind_of(&keys, "specimen.radius_bins"), Some(KeyKind::Array));
        assert_eq!(
            kind_of(&keys, "specimen.radius_bins[].lo"),
            Some(KeyKind::Quantity(QuantityKind::Dimensionless))
        );
        assert!(matches!(
            kind_of(&keys, "smooth_joint"),
            Some(KeyKind::Table { .. })
        ));
        assert_eq!(kind_of(&keys, "specimen.radius_bins[]"), None);
        // unique keys, a table before its keys
        for (i, k) in keys.iter().enumerate() {
            assert!(keys[..i].iter().all(|e| e.key != k.key), "{} twice", k.key);
            if let Some((parent, _)) = k.key.rsplit_once('.') {
                let parent = parent.trim_end_matches("[]");
                assert!(
                    keys[..i].iter().any(|e| e.key == parent),
                    "{} before its table",
                    k.key
                );
            }
        }
    }

    /// Every key that `to_toml_string` writes (for a configuration that has them all) is a key
    /// of the schema with a matching kind: the writer and the schema agree.
    #[test]
    fn every_written_key_is_in_the_schema() {
        let c = crate::parse_str(
            "[specimen]\nload = \"s.bin\"\nradius_bins = [{ lo = 1, hi = 1.55, \
             volume_fraction = 1 }]\n[grains]\npreset = \"A\"\n\
             [minerals.quartz]\nmin_diameter = 0.003\nmax_diameter = 0.004\n",
            "all.toml",
            &[],
        )
        .unwrap();
        let keys = walk().unwrap();
        let written: toml::Table = c.to_toml_string().parse().unwrap();
        fn leaves(t: &toml::Table, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
            for (k, v) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match v {
                    toml::Value::Table(t) => leaves(t, &key, out),
                    toml::Value::Array(a) => {
                        out.push((key.clone(), v.clone()));
                        for e in a {
                            if let toml::Value::Table(t) = e {
                                leaves(t, &format!("{key}[]"), out);
                            }
                        }
                    }
                    _ => out.push((key, v.clone())),
                }
            }
        }
        let mut all = Vec::new();
        leaves(&written, "", &mut all);
        assert!(all.len() > 60, "{} written keys", all.len());
        for (key, value) in all {
            let kind = kind_of(&keys, &key).unwrap_or_else(|| panic!("{key} is not in the schema"));
            let ok = match (&value, kind) {
                (toml::Value::Float(_) | toml::Value::Integer(_), KeyKind::Quantity(_)) => true,
                (toml::Value::Integer(_), KeyKind::Integer) => true,
                (toml::Value::Boolean(_), KeyKind::Bool) => true,
                (toml::Value::String(_), KeyKind::Text) => true,
                (toml::Value::String(s), KeyKind::Choice(v)) => v.contains(&s.as_str()),
                (toml::Value::Array(_), KeyKind::Array) => true,
                _ => false,
            };
            assert!(ok, "{key} = {value} does not fit {kind:?}");
        }
    }
}
