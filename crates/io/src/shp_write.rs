//! Writing ESRI shapefiles (`.shp` + `.shx` + `.dbf`, and the `.prj` when a CRS is given), on
//! the `shapefile` and `dbase` crates: polygons ([`write_polygons`], [`write_multipolygons`]),
//! lines ([`write_lines`]) and points ([`write_points`]), each file written atomically. The
//! reading side is `shp.rs`.

use std::io::Cursor;
use std::path::Path;

use geo::{LineString, MultiPolygon, Polygon};
use shapefile::{Point, PointZ, PolygonRing, ShapeWriter, NO_DATA};

use crate::atomic::write_atomic;
use crate::attr::AttrValue;
use crate::error::IoError;

/// Attributes of a feature to write: `(field name, value)` pairs.
pub type Attrs = Vec<(String, AttrValue)>;
/// A polygon to write with [`write_polygons`].
pub type PolygonInput = (Polygon<f64>, Attrs);
/// A line (`[x, y, z]` points) to write with [`write_lines`].
pub type LineInput = (Vec<[f64; 3]>, Attrs);
/// A point to write with [`write_points`].
pub type PointInput = ([f64; 3], Attrs);

enum FieldKind {
    Number { decimals: u8 },
    Text { len: u8 },
}

struct FieldSpec {
    name: String,
    kind: FieldKind,
}

/// Numeric fields are `N(24, d)` like GDAL's default for reals.
const NUM_WIDTH: u8 = 24;

/// Builds the attribute table schema: fields in order of first appearance,
/// numeric when every non-null value is a number, else character.
fn schema(path: &Path, attrs: &[&[(String, AttrValue)]]) -> Result<Vec<FieldSpec>, IoError> {
    let mut names: Vec<String> = Vec::new();
    for (k, a) in attrs.iter().enumerate() {
        for (i, (n, _)) in a.iter().enumerate() {
            if n.is_empty() || n.len() > 10 || !n.is_ascii() || n.contains('\0') {
                return Err(IoError::invalid(
                    path,
                    format!("feature {k}: attribute name '{n}' must be 1 to 10 ASCII characters (a .dbf limit) — shorten it"),
                ));
            }
            if a[..i].iter().any(|(m, _)| m.eq_ignore_ascii_case(n)) {
                return Err(IoError::invalid(path, format!("feature {k}: attribute '{n}' is given twice")));
            }
            match names.iter().find(|m| m.eq_ignore_ascii_case(n)) {
                Some(m) if m != n => {
                    return Err(IoError::invalid(
                        path,
                        format!("feature {k}: attribute '{n}' differs only in case from '{m}' of an earlier feature — use one spelling"),
                    ))
                }
                Some(_) => {}
                None => names.push(n.clone()),
            }
        }
    }
    let mut out = Vec::new();
    for n in names {
        let vals: Vec<&AttrValue> = attrs
            .iter()
            .filter_map(|a| a.iter().find(|(m, _)| *m == n).map(|(_, v)| v))
            .collect();
        let all_num = vals.iter().all(|v| matches!(v, AttrValue::Number(_) | AttrValue::Null));
        let kind = if all_num {
            let mut int_digits = 1usize;
            for v in &vals {
                if let AttrValue::Number(x) = v {
                    if x.is_finite() {
                        let a = x.abs().trunc();
                        let d = if a < 1.0 { 1 } else { format!("{a:.0}").len() };
                        int_digits = int_digits.max(d);
                    }
                }
            }
            if int_digits > (NUM_WIDTH - 2) as usize {
                return Err(IoError::invalid(
                    path,
                    format!("attribute '{n}' has a value too large for a .dbf numeric field"),
                ));
            }
            let decimals = (NUM_WIDTH as usize - 2 - int_digits).min(15) as u8;
            FieldKind::Number { decimals }
        } else {
            let mut len = 1usize;
            for v in &vals {
                if let Some(s) = v.as_text() {
                    len = len.max(s.len());
                }
            }
            if len > 254 {
                return Err(IoError::invalid(
                    path,
                    format!("attribute '{n}' has a text of {len} bytes, a .dbf field holds at most 254 — shorten it"),
                ));
            }
            FieldKind::Text { len: len as u8 }
        };
        out.push(FieldSpec { name: n, kind });
    }
    Ok(out)
}

