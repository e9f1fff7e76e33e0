//! ESRI shapefiles (`.shp` + `.dbf` attributes + `.prj` text), on the
//! `shapefile` and `dbase` crates.
//!
//! * Polygons ([`read_polygons`]): `Polygon`, `PolygonZ`, `PolygonM`
//!   records. Rings are assembled by orientation (shapefile convention:
//!   outer rings clockwise, holes counter-clockwise); each hole goes to the
//!   smallest outer ring that contains it. A counter-clockwise ring that lies
//!   in no outer ring is taken as an outer ring (some tools write all rings
//!   counter-clockwise). Z and M values are dropped.
//! * Lines ([`read_lines`]): `Polyline`, `PolylineZ`, `PolylineM`. **A
//!   multi-part record gives one [`LineFeature`] per part**, all with the
//!   record's `index` and attributes (joining parts would invent segments).
//!   `z` is NaN when the file has none.
//! * Points ([`read_points`]): `Point`, `PointZ`, `PointM` and the multipoint
//!   variants (one [`PointFeature`] per point).
//!
//! Null shapes are skipped, keeping the record numbering in `index`. A
//! missing `.dbf` means no attributes. Shapefiles are read sequentially from
//! the `.shp` (the `.shx` index is not needed).

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use geo::{Coord, LineString, MultiPolygon, Polygon};
use shapefile::{Shape, ShapeReader, ShapeType};

use crate::error::{no_panic, prj_path, read_bytes, read_sidecar, IoError};

pub use crate::attr::AttrValue;

/// Looks up `key` case-insensitively (an exact match wins).
fn lookup<'a>(attrs: &'a BTreeMap<String, AttrValue>, key: &str) -> Option<&'a AttrValue> {
    attrs
        .get(key)
        .or_else(|| attrs.iter().find(|(k, _)| k.eq_ignore_ascii_case(key)).map(|(_, v)| v))
}

/// A polygon feature (one shapefile record).
#[derive(Clone, Debug, PartialEq)]
pub struct PolygonFeature {
    /// 0-based record number in the file.
    pub index: usize,
    /// The `name` attribute (any case), if present and not empty.
    pub name: Option<String>,
    /// the polygon with its holes (world coordinates)
    pub polygon: MultiPolygon<f64>,
    /// the `.dbf` attributes by field name
    pub attrs: BTreeMap<String, AttrValue>,
}

impl PolygonFeature {
    /// Numeric attribute by case-insensitive key; text that parses as a
    /// number counts; empty / `Null` give `None`.
    pub fn number(&self, key: &str) -> Option<f64> {
        lookup(&self.attrs, key).and_then(AttrValue::as_number)
    }
    /// Attribute by case-insensitive key.
    pub fn attr(&self, key: &str) -> Option<&AttrValue> {
        lookup(&self.attrs, key)
    }
}

/// A line feature: one part of a shapefile polyline record.
#[derive(Clone, Debug, PartialEq)]
pub struct LineFeature {
    /// 0-based record number in the file (shared by the parts of a record).
    pub index: usize,
    /// The `name` attribute (any case), if present and not empty.
    pub name: Option<String>,
    /// `[x, y, z]`, z NaN when the file has no z.
    pub points: Vec<[f64; 3]>,
    /// the `.dbf` attributes by field name
    pub attrs: BTreeMap<String, AttrValue>,
}

impl LineFeature {
    /// See [`PolygonFeature::number`].
    pub fn number(&self, key: &str) -> Option<f64> {
        lookup(&self.attrs, key).and_then(AttrValue::as_number)
    }
    /// See [`PolygonFeature::attr`].
    pub fn attr(&self, key: &str) -> Option<&AttrValue> {
        lookup(&self.attrs, key)
    }
}

