//! ParaView (VTK XML) files: particles as `.vtu`, line segments as `.vtp`,
//! and `.pvd` collections tying snapshots to simulation times.
//!
//! Two encodings are offered ([`VtkFormat`]): `Binary` (the default: inline
//! base64 of little-endian raw values with a `UInt64` byte-count header,
//! compact, exact and able to hold NaN) and `Ascii` (human readable; every
//! value must be finite, because VTK's ASCII reader cannot parse `NaN`).
//! Points lie in the plane `z = 0`; 2D vectors are written with three
//! components (`z = 0`) so that ParaView treats them as vectors (glyphs,
//! stream tracers, magnitude colouring).

use std::collections::HashSet;
use std::io::{self, Write};
use std::path::Path;

use crate::{atomic, ReportError};

/// A named data array attached to points (in `.vtu`) or cells (in `.vtp`).
#[derive(Debug, Clone, Copy)]
pub struct Field<'a> {
    /// The array name shown in ParaView; must be non-empty and unique within a file.
    pub name: &'a str,
    /// The values, one per point or cell.
    pub data: FieldData<'a>,
}

impl<'a> Field<'a> {
    /// A scalar `f64` field.
    pub fn scalar(name: &'a str, data: &'a [f64]) -> Self {
        Field {
            name,
            data: FieldData::Scalar(data),
        }
    }

    /// An integer field (ids, mineral indices, crack types, ...).
    pub fn int(name: &'a str, data: &'a [i64]) -> Self {
        Field {
            name,
            data: FieldData::Int(data),
        }
    }

    /// A 2D vector field (written with `z = 0`).
    pub fn vector(name: &'a str, data: &'a [[f64; 2]]) -> Self {
        Field {
            name,
            data: FieldData::Vector(data),
        }
    }
}