/// Writes `.shp`, `.shx`, `.dbf` (+ `.cpg`, + `.prj`) from shapes of one type.
pub(crate) fn write_shapefile<S: shapefile::record::EsriShape>(
    path: &Path,
    shapes: &[S],
    attrs: &[&[(String, AttrValue)]],
    prj: Option<&str>,
) -> Result<(), IoError> {
    if shapes.is_empty() {
        return Err(IoError::invalid(path, "no features to write — a shapefile needs at least one"));
    }
    let mut fields = schema(path, attrs)?;
    let add_id = fields.is_empty();
    if add_id {
        // a .dbf needs at least one field; GDAL adds an id too
        fields.push(FieldSpec {
            name: "id".into(),
            kind: FieldKind::Number { decimals: 0 },
        });
    }
    let enc_err = |e: String| IoError::invalid(path, format!("the shapefile encoder failed: {e}"));
    let mut shp = Cursor::new(Vec::new());
    let mut shx = Cursor::new(Vec::new());
    let mut dbf = Cursor::new(Vec::new());
    {
        let mut builder = dbase::TableWriterBuilder::new();
        for f in &fields {
            let name = dbase::FieldName::try_from(f.name.as_str()).map_err(|e| enc_err(e.to_string()))?;
            builder = match f.kind {
                FieldKind::Number { decimals } => builder.add_numeric_field(name, NUM_WIDTH, decimals),
                FieldKind::Text { len } => builder.add_character_field(name, len),
            };
        }
        let mut tw = builder.build_with_dest(&mut dbf);
        let mut sw = ShapeWriter::with_shx(&mut shp, &mut shx);
        for (k, s) in shapes.iter().enumerate() {
            sw.write_shape(s).map_err(|e| enc_err(e.to_string()))?;
            let mut rec = dbase::Record::default();
            for f in &fields {
                let v = if add_id {
                    AttrValue::Number(k as f64)
                } else {
                    attrs[k]
                        .iter()
                        .find(|(n, _)| *n == f.name)
                        .map(|(_, v)| v.clone())
                        .unwrap_or(AttrValue::Null)
                };
                let fv = match f.kind {
                    FieldKind::Number { .. } => dbase::FieldValue::Numeric(v.as_number().filter(|x| x.is_finite())),
                    FieldKind::Text { .. } => dbase::FieldValue::Character(v.as_text()),
                };
                rec.insert(f.name.clone(), fv);
            }
            tw.write_record(&rec).map_err(|e| enc_err(e.to_string()))?;
        }
        sw.finalize().map_err(|e| enc_err(e.to_string()))?;
        tw.finalize().map_err(|e| enc_err(e.to_string()))?;
    }
    write_atomic(&path.with_extension("dbf"), dbf.get_ref())?;
    write_atomic(&path.with_extension("cpg"), b"UTF-8")?;
    write_atomic(&path.with_extension("shx"), shx.get_ref())?;
    if let Some(p) = prj {
        write_atomic(&path.with_extension("prj"), p.as_bytes())?;
    }
    write_atomic(path, shp.get_ref())?;
    Ok(())
}

fn ring_points(path: &Path, k: usize, ls: &LineString<f64>) -> Result<Vec<Point>, IoError> {
    let pts: Vec<Point> = ls.0.iter().map(|c| Point::new(c.x, c.y)).collect();
    if pts.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
        return Err(IoError::invalid(path, format!("feature {k}: a vertex has non-finite coordinates")));
    }
    let mut distinct = pts.clone();
    distinct.dedup();
    if distinct.len() > 1 && distinct.first() == distinct.last() {
        distinct.pop();
    }
    if distinct.len() < 3 {
        return Err(IoError::invalid(
            path,
            format!("feature {k}: a ring has fewer than 3 distinct vertices"),
        ));
    }
    Ok(pts)
}

/// Writes polygons with attributes (numbers as numeric fields, text as
/// character fields; a feature lacking an attribute gets an empty value)
/// as `.shp`/`.shx`/`.dbf`/`.cpg`, plus `.prj` when given. Each file is
/// written atomically. Without any attribute an `id` field is added.
pub fn write_polygons(path: &Path, feats: &[PolygonInput], prj: Option<&str>) -> Result<(), IoError> {
    let multi: Vec<(MultiPolygon<f64>, Attrs)> = feats.iter().map(|(p, a)| (MultiPolygon(vec![p.clone()]), a.clone())).collect();
    write_multipolygons(path, &multi, prj)
}