/// A point feature (one point of a point or multipoint record).
#[derive(Clone, Debug, PartialEq)]
pub struct PointFeature {
    /// 0-based record number in the file.
    pub index: usize,
    /// The `name` attribute (any case), if present and not empty.
    pub name: Option<String>,
    /// `[x, y, z]`, z NaN when the file has no z.
    pub point: [f64; 3],
    /// the `.dbf` attributes by field name
    pub attrs: BTreeMap<String, AttrValue>,
}

impl PointFeature {
    /// See [`PolygonFeature::number`].
    pub fn number(&self, key: &str) -> Option<f64> {
        lookup(&self.attrs, key).and_then(AttrValue::as_number)
    }
    /// See [`PolygonFeature::attr`].
    pub fn attr(&self, key: &str) -> Option<&AttrValue> {
        lookup(&self.attrs, key)
    }
}

// ---------------------------------------------------------------- reading

const REDO: &str = "re-export the shapefile from your GIS";

fn shape_name(t: ShapeType) -> &'static str {
    match t {
        ShapeType::NullShape => "null (empty)",
        ShapeType::Point | ShapeType::PointZ | ShapeType::PointM => "Point",
        ShapeType::Multipoint | ShapeType::MultipointZ | ShapeType::MultipointM => "Multipoint",
        ShapeType::Polyline | ShapeType::PolylineZ | ShapeType::PolylineM => "Polyline",
        ShapeType::Polygon | ShapeType::PolygonZ | ShapeType::PolygonM => "Polygon",
        ShapeType::Multipatch => "Multipatch",
    }
}

fn shp_err(path: &Path, e: shapefile::Error) -> IoError {
    match e {
        shapefile::Error::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            IoError::format(path, format!("the file ends early — it is truncated or corrupt; {REDO}"))
        }
        shapefile::Error::InvalidFileCode(c) => IoError::format(
            path,
            format!("not a shapefile (file code {c}, expected 9994) — give the .shp of an ESRI shapefile"),
        ),
        other => IoError::format(path, format!("corrupt shapefile ({other}) — {REDO}")),
    }
}

/// The sibling with extension `ext`, trying lower then upper case.
fn sibling(path: &Path, ext: &str) -> PathBuf {
    let lower = path.with_extension(ext);
    if !lower.exists() {
        let upper = path.with_extension(ext.to_ascii_uppercase());
        if upper.exists() {
            return upper;
        }
    }
    lower
}

struct RawFile {
    header_type: ShapeType,
    shapes: Vec<Shape>,
    records: Vec<BTreeMap<String, AttrValue>>,
    prj: Option<String>,
}

fn convert_field(v: dbase::FieldValue) -> AttrValue {
    use dbase::FieldValue as F;
    match v {
        F::Character(Some(s)) | F::Memo(s) => {
            let t = s.trim_end_matches(['\0', ' ']).trim_start();
            if t.is_empty() {
                AttrValue::Null
            } else {
                AttrValue::Text(t.to_string())
            }
        }
        F::Character(None) => AttrValue::Null,
        F::Numeric(Some(x)) => AttrValue::Number(x),
        F::Float(Some(x)) => AttrValue::Number(x as f64),
        F::Numeric(None) | F::Float(None) => AttrValue::Null,
        F::Integer(i) => AttrValue::Number(i as f64),
        F::Double(x) | F::Currency(x) => AttrValue::Number(x),
        F::Logical(Some(b)) => AttrValue::Text(if b { "true" } else { "false" }.into()),
        F::Logical(None) => AttrValue::Null,
        F::Date(Some(d)) => AttrValue::Text(format!("{:04}-{:02}-{:02}", d.year(), d.month(), d.day())),
        F::Date(None) => AttrValue::Null,
        F::DateTime(dt) => {
            let (d, t) = (dt.date(), dt.time());
            AttrValue::Text(format!(
                "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}",
                d.year(),
                d.month(),
                d.day(),
                t.hours(),
                t.minutes(),
                t.seconds()
            ))
        }
    }
}