/// The values of a [`Field`].
#[derive(Debug, Clone, Copy)]
pub enum FieldData<'a> {
    /// One `f64` per entity (VTK `Float64`).
    Scalar(&'a [f64]),
    /// One `i64` per entity (VTK `Int64`).
    Int(&'a [i64]),
    /// One 2D vector per entity (VTK `Float64`, three components, `z = 0`).
    Vector(&'a [[f64; 2]]),
}

impl FieldData<'_> {
    /// The number of entities (points or cells) the data cover.
    pub fn len(&self) -> usize {
        match self {
            FieldData::Scalar(d) => d.len(),
            FieldData::Int(d) => d.len(),
            FieldData::Vector(d) => d.len(),
        }
    }

    /// Whether the data cover no entity.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// How the data arrays of a VTK XML file are encoded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum VtkFormat {
    /// Inline base64 of raw little-endian values (compact, exact, NaN allowed).
    #[default]
    Binary,
    /// Decimal text using Rust's round-trip `Display`; values must be finite.
    Ascii,
}

/// Writes particles as a VTK unstructured grid (`.vtu`) in [`VtkFormat::Binary`].
///
/// Each particle is a point `(x, y, 0)` with a `VTK_VERTEX` cell, and a point
/// field `radius`. `fields` are further point fields, each with one value per
/// particle. Lengths of `x`, `y`, `radius` and every field must agree, and
/// field names must be non-empty, unique and not `radius`.
pub fn write_particles_vtu(
    path: &Path,
    x: &[f64],
    y: &[f64],
    radius: &[f64],
    fields: &[Field<'_>],
) -> Result<(), ReportError> {
    write_particles_vtu_with(path, x, y, radius, fields, VtkFormat::Binary)
}

/// [`write_particles_vtu`] with a chosen encoding.
pub fn write_particles_vtu_with(
    path: &Path,
    x: &[f64],
    y: &[f64],
    radius: &[f64],
    fields: &[Field<'_>],
    format: VtkFormat,
) -> Result<(), ReportError> {
    let n = x.len();
    check_len(path, "y", n, y.len())?;
    check_len(path, "radius", n, radius.len())?;
    check_fields(path, fields, n, &["radius"])?;
    if format == VtkFormat::Ascii {
        check_finite(path, "x", x.iter().copied())?;
        check_finite(path, "y", y.iter().copied())?;
        check_finite(path, "radius", radius.iter().copied())?;
        check_fields_finite(path, fields)?;
    }

    atomic::write_atomic_with(path, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        )?;
        writeln!(w, "  <UnstructuredGrid>")?;
        writeln!(
            w,
            "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">"
        )?;

        writeln!(w, "      <PointData>")?;
        data_array(w, format, Some("radius"), 1, f64s(radius.iter().copied()))?;
        for f in fields {
            field_array(w, format, f)?;
        }
        writeln!(w, "      </PointData>")?;

        writeln!(w, "      <Points>")?;
        let xyz = x.iter().zip(y).flat_map(|(&a, &b)| [a, b, 0.0]);
        data_array(w, format, Some("Points"), 3, f64s(xyz))?;
        writeln!(w, "      </Points>")?;

        writeln!(w, "      <Cells>")?;
        let n64 = n as i64;
        data_array(w, format, Some("connectivity"), 1, i64s(0..n64))?;
        data_array(w, format, Some("offsets"), 1, i64s(1..=n64))?;
        data_array(w, format, Some("types"), 1, u8s((0..n).map(|_| 1u8)))?;
        writeln!(w, "      </Cells>")?;

        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </UnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")?;
        Ok(())
    })
}

/// Writes line segments as VTK poly data (`.vtp`) in [`VtkFormat::Binary`].
///
/// Each segment `[[x0, y0], [x1, y1]]` becomes one `VTK_LINE` cell with its
/// own two points (`z = 0`); `fields` are cell fields with one value per
/// segment (e.g. crack type, bond force, aperture). Field names must be
/// non-empty and unique.
pub fn write_segments_vtp(
    path: &Path,
    segments: &[[[f64; 2]; 2]],
    fields: &[Field<'_>],
) -> Result<(), ReportError> {
    write_segments_vtp_with(path, segments, fields, VtkFormat::Binary)
}

/// [`write_segments_vtp`] with a chosen encoding.
pub fn write_segments_vtp_with(
    path: &Path,
    segments: &[[[f64; 2]; 2]],
    fields: &[Field<'_>],
    format: VtkFormat,
) -> Result<(), ReportError> {
    let m = segments.len();
    check_fields(path, fields, m, &[])?;
    if format == VtkFormat::Ascii {
        check_finite(
            path,
            "segment end points",
            segments
                .iter()
                .flat_map(|s| [s[0][0], s[0][1], s[1][0], s[1][1]]),
        )?;
        check_fields_finite(path, fields)?;
    }

    atomic::write_atomic_with(path, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
        )?;
        writeln!(w, "  <PolyData>")?;
        writeln!(
            w,
            "    <Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{m}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">",
            2 * m
        )?;

        writeln!(w, "      <Points>")?;
        let xyz = segments
            .iter()
            .flat_map(|s| [s[0][0], s[0][1], 0.0, s[1][0], s[1][1], 0.0]);
        data_array(w, format, Some("Points"), 3, f64s(xyz))?;
        writeln!(w, "      </Points>")?;

        writeln!(w, "      <Lines>")?;
        let m64 = m as i64;
        data_array(w, format, Some("connectivity"), 1, i64s(0..2 * m64))?;
        data_array(
            w,
            format,
            Some("offsets"),
            1,
            i64s((1..=m64).map(|k| 2 * k)),
        )?;
        writeln!(w, "      </Lines>")?;

        writeln!(w, "      <CellData>")?;
        for f in fields {
            field_array(w, format, f)?;
        }
        writeln!(w, "      </CellData>")?;

        writeln!(w, "    </Piece>")?;
        writeln!(w, "  </PolyData>")?;
        writeln!(w, "</VTKFile>")?;
        Ok(())
    })
}

/// Writes a ParaView collection (`.pvd`) listing `(time, file)` pairs, so a
/// series of snapshots opens as one animated data set.
///
/// `file` is written as given; make it relative to the folder of `path`.
/// Times must be finite.
pub fn write_pvd(path: &Path, entries: &[(f64, &str)]) -> Result<(), ReportError> {
    for (i, (t, file)) in entries.iter().enumerate() {
        if !t.is_finite() {
            return Err(ReportError::invalid(
                path,
                format!("entry {i} ('{file}') has non-finite time {t}"),
            ));
        }
        if file.is_empty() {
            return Err(ReportError::invalid(
                path,
                format!("entry {i} has an empty file name"),
            ));
        }
    }
    atomic::write_atomic_with(path, |w| {
        writeln!(w, "<?xml version=\"1.0\"?>")?;
        writeln!(
            w,
            "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
        )?;
        writeln!(w, "  <Collection>")?;
        for (t, file) in entries {
            writeln!(
                w,
                "    <DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{}\"/>",
                xml_escape(file)
            )?;
        }
        writeln!(w, "  </Collection>")?;
        writeln!(w, "</VTKFile>")?;
        Ok(())
    })
}

// ---------------------------------------------------------------------------
// validation

fn check_len(path: &Path, what: &str, expected: usize, got: usize) -> Result<(), ReportError> {
    if expected == got {
        Ok(())
    } else {
        Err(ReportError::mismatch(path, what, expected, got))
    }
}

fn check_fields(
    path: &Path,
    fields: &[Field<'_>],
    n: usize,
    reserved: &[&str],
) -> Result<(), ReportError> {
    let mut seen = HashSet::new();
    for f in fields {
        if f.name.trim().is_empty() {
            return Err(ReportError::invalid(path, "a field has an empty name"));
        }
        if reserved.contains(&f.name) {
            return Err(ReportError::invalid(
                path,
                format!("field name '{}' is reserved", f.name),
            ));
        }
        if !seen.insert(f.name) {
            return Err(ReportError::invalid(
                path,
                format!("field name '{}' is used twice", f.name),
            ));
        }
        check_len(path, &format!("field '{}'", f.name), n, f.data.len())?;
    }
    Ok(())
}

fn check_finite(
    path: &Path,
    what: &str,
    values: impl Iterator<Item = f64>,
) -> Result<(), ReportError> {
    for (i, v) in values.enumerate() {
        if !v.is_finite() {
            return Err(ReportError::invalid(
                path,
                format!(
                    "{what} has non-finite value {v} at position {i}; ASCII VTK cannot hold it (use VtkFormat::Binary)"
                ),
            ));
        }
    }
    Ok(())
}

fn check_fields_finite(path: &Path, fields: &[Field<'_>]) -> Result<(), ReportError> {
    for f in fields {
        let what = format!("field '{}'", f.name);
        match f.data {
            FieldData::Scalar(d) => check_finite(path, &what, d.iter().copied())?,
            FieldData::Vector(d) => check_finite(path, &what, d.iter().flatten().copied())?,
            FieldData::Int(_) => {}
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// data arrays

/// The values of one data array, flattened over components.
enum Values<'a> {
    F64(Box<dyn Iterator<Item = f64> + 'a>),
    I64(Box<dyn Iterator<Item = i64> + 'a>),
    U8(Box<dyn Iterator<Item = u8> + 'a>),
}

fn f64s<'a>(it: impl Iterator<Item = f64> + 'a) -> Values<'a> {
    Values::F64(Box::new(it))
}

fn i64s<'a>(it: impl Iterator<Item = i64> + 'a) -> Values<'a> {
    Values::I64(Box::new(it))
}

fn u8s<'a>(it: impl Iterator<Item = u8> + 'a) -> Values<'a> {
    Values::U8(Box::new(it))
}

fn field_array(w: &mut dyn Write, format: VtkFormat, f: &Field<'_>) -> io::Result<()> {
    match f.data {
        FieldData::Scalar(d) => data_array(w, format, Some(f.name), 1, f64s(d.iter().copied())),
        FieldData::Int(d) => data_array(w, format, Some(f.name), 1, i64s(d.iter().copied())),
        FieldData::Vector(d) => data_array(
            w,
            format,
            Some(f.name),
            3,
            f64s(d.iter().flat_map(|v| [v[0], v[1], 0.0])),
        ),
    }
}

fn data_array(
    w: &mut dyn Write,
    format: VtkFormat,
    name: Option<&str>,
    ncomp: usize,
    values: Values<'_>,
) -> io::Result<()> {
    let ty = match values {
        Values::F64(_) => "Float64",
        Values::I64(_) => "Int64",
        Values::U8(_) => "UInt8",
    };
    write!(w, "        <DataArray type=\"{ty}\"")?;
    if let Some(name) = name {
        write!(w, " Name=\"{}\"", xml_escape(name))?;
    }
    if ncomp != 1 {
        write!(w, " NumberOfComponents=\"{ncomp}\"")?;
    }
    match format {
        VtkFormat::Ascii => {
            writeln!(w, " format=\"ascii\">")?;
            let per_line = ncomp * if ncomp == 1 { 8 } else { 2 };
            // `k` counts values written; a line break every `per_line` values.
            let mut k = 0usize;
            let mut on_line = 0usize;
            let mut sep = |w: &mut dyn Write, k: &mut usize| -> io::Result<()> {
                let s = if *k == 0 {
                    "          "
                } else if on_line == per_line {
                    on_line = 0;
                    "\n          "
                } else {
                    " "
                };
                on_line += 1;
                *k += 1;
                w.write_all(s.as_bytes())
            };
            match values {
                Values::F64(it) => {
                    for v in it {
                        sep(w, &mut k)?;
                        write!(w, "{v}")?;
                    }
                }
                Values::I64(it) => {
                    for v in it {
                        sep(w, &mut k)?;
                        write!(w, "{v}")?;
                    }
                }
                Values::U8(it) => {
                    for v in it {
                        sep(w, &mut k)?;
                        write!(w, "{v}")?;
                    }
                }
            }
            if k > 0 {
                writeln!(w)?;
            }
        }
        VtkFormat::Binary => {
            writeln!(w, " format=\"binary\">")?;
            let mut bytes = vec![0u8; 8];
            match values {
                Values::F64(it) => it.for_each(|v| bytes.extend_from_slice(&v.to_le_bytes())),
                Values::I64(it) => it.for_each(|v| bytes.extend_from_slice(&v.to_le_bytes())),
                Values::U8(it) => bytes.extend(it),
            }
            let payload = (bytes.len() - 8) as u64;
            bytes[..8].copy_from_slice(&payload.to_le_bytes());
            w.write_all(b"          ")?;
            base64_encode(w, &bytes)?;
            writeln!(w)?;
        }
    }
    writeln!(w, "        </DataArray>")
}

/// Standard base64 (RFC 4648, with padding), streamed to `w`.
fn base64_encode(w: &mut dyn Write, bytes: &[u8]) -> io::Result<()> {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = Vec::with_capacity(4096);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        out.push(ALPHABET[(n >> 18) as usize & 63]);
        out.push(ALPHABET[(n >> 12) as usize & 63]);
        out.push(if chunk.len() > 1 {
            ALPHABET[(n >> 6) as usize & 63]
        } else {
            b'='
        });
        out.push(if chunk.len() > 2 {
            ALPHABET[n as usize & 63]
        } else {
            b'='
        });
        if out.len() >= 4096 {
            w.write_all(&out)?;
            out.clear();
        }
    }
    w.write_all(&out)
}

/// Escapes text for use inside a double-quoted XML attribute.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::TestDir;
    use std::fs;

    /// One `<DataArray>` read back from a file.
    #[derive(Debug)]
    struct Arr {
        ty: String,
        name: String,
        ncomp: usize,
        format: String,
        body: String,
    }

    fn attr(tag: &str, key: &str) -> Option<String> {
        let pat = format!(" {key}=\"");
        let start = tag.find(&pat)? + pat.len();
        let end = tag[start..].find('"')? + start;
        Some(tag[start..end].to_string())
    }

    fn arrays(xml: &str) -> Vec<Arr> {
        let mut out = Vec::new();
        let mut rest = xml;
        while let Some(i) = rest.find("<DataArray") {
            let tag_end = rest[i..].find('>').unwrap() + i;
            let tag = &rest[i..tag_end];
            let close = rest[tag_end..].find("</DataArray>").unwrap() + tag_end;
            out.push(Arr {
                ty: attr(tag, "type").unwrap(),
                name: attr(tag, "Name").unwrap_or_default(),
                ncomp: attr(tag, "NumberOfComponents").map_or(1, |s| s.parse().unwrap()),
                format: attr(tag, "format").unwrap(),
                body: rest[tag_end + 1..close].trim().to_string(),
            });
            rest = &rest[close..];
        }
        out
    }

    fn b64_decode(s: &str) -> Vec<u8> {
        let val = |c: u8| -> u32 {
            match c {
                b'A'..=b'Z' => u32::from(c - b'A'),
                b'a'..=b'z' => u32::from(c - b'a') + 26,
                b'0'..=b'9' => u32::from(c - b'0') + 52,
                b'+' => 62,
                b'/' => 63,
                _ => panic!("bad base64 char {c}"),
            }
        };
        let bytes = s.as_bytes();
        assert_eq!(bytes.len() % 4, 0);
        let mut out = Vec::new();
        for q in bytes.chunks(4) {
            let pad = q.iter().filter(|&&c| c == b'=').count();
            let mut n = 0u32;
            for &c in q {
                n = (n << 6) | if c == b'=' { 0 } else { val(c) };
            }
            let b = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
            out.extend_from_slice(&b[..3 - pad]);
        }
        out
    }

    /// Number of scalar values in an array, decoding either encoding, checking
    /// the binary header against the payload.
    fn count_values(a: &Arr) -> usize {
        if a.format == "ascii" {
            a.body.split_whitespace().count()
        } else {
            let raw = b64_decode(&a.body);
            let header = u64::from_le_bytes(raw[..8].try_into().unwrap()) as usize;
            assert_eq!(header, raw.len() - 8, "binary header of {}", a.name);
            let size = if a.ty == "UInt8" { 1 } else { 8 };
            header / size
        }
    }

    fn f64_values(a: &Arr) -> Vec<f64> {
        assert_eq!(a.ty, "Float64");
        if a.format == "ascii" {
            a.body
                .split_whitespace()
                .map(|t| t.parse().unwrap())
                .collect()
        } else {
            let raw = b64_decode(&a.body);
            raw[8..]
                .chunks(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                .collect()
        }
    }

    fn i64_values(a: &Arr) -> Vec<i64> {
        assert_eq!(a.ty, "Int64");
        if a.format == "ascii" {
            a.body
                .split_whitespace()
                .map(|t| t.parse().unwrap())
                .collect()
        } else {
            let raw = b64_decode(&a.body);
            raw[8..]
                .chunks(8)
                .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
                .collect()
        }
    }

    fn find<'a>(arrs: &'a [Arr], name: &str) -> &'a Arr {
        arrs.iter().find(|a| a.name == name).unwrap()
    }

    fn piece_attr(xml: &str, key: &str) -> usize {
        let i = xml.find("<Piece").unwrap();
        let tag = &xml[i..i + xml[i..].find('>').unwrap()];
        attr(tag, key).unwrap().parse().unwrap()
    }

    #[test]
    fn vtu_round_trips_in_both_formats() {
        let dir = TestDir::new("vtk_vtu");
        let x = [0.0, 1.5e-3, -2.25e-3, 0.1];
        let y = [1.0, 2.0, 3.0, 1.0 / 3.0];
        let r = [1e-4, 2e-4, 3e-4, 4e-4];
        let s = [10.0, 20.0, 30.0, 40.0];
        let ids = [7i64, -1, 3, i64::MAX];
        let v = [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]];
        let fields = [
            Field::scalar("stress <MPa>", &s),
            Field::int("mineral", &ids),
            Field::vector("velocity", &v),
        ];
        for format in [VtkFormat::Ascii, VtkFormat::Binary] {
            let p = dir.path().join(format!("p_{format:?}.vtu"));
            write_particles_vtu_with(&p, &x, &y, &r, &fields, format).unwrap();
            let xml = fs::read_to_string(&p).unwrap();
            assert!(xml.starts_with("<?xml"));
            assert!(xml.trim_end().ends_with("</VTKFile>"));
            assert!(xml.contains("type=\"UnstructuredGrid\""));
            assert!(xml.contains("Name=\"stress &lt;MPa&gt;\""));
            assert_eq!(piece_attr(&xml, "NumberOfPoints"), 4);
            assert_eq!(piece_attr(&xml, "NumberOfCells"), 4);
            let arrs = arrays(&xml);
            assert_eq!(arrs.len(), 8);
            for a in &arrs {
                let expect = if a.ncomp == 3 { 12 } else { 4 };
                assert_eq!(count_values(a), expect, "{}", a.name);
            }
            let pts = f64_values(find(&arrs, "Points"));
            assert_eq!(pts[3], x[1]);
            assert_eq!(pts[10], y[3]);
            assert_eq!(pts[11], 0.0);
            assert_eq!(f64_values(find(&arrs, "radius")), r);
            assert_eq!(i64_values(find(&arrs, "mineral")), ids);
            assert_eq!(f64_values(find(&arrs, "velocity"))[3..6], [3.0, 4.0, 0.0]);
            assert_eq!(i64_values(find(&arrs, "offsets")), [1, 2, 3, 4]);
            assert_eq!(i64_values(find(&arrs, "connectivity")), [0, 1, 2, 3]);
        }
    }

    #[test]
    fn vtu_length_and_name_errors() {
        let dir = TestDir::new("vtk_vtu_err");
        let p = dir.path().join("bad.vtu");
        let a = [1.0, 2.0];
        let b = [1.0];
        let e = write_particles_vtu(&p, &a, &b, &a, &[]).unwrap_err();
        assert!(matches!(
            e,
            ReportError::LengthMismatch {
                expected: 2,
                got: 1,
                ..
            }
        ));
        assert!(e.to_string().contains("bad.vtu"));
        let e = write_particles_vtu(&p, &a, &a, &b, &[]).unwrap_err();
        assert!(matches!(e, ReportError::LengthMismatch { .. }));
        let e = write_particles_vtu(&p, &a, &a, &a, &[Field::scalar("s", &b)]).unwrap_err();
        assert!(e.to_string().contains("field 's'"), "{e}");
        let e = write_particles_vtu(&p, &a, &a, &a, &[Field::scalar("radius", &a)]).unwrap_err();
        assert!(matches!(e, ReportError::InvalidInput { .. }));
        let two = [Field::scalar("s", &a), Field::scalar("s", &a)];
        assert!(write_particles_vtu(&p, &a, &a, &a, &two).is_err());
        assert!(write_particles_vtu(&p, &a, &a, &a, &[Field::scalar("", &a)]).is_err());
        let nan = [1.0, f64::NAN];
        let e = write_particles_vtu_with(
            &p,
            &a,
            &a,
            &a,
            &[Field::scalar("s", &nan)],
            VtkFormat::Ascii,
        )
        .unwrap_err();
        assert!(matches!(e, ReportError::InvalidInput { .. }));
        assert!(!p.exists());
        // Binary holds NaN exactly.
        write_particles_vtu(&p, &a, &a, &a, &[Field::scalar("s", &nan)]).unwrap();
        let arrs = arrays(&fs::read_to_string(&p).unwrap());
        assert!(f64_values(find(&arrs, "s"))[1].is_nan());
    }

    #[test]
    fn vtp_round_trips_and_checks_lengths() {
        let dir = TestDir::new("vtk_vtp");
        let segs = [
            [[0.0, 0.0], [1.0, 0.5]],
            [[2.0, 2.0], [3.0, -1.0]],
            [[0.1, 0.2], [0.3, 0.4]],
        ];
        let kind = [0i64, 1, 3];
        let force = [1.5, -2.5, 0.0];
        let fields = [
            Field::int("crack_type", &kind),
            Field::scalar("force", &force),
        ];
        for format in [VtkFormat::Ascii, VtkFormat::Binary] {
            let p = dir.path().join(format!("s_{format:?}.vtp"));
            write_segments_vtp_with(&p, &segs, &fields, format).unwrap();
            let xml = fs::read_to_string(&p).unwrap();
            assert!(xml.contains("type=\"PolyData\""));
            assert_eq!(piece_attr(&xml, "NumberOfPoints"), 6);
            assert_eq!(piece_attr(&xml, "NumberOfLines"), 3);
            let arrs = arrays(&xml);
            assert_eq!(count_values(find(&arrs, "Points")), 18);
            assert_eq!(i64_values(find(&arrs, "connectivity")), [0, 1, 2, 3, 4, 5]);
            assert_eq!(i64_values(find(&arrs, "offsets")), [2, 4, 6]);
            assert_eq!(i64_values(find(&arrs, "crack_type")), kind);
            assert_eq!(f64_values(find(&arrs, "force")), force);
            let pts = f64_values(find(&arrs, "Points"));
            assert_eq!(&pts[9..12], &[3.0, -1.0, 0.0]);
        }
        let p = dir.path().join("bad.vtp");
        let e = write_segments_vtp(&p, &segs, &[Field::scalar("force", &force[..2])]).unwrap_err();
        assert!(matches!(
            e,
            ReportError::LengthMismatch {
                expected: 3,
                got: 2,
                ..
            }
        ));
        assert!(!p.exists());
    }

    #[test]
    fn empty_inputs_are_valid_files() {
        let dir = TestDir::new("vtk_empty");
        let p = dir.path().join("e.vtu");
        write_particles_vtu(&p, &[], &[], &[], &[]).unwrap();
        let xml = fs::read_to_string(&p).unwrap();
        assert_eq!(piece_attr(&xml, "NumberOfPoints"), 0);
        for a in arrays(&xml) {
            assert_eq!(count_values(&a), 0);
        }
        let p = dir.path().join("e.vtp");
        write_segments_vtp_with(&p, &[], &[], VtkFormat::Ascii).unwrap();
        assert_eq!(
            piece_attr(&fs::read_to_string(&p).unwrap(), "NumberOfLines"),
            0
        );
    }

    #[test]
    fn pvd_lists_entries() {
        let dir = TestDir::new("vtk_pvd");
        let p = dir.path().join("run.pvd");
        write_pvd(&p, &[(0.0, "snap_0000.vtu"), (1.5e-3, "snap_0001.vtu")]).unwrap();
        let xml = fs::read_to_string(&p).unwrap();
        assert_eq!(xml.matches("<DataSet ").count(), 2);
        assert!(xml.contains("timestep=\"0.0015\""));
        assert!(xml.contains("file=\"snap_0001.vtu\""));
        assert!(write_pvd(&p, &[(f64::NAN, "a.vtu")]).is_err());
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (input, expect) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            let mut out = Vec::new();
            base64_encode(&mut out, input.as_bytes()).unwrap();
            assert_eq!(String::from_utf8(out).unwrap(), expect);
            assert_eq!(b64_decode(expect), input.as_bytes());
        }
    }
}