/// Writes multi-part polygons with attributes, one record per feature holding the rings of
/// all its parts (e.g. features read with [`read_polygons`](crate::read_polygons), written again), like
/// [`write_polygons`].
pub fn write_multipolygons(path: &Path, feats: &[(MultiPolygon<f64>, Attrs)], prj: Option<&str>) -> Result<(), IoError> {
    let mut shapes = Vec::with_capacity(feats.len());
    for (k, (mp, _)) in feats.iter().enumerate() {
        let mut rings = vec![];
        for poly in &mp.0 {
            rings.push(PolygonRing::Outer(ring_points(path, k, poly.exterior())?));
            for h in poly.interiors() {
                rings.push(PolygonRing::Inner(ring_points(path, k, h)?));
            }
        }
        if rings.is_empty() {
            return Err(IoError::invalid(path, format!("feature {k}: has no polygon to write")));
        }
        shapes.push(shapefile::Polygon::with_rings(rings));
    }
    let attrs: Vec<&[(String, AttrValue)]> = feats.iter().map(|(_, a)| a.as_slice()).collect();
    write_shapefile(path, &shapes, &attrs, prj)
}

/// Writes polylines (`[x, y, z]` points; `PolylineZ` when every z is finite,
/// `Polyline` when every z is NaN) with attributes, like [`write_polygons`].
pub fn write_lines(path: &Path, feats: &[LineInput], prj: Option<&str>) -> Result<(), IoError> {
    let all_z = feats.iter().flat_map(|(p, _)| p).all(|p| p[2].is_finite());
    let no_z = feats.iter().flat_map(|(p, _)| p).all(|p| p[2].is_nan());
    if !all_z && !no_z {
        return Err(IoError::invalid(
            path,
            "some points have a z value and others not — give z for all points or none",
        ));
    }
    for (k, (pts, _)) in feats.iter().enumerate() {
        if pts.len() < 2 {
            return Err(IoError::invalid(
                path,
                format!("feature {k}: a line needs at least 2 points, it has {}", pts.len()),
            ));
        }
        if pts.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(IoError::invalid(path, format!("feature {k}: a point has non-finite coordinates")));
        }
    }
    let attrs: Vec<&[(String, AttrValue)]> = feats.iter().map(|(_, a)| a.as_slice()).collect();
    if all_z && !feats.is_empty() {
        let shapes: Vec<shapefile::PolylineZ> = feats
            .iter()
            .map(|(p, _)| shapefile::PolylineZ::new(p.iter().map(|q| PointZ::new(q[0], q[1], q[2], NO_DATA)).collect()))
            .collect();
        write_shapefile(path, &shapes, &attrs, prj)
    } else {
        let shapes: Vec<shapefile::Polyline> = feats
            .iter()
            .map(|(p, _)| shapefile::Polyline::new(p.iter().map(|q| Point::new(q[0], q[1])).collect()))
            .collect();
        write_shapefile(path, &shapes, &attrs, prj)
    }
}

/// Writes points (`PointZ` when every z is finite, else `Point`).
pub fn write_points(path: &Path, feats: &[PointInput], prj: Option<&str>) -> Result<(), IoError> {
    if feats.iter().any(|(p, _)| !(p[0].is_finite() && p[1].is_finite())) {
        return Err(IoError::invalid(path, "a point has non-finite coordinates"));
    }
    let attrs: Vec<&[(String, AttrValue)]> = feats.iter().map(|(_, a)| a.as_slice()).collect();
    if !feats.is_empty() && feats.iter().all(|(p, _)| p[2].is_finite()) {
        let shapes: Vec<PointZ> = feats.iter().map(|(p, _)| PointZ::new(p[0], p[1], p[2], NO_DATA)).collect();
        write_shapefile(path, &shapes, &attrs, prj)
    } else {
        let shapes: Vec<Point> = feats.iter().map(|(p, _)| Point::new(p[0], p[1])).collect();
        write_shapefile(path, &shapes, &attrs, prj)
    }
}