fn read_raw(path: &Path) -> Result<RawFile, IoError> {
    let bytes = read_bytes(path)?;
    let dbf_path = sibling(path, "dbf");
    let dbf = match std::fs::read(&dbf_path) {
        Ok(b) => Some(b),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(IoError::read(&dbf_path, e)),
    };
    let (header_type, shapes) = no_panic(path, "shapefile", || {
        if bytes.len() < 100 {
            return Err(IoError::format(
                path,
                format!(
                    "only {} bytes, a shapefile has a 100-byte header — the file is truncated or not a shapefile; {REDO}",
                    bytes.len()
                ),
            ));
        }
        let mut cur = Cursor::new(&bytes[..]);
        let mut rdr = ShapeReader::new(&mut cur).map_err(|e| shp_err(path, e))?;
        let header = *rdr.header();
        let declared = (header.file_length.max(0) as usize).saturating_mul(2);
        if declared > bytes.len() {
            return Err(IoError::format(
                path,
                format!(
                    "the header declares {declared} bytes but the file has {} — it is truncated; {REDO}",
                    bytes.len()
                ),
            ));
        }
        let mut shapes = Vec::new();
        for (k, s) in rdr.iter_shapes().enumerate() {
            let s = s.map_err(|e| match shp_err(path, e) {
                IoError::Format { msg, .. } => IoError::feature(path, k, msg),
                other => other,
            })?;
            shapes.push(s);
        }
        Ok((header.shape_type, shapes))
    })?;
    let records = match dbf {
        None => vec![BTreeMap::new(); shapes.len()],
        Some(b) => {
            let recs = no_panic(&dbf_path, "dBase", || {
                let mut r = dbase::Reader::new(Cursor::new(b))
                    .map_err(|e| IoError::format(&dbf_path, format!("corrupt attribute table ({e}) — {REDO}")))?;
                let recs = r
                    .read()
                    .map_err(|e| IoError::format(&dbf_path, format!("corrupt attribute table ({e}) — {REDO}")))?;
                Ok(recs)
            })?;
            if recs.len() != shapes.len() {
                return Err(IoError::format(
                    &dbf_path,
                    format!(
                        "has {} records but {} has {} shapes — the .dbf does not belong to this .shp; {REDO}",
                        recs.len(),
                        path.display(),
                        shapes.len()
                    ),
                ));
            }
            recs.into_iter()
                .map(|r| r.into_iter().map(|(k, v)| (k.trim().to_string(), convert_field(v))).collect())
                .collect()
        }
    };
    let prj = read_sidecar(&prj_path(path))?;
    Ok(RawFile {
        header_type,
        shapes,
        records,
        prj,
    })
}

fn name_of(attrs: &BTreeMap<String, AttrValue>) -> Option<String> {
    lookup(attrs, "name").and_then(AttrValue::as_text)
}

fn wrong_type(path: &Path, found: ShapeType, want: &str) -> IoError {
    IoError::format(path, format!("contains {} shapes, {want}", shape_name(found)))
}

const WANT_POLYGONS: &str = "an area (release, entrainment, resistance) must be polygons — redraw it as polygons";
const WANT_LINES: &str = "a line (dam crown, avalanche path) must be polylines — redraw it as a polyline";
const WANT_POINTS: &str = "points are needed here (e.g. the split point) — redraw them as points";

/// Twice the signed area (positive = counter-clockwise).
fn signed_area2(r: &[Coord<f64>]) -> f64 {
    if r.len() < 3 {
        return 0.0;
    }
    let mut s = 0.0;
    for k in 0..r.len() {
        let a = r[k];
        let b = r[(k + 1) % r.len()];
        s += a.x * b.y - b.x * a.y;
    }
    s
}

/// Even-odd point-in-ring test (ray casting).
fn in_ring(p: Coord<f64>, r: &[Coord<f64>]) -> bool {
    let mut inside = false;
    let n = r.len();
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (r[i], r[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Assembles rings (each a list of vertices, closed or not) into polygons.
fn assemble(rings: Vec<Vec<Coord<f64>>>) -> MultiPolygon<f64> {
    struct R {
        pts: Vec<Coord<f64>>,
        area2: f64,
    }
    let rings: Vec<R> = rings
        .into_iter()
        .map(|mut pts| {
            if pts.len() > 1 && pts.first() == pts.last() {
                pts.pop();
            }
            let area2 = signed_area2(&pts);
            R { pts, area2 }
        })
        .filter(|r| r.pts.len() >= 3 && r.area2 != 0.0)
        .collect();
    // clockwise (negative area) = outer in the shapefile convention
    let mut outers: Vec<usize> = (0..rings.len()).filter(|&k| rings[k].area2 < 0.0).collect();
    let mut holes: Vec<usize> = (0..rings.len()).filter(|&k| rings[k].area2 > 0.0).collect();
    if outers.is_empty() {
        outers = std::mem::take(&mut holes);
    }
    let mut owned: Vec<Vec<usize>> = vec![Vec::new(); outers.len()];
    let mut extra_outers = Vec::new();
    for &h in &holes {
        // a vertex of the hole may sit on the outer boundary: use the
        // midpoint of the first edge nudged inside the hole as a probe too
        let probe = |o: usize| {
            let hr = &rings[h].pts;
            hr.iter().take(3).any(|&p| in_ring(p, &rings[o].pts))
        };
        let best = outers
            .iter()
            .enumerate()
            .filter(|(_, &o)| probe(o))
            .min_by(|a, b| rings[*a.1].area2.abs().total_cmp(&rings[*b.1].area2.abs()))
            .map(|(k, _)| k);
        match best {
            Some(k) => owned[k].push(h),
            None => extra_outers.push(h),
        }
    }
    let ls = |k: usize| LineString::from(rings[k].pts.clone());
    let mut polys: Vec<Polygon<f64>> = outers
        .iter()
        .zip(&owned)
        .map(|(&o, hs)| Polygon::new(ls(o), hs.iter().map(|&h| ls(h)).collect()))
        .collect();
    polys.extend(extra_outers.into_iter().map(|h| Polygon::new(ls(h), vec![])));
    MultiPolygon(polys)
}

fn check_finite(path: &Path, k: usize, pts: impl IntoIterator<Item = (f64, f64)>) -> Result<(), IoError> {
    for (x, y) in pts {
        if !(x.is_finite() && y.is_finite()) {
            return Err(IoError::feature(
                path,
                k,
                format!("has a vertex with invalid coordinates ({x}, {y}) — fix the geometry in your GIS"),
            ));
        }
    }
    Ok(())
}

/// Reads polygon features and the `.prj` text. Errors when the file holds
/// other shapes, is corrupt or truncated, or has no polygon.
pub fn read_polygons(path: &Path) -> Result<(Vec<PolygonFeature>, Option<String>), IoError> {
    let raw = read_raw(path)?;
    if !matches!(
        raw.header_type,
        ShapeType::Polygon | ShapeType::PolygonZ | ShapeType::PolygonM | ShapeType::NullShape
    ) {
        return Err(wrong_type(path, raw.header_type, WANT_POLYGONS));
    }
    let mut out = Vec::new();
    for (k, (shape, attrs)) in raw.shapes.into_iter().zip(raw.records).enumerate() {
        let rings: Vec<Vec<Coord<f64>>> = match shape {
            Shape::NullShape => continue,
            Shape::Polygon(p) => p
                .rings()
                .iter()
                .map(|r| r.points().iter().map(|q| Coord { x: q.x, y: q.y }).collect())
                .collect(),
            Shape::PolygonZ(p) => p
                .rings()
                .iter()
                .map(|r| r.points().iter().map(|q| Coord { x: q.x, y: q.y }).collect())
                .collect(),
            Shape::PolygonM(p) => p
                .rings()
                .iter()
                .map(|r| r.points().iter().map(|q| Coord { x: q.x, y: q.y }).collect())
                .collect(),
            other => return Err(wrong_type(path, other.shapetype(), WANT_POLYGONS)),
        };
        check_finite(path, k, rings.iter().flatten().map(|c| (c.x, c.y)))?;
        let polygon = assemble(rings);
        if polygon.0.is_empty() {
            return Err(IoError::feature(
                path,
                k,
                "has no area (its rings have fewer than 3 distinct vertices) — fix or delete it in your GIS",
            ));
        }
        out.push(PolygonFeature {
            index: k,
            name: name_of(&attrs),
            polygon,
            attrs,
        });
    }
    if out.is_empty() {
        return Err(IoError::format(path, "contains no polygons — draw at least one polygon"));
    }
    Ok((out, raw.prj))
}

/// Reads line features (one per part of each polyline record) and the
/// `.prj` text.
pub fn read_lines(path: &Path) -> Result<(Vec<LineFeature>, Option<String>), IoError> {
    let raw = read_raw(path)?;
    if !matches!(
        raw.header_type,
        ShapeType::Polyline | ShapeType::PolylineZ | ShapeType::PolylineM | ShapeType::NullShape
    ) {
        return Err(wrong_type(path, raw.header_type, WANT_LINES));
    }
    let mut out = Vec::new();
    for (k, (shape, attrs)) in raw.shapes.into_iter().zip(raw.records).enumerate() {
        let parts: Vec<Vec<[f64; 3]>> = match shape {
            Shape::NullShape => continue,
            Shape::Polyline(l) => l.parts().iter().map(|p| p.iter().map(|q| [q.x, q.y, f64::NAN]).collect()).collect(),
            Shape::PolylineM(l) => l.parts().iter().map(|p| p.iter().map(|q| [q.x, q.y, f64::NAN]).collect()).collect(),
            Shape::PolylineZ(l) => l.parts().iter().map(|p| p.iter().map(|q| [q.x, q.y, q.z]).collect()).collect(),
            other => return Err(wrong_type(path, other.shapetype(), WANT_LINES)),
        };
        check_finite(path, k, parts.iter().flatten().map(|p| (p[0], p[1])))?;
        let name = name_of(&attrs);
        for points in parts.into_iter().filter(|p| !p.is_empty()) {
            out.push(LineFeature {
                index: k,
                name: name.clone(),
                points,
                attrs: attrs.clone(),
            });
        }
    }
    if out.is_empty() {
        return Err(IoError::format(path, "contains no lines — draw at least one polyline"));
    }
    Ok((out, raw.prj))
}

/// Reads point features (one per point; multipoints give several with the
/// same `index`) and the `.prj` text.
pub fn read_points(path: &Path) -> Result<(Vec<PointFeature>, Option<String>), IoError> {
    let raw = read_raw(path)?;
    use ShapeType as T;
    if !matches!(
        raw.header_type,
        T::Point | T::PointZ | T::PointM | T::Multipoint | T::MultipointZ | T::MultipointM | T::NullShape
    ) {
        return Err(wrong_type(path, raw.header_type, WANT_POINTS));
    }
    let mut out = Vec::new();
    for (k, (shape, attrs)) in raw.shapes.into_iter().zip(raw.records).enumerate() {
        let pts: Vec<[f64; 3]> = match shape {
            Shape::NullShape => continue,
            Shape::Point(p) => vec![[p.x, p.y, f64::NAN]],
            Shape::PointM(p) => vec![[p.x, p.y, f64::NAN]],
            Shape::PointZ(p) => vec![[p.x, p.y, p.z]],
            Shape::Multipoint(m) => m.points().iter().map(|p| [p.x, p.y, f64::NAN]).collect(),
            Shape::MultipointM(m) => m.points().iter().map(|p| [p.x, p.y, f64::NAN]).collect(),
            Shape::MultipointZ(m) => m.points().iter().map(|p| [p.x, p.y, p.z]).collect(),
            other => return Err(wrong_type(path, other.shapetype(), WANT_POINTS)),
        };
        check_finite(path, k, pts.iter().map(|p| (p[0], p[1])))?;
        let name = name_of(&attrs);
        for point in pts {
            out.push(PointFeature {
                index: k,
                name: name.clone(),
                point,
                attrs: attrs.clone(),
            });
        }
    }
    if out.is_empty() {
        return Err(IoError::format(path, "contains no points — draw at least one point"));
    }
    Ok((out, raw.prj))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shp_write::*;
    use geo::{Area, Contains};
    use shapefile::Point;

    fn square(x0: f64, y0: f64, s: f64) -> LineString<f64> {
        LineString::from(vec![(x0, y0), (x0 + s, y0), (x0 + s, y0 + s), (x0, y0 + s), (x0, y0)])
    }

    fn attrs(th: f64, name: &str) -> Vec<(String, AttrValue)> {
        vec![
            ("thickness".into(), AttrValue::Number(th)),
            ("name".into(), AttrValue::Text(name.into())),
        ]
    }

    #[test]
    fn polygon_round_trip_with_hole_attrs_and_prj() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("rel.shp");
        let with_hole = Polygon::new(square(0.0, 0.0, 10.0), vec![square(2.0, 2.0, 3.0)]);
        let plain = Polygon::new(square(100.0, 0.0, 5.0), vec![]);
        let mut a2 = attrs(1.25, "second");
        a2.push(("id".into(), AttrValue::Number(7.0)));
        write_polygons(&p, &[(with_hole, attrs(0.5, "first")), (plain, a2)], Some("PROJCS[\"x\"]")).unwrap();
        for ext in ["shp", "shx", "dbf", "prj", "cpg"] {
            assert!(p.with_extension(ext).exists(), "{ext}");
        }
        let (f, prj) = read_polygons(&p).unwrap();
        assert_eq!(prj.as_deref(), Some("PROJCS[\"x\"]"));
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].index, 0);
        assert_eq!(f[0].name.as_deref(), Some("first"));
        assert_eq!(f[0].number("THICKNESS"), Some(0.5));
        assert_eq!(f[1].number("thickness"), Some(1.25));
        assert_eq!(f[1].number("ID"), Some(7.0));
        assert_eq!(f[0].number("id"), None); // missing -> empty
        assert_eq!(f[0].number("nope"), None);
        assert_eq!(f[0].polygon.0.len(), 1);
        assert_eq!(f[0].polygon.0[0].interiors().len(), 1);
        assert!((f[0].polygon.unsigned_area() - 91.0).abs() < 1e-9);
        assert!(!f[0].polygon.contains(&geo::Point::new(3.0, 3.0)));
        assert!(f[0].polygon.contains(&geo::Point::new(1.0, 1.0)));
        assert!((f[1].polygon.unsigned_area() - 25.0).abs() < 1e-9);
        // a .dbf can be missing
        std::fs::remove_file(p.with_extension("dbf")).unwrap();
        let (f, _) = read_polygons(&p).unwrap();
        assert!(f[0].attrs.is_empty() && f[0].name.is_none());
    }

    #[test]
    fn rings_assembled_by_orientation_and_containment() {
        // two outers (CW), a hole (CCW) inside the second, listed first
        let cw = |x0: f64, s: f64| {
            let mut v: Vec<Coord<f64>> = square(x0, 0.0, s).0;
            v.reverse();
            v
        };
        let ccw = |x0: f64, y0: f64, s: f64| square(x0, y0, s).0;
        let mp = assemble(vec![ccw(21.0, 1.0, 2.0), cw(0.0, 10.0), cw(20.0, 10.0)]);
        assert_eq!(mp.0.len(), 2);
        assert_eq!(mp.0[0].interiors().len(), 0);
        assert_eq!(mp.0[1].interiors().len(), 1);
        // all counter-clockwise: all outers
        let mp = assemble(vec![ccw(0.0, 0.0, 1.0), ccw(5.0, 0.0, 1.0)]);
        assert_eq!(mp.0.len(), 2);
        // a CCW ring outside every outer is an outer
        let mp = assemble(vec![cw(0.0, 1.0), ccw(50.0, 0.0, 1.0)]);
        assert_eq!(mp.0.len(), 2);
        // degenerate rings are dropped
        assert!(assemble(vec![vec![Coord { x: 0.0, y: 0.0 }, Coord { x: 1.0, y: 1.0 }]])
            .0
            .is_empty());
    }

    #[test]
    fn text_numbers_and_nulls() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("t.shp");
        let feats = vec![
            (
                Polygon::new(square(0.0, 0.0, 1.0), vec![]),
                vec![("d".to_string(), AttrValue::Text(" 1.5 ".into()))],
            ),
            (
                Polygon::new(square(2.0, 0.0, 1.0), vec![]),
                vec![("d".to_string(), AttrValue::Null)],
            ),
            (
                Polygon::new(square(4.0, 0.0, 1.0), vec![]),
                vec![("d".to_string(), AttrValue::Number(2.0))],
            ),
            (
                Polygon::new(square(6.0, 0.0, 1.0), vec![]),
                vec![("d".to_string(), AttrValue::Text("".into()))],
            ),
        ];
        write_polygons(&p, &feats, None).unwrap();
        let (f, prj) = read_polygons(&p).unwrap();
        assert!(prj.is_none());
        assert_eq!(f[0].number("d"), Some(1.5));
        assert_eq!(f[1].number("d"), None);
        assert_eq!(f[2].number("D"), Some(2.0));
        assert_eq!(f[3].number("d"), None);
        assert_eq!(AttrValue::Text("0,3".into()).as_number(), Some(0.3));
        assert_eq!(AttrValue::Text("abc".into()).as_number(), None);
        assert_eq!(AttrValue::Number(f64::NAN).as_number(), None);
    }

    #[test]
    fn lines_round_trip_with_and_without_z() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("dam.shp");
        let l1 = vec![[0.0, 0.0, 10.0], [5.0, 1.0, 11.5], [9.0, 3.0, 12.0]];
        let l2 = vec![[1.0, 1.0, 1.0], [2.0, 2.0, 2.0]];
        write_lines(
            &p,
            &[
                (l1.clone(), vec![("name".into(), AttrValue::Text("dam".into()))]),
                (l2.clone(), vec![]),
            ],
            None,
        )
        .unwrap();
        let (f, _) = read_lines(&p).unwrap();
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].points, l1);
        assert_eq!(f[0].name.as_deref(), Some("dam"));
        assert_eq!(f[1].points, l2);
        assert_eq!(f[1].index, 1);
        let q = d.path().join("flat.shp");
        write_lines(&q, &[(vec![[0.0, 0.0, f64::NAN], [1.0, 0.0, f64::NAN]], vec![])], None).unwrap();
        let (f, _) = read_lines(&q).unwrap();
        assert!(f[0].points[1][2].is_nan());
        assert_eq!(f[0].points[1][0], 1.0);
        assert_eq!(f[0].number("id"), Some(0.0));
        // mixed z is an error
        assert!(write_lines(&q, &[(vec![[0.0, 0.0, 1.0], [1.0, 0.0, f64::NAN]], vec![])], None).is_err());
        assert!(write_lines(&q, &[(vec![[0.0, 0.0, 1.0]], vec![])], None).is_err());
    }

    #[test]
    fn multipart_line_gives_one_feature_per_part() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("mp.shp");
        let l = shapefile::Polyline::with_parts(vec![
            vec![Point::new(0.0, 0.0), Point::new(1.0, 0.0)],
            vec![Point::new(5.0, 5.0), Point::new(6.0, 5.0), Point::new(7.0, 6.0)],
        ]);
        let a: &[(String, AttrValue)] = &[("k".into(), AttrValue::Number(3.0))];
        write_shapefile(&p, &[l], &[a], None).unwrap();
        let (f, _) = read_lines(&p).unwrap();
        assert_eq!(f.len(), 2);
        assert_eq!((f[0].index, f[1].index), (0, 0));
        assert_eq!(f[1].points.len(), 3);
        assert_eq!(f[1].number("k"), Some(3.0));
    }

    #[test]
    fn points_round_trip() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("pt.shp");
        write_points(&p, &[([1.0, 2.0, 3.0], vec![]), ([4.0, 5.0, 6.0], vec![])], None).unwrap();
        let (f, _) = read_points(&p).unwrap();
        assert_eq!(f[1].point, [4.0, 5.0, 6.0]);
        assert!(read_polygons(&p).unwrap_err().to_string().contains("contains Point shapes"));
    }

    #[test]
    fn wrong_types_and_corrupt_files_are_clear_errors() {
        let d = tempfile::tempdir().unwrap();
        let poly = d.path().join("relKot.shp");
        write_polygons(&poly, &[(Polygon::new(square(0.0, 0.0, 1.0), vec![]), vec![])], None).unwrap();
        let line = d.path().join("line.shp");
        write_lines(&line, &[(vec![[0.0, 0.0, f64::NAN], [1.0, 1.0, f64::NAN]], vec![])], None).unwrap();
        let e = read_polygons(&line).unwrap_err().to_string();
        assert!(
            e.contains("line.shp") && e.contains("contains Polyline shapes") && e.contains("polygons"),
            "{e}"
        );
        let e = read_lines(&poly).unwrap_err().to_string();
        assert!(e.contains("relKot.shp") && e.contains("contains Polygon shapes"), "{e}");
        // missing
        assert!(matches!(
            read_polygons(&d.path().join("none.shp")).unwrap_err(),
            IoError::Read { .. }
        ));
        // truncations of a valid file: error, never a panic
        let big = d.path().join("big.shp");
        let feats: Vec<_> = (0..5)
            .map(|k| {
                (
                    Polygon::new(square(k as f64 * 10.0, 0.0, 5.0), vec![square(k as f64 * 10.0 + 1.0, 1.0, 1.0)]),
                    attrs(1.0, "n"),
                )
            })
            .collect();
        write_polygons(&big, &feats, None).unwrap();
        let bytes = std::fs::read(&big).unwrap();
        let t = d.path().join("t.shp");
        std::fs::copy(big.with_extension("dbf"), t.with_extension("dbf")).unwrap();
        for cut in 0..bytes.len() - 1 {
            std::fs::write(&t, &bytes[..cut]).unwrap();
            assert!(read_polygons(&t).is_err(), "cut {cut}");
        }
        for k in 0..bytes.len() {
            let mut b = bytes.clone();
            b[k] ^= 0x5a;
            std::fs::write(&t, &b).unwrap();
            let _ = read_polygons(&t);
        }
        std::fs::write(&t, b"garbage garbage").unwrap();
        assert!(read_polygons(&t).is_err());
        // dbf with a different record count
        std::fs::write(&t, &bytes).unwrap();
        std::fs::copy(poly.with_extension("dbf"), t.with_extension("dbf")).unwrap();
        let e = read_polygons(&t).unwrap_err().to_string();
        assert!(e.contains("records"), "{e}");
        // corrupt dbf
        std::fs::write(t.with_extension("dbf"), b"\x03garbage").unwrap();
        assert!(read_polygons(&t).is_err());
    }

    #[test]
    fn writer_input_errors() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("w.shp");
        assert!(write_polygons(&p, &[], None).is_err());
        let sq = Polygon::new(square(0.0, 0.0, 1.0), vec![]);
        let long = vec![("averyveryverylongname".to_string(), AttrValue::Number(1.0))];
        assert!(write_polygons(&p, &[(sq.clone(), long)], None).is_err());
        let degenerate = Polygon::new(LineString::from(vec![(0.0, 0.0), (1.0, 1.0)]), vec![]);
        assert!(write_polygons(&p, &[(degenerate, vec![])], None).is_err());
        let dup = vec![("a".to_string(), AttrValue::Null), ("A".to_string(), AttrValue::Null)];
        assert!(write_polygons(&p, &[(sq, dup)], None).is_err());
        assert!(!p.exists());
    }
}
