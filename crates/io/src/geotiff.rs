//! GeoTIFF reader and writer (single band), on the `tiff` crate plus a small
//! GeoKey layer.
//!
//! Reading: sample formats u8/i8/u16/i16/u32/i32/u64/i64/f32/f64; strips or
//! tiles; no compression, Deflate, LZW, PackBits (whatever `tiff` decodes),
//! with horizontal or floating-point predictors. Georeferencing from
//! `ModelPixelScaleTag` (33550) + `ModelTiepointTag` (33922), or
//! `ModelTransformationTag` (34264) without rotation. `GTRasterTypeGeoKey`
//! (1025) decides whether the tiepoint is the upper-left corner of the
//! upper-left pixel (`PixelIsArea`, 1, the default) or its centre
//! (`PixelIsPoint`, 2). `GDAL_NODATA` (42113) values become NaN. The GeoKey
//! tags (34735/34736/34737) are kept raw in [`Crs::geokeys`].
//!
//! Writing: float32 (or float64, [`write_tif_as`]), Deflate, northern row
//! first, `PixelIsArea` tiepoint at the upper-left corner, `GDAL_NODATA`
//! "-9999" (NaN written as -9999), GeoKeys copied from the [`Crs`].

use std::io::Cursor;
use std::path::Path;

use lawine_terrain::{Crs, GeoKeys, GridGeom, Raster};
use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::encoder::{colortype, Compression, DeflateLevel, TiffEncoder};
use tiff::tags::Tag;
use tiff::{ColorType, TiffError};

use crate::asc::check_raster;
use crate::atomic::write_atomic;
use crate::error::{no_panic, prj_path, read_bytes, read_sidecar, IoError};

/// GeoKey id of `GTRasterTypeGeoKey`.
pub const GT_RASTER_TYPE_GEO_KEY: u16 = 1025;
/// GeoKey id of `ProjectedCSTypeGeoKey` (the EPSG code of a projected CRS).
pub const PROJECTED_CS_TYPE_GEO_KEY: u16 = 3072;
/// `GTRasterTypeGeoKey` value: the tiepoint is a pixel corner.
pub const RASTER_PIXEL_IS_AREA: u16 = 1;
/// `GTRasterTypeGeoKey` value: the tiepoint is a pixel centre.
pub const RASTER_PIXEL_IS_POINT: u16 = 2;
/// Value written for missing cells (declared in `GDAL_NODATA`).
pub const TIF_NODATA: f64 = -9999.0;

const REDO: &str = "re-export it as a single-band GeoTIFF (e.g. gdal_translate -of GTiff -co COMPRESS=DEFLATE in out.tif)";

/// Sample format of a written GeoTIFF.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TifSampleFormat {
    /// IEEE float32 (7 significant digits; the common choice for results).
    #[default]
    F32,
    /// IEEE float64 (lossless for `f64` rasters).
    F64,
}

fn tiff_err(path: &Path, e: TiffError) -> IoError {
    match e {
        TiffError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => IoError::format(
            path,
            format!("the file ends early ({io}) — it is truncated; copy it again or {REDO}"),
        ),
        TiffError::UnsupportedError(u) => IoError::format(path, format!("uses a TIFF feature that is not supported ({u}) — {REDO}")),
        TiffError::LimitsExceeded => IoError::format(
            path,
            "the image is too large to decode in memory — crop it to the avalanche area first (gdal_translate -projwin)",
        ),
        other => IoError::format(path, format!("not a valid TIFF file or corrupt ({other}) — {REDO}")),
    }
}

/// The value of a tag as f64s, accepting any numeric TIFF type.
fn value_f64s(v: tiff::decoder::ifd::Value) -> Option<Vec<f64>> {
    use tiff::decoder::ifd::Value as V;
    fn one(v: &V) -> Option<f64> {
        Some(match *v {
            V::Double(x) => x,
            V::Float(x) => x as f64,
            V::Byte(x) => x as f64,
            V::Short(x) => x as f64,
            V::SignedByte(x) => x as f64,
            V::SignedShort(x) => x as f64,
            V::Signed(x) => x as f64,
            V::SignedBig(x) => x as f64,
            V::Unsigned(x) => x as f64,
            V::UnsignedBig(x) => x as f64,
            V::Rational(n, d) if d != 0 => n as f64 / d as f64,
            V::SRational(n, d) if d != 0 => n as f64 / d as f64,
            _ => return None,
        })
    }
    match v {
        V::List(l) => l.iter().map(one).collect(),
        other => one(&other).map(|x| vec![x]),
    }
}

fn find_f64s<R: std::io::Read + std::io::Seek>(
    path: &Path,
    dec: &mut Decoder<R>,
    tag: Tag,
    name: &str,
) -> Result<Option<Vec<f64>>, IoError> {
    match dec.find_tag(tag).map_err(|e| tiff_err(path, e))? {
        None => Ok(None),
        Some(v) => value_f64s(v).map(Some).ok_or_else(|| {
            IoError::georef(
                path,
                format!("the {name} tag does not hold numbers — the georeferencing is corrupt; {REDO}"),
            )
        }),
    }
}

/// Value of a short GeoKey stored inline in the directory (`location` 0).
pub fn geokey_short(directory: &[u16], key: u16) -> Option<u16> {
    let n = *directory.get(3)? as usize;
    (0..n).find_map(|k| {
        let e = directory.get(4 + 4 * k..8 + 4 * k)?;
        (e[0] == key && e[1] == 0).then_some(e[3])
    })
}

/// Sets (or adds) an inline short GeoKey, keeping the keys sorted.
fn set_geokey_short(directory: &mut Vec<u16>, key: u16, value: u16) {
    if directory.len() < 4 {
        *directory = vec![1, 1, 0, 0];
    }
    let n = (directory[3] as usize).min((directory.len() - 4) / 4);
    for k in 0..n {
        let b = 4 + 4 * k;
        if directory[b] == key {
            directory[b + 1] = 0;
            directory[b + 2] = 1;
            directory[b + 3] = value;
            return;
        }
    }
    let pos = (0..n).find(|&k| directory[4 + 4 * k] > key).unwrap_or(n);
    let b = 4 + 4 * pos;
    directory.splice(b..b, [key, 0, 1, value]);
    directory[3] = (n + 1) as u16;
    directory.truncate(4 + 4 * (n + 1));
}

/// Converts the decoded samples to f64 and replaces `nodata` with NaN.
fn samples_to_f64(img: DecodingResult, nodata: Option<f64>) -> Result<Vec<f64>, &'static str> {
    fn conv<T: Copy>(v: Vec<T>, f: impl Fn(T) -> f64, nd: Option<f64>) -> Vec<f64> {
        match nd {
            Some(nd) if !nd.is_nan() => v.into_iter().map(f).map(|x| if x == nd { f64::NAN } else { x }).collect(),
            _ => v.into_iter().map(f).collect(),
        }
    }
    Ok(match img {
        DecodingResult::U8(v) => conv(v, f64::from, nodata),
        DecodingResult::I8(v) => conv(v, f64::from, nodata),
        DecodingResult::U16(v) => conv(v, f64::from, nodata),
        DecodingResult::I16(v) => conv(v, f64::from, nodata),
        DecodingResult::U32(v) => conv(v, f64::from, nodata),
        DecodingResult::I32(v) => conv(v, f64::from, nodata),
        DecodingResult::U64(v) => conv(v, |x| x as f64, nodata),
        DecodingResult::I64(v) => conv(v, |x| x as f64, nodata),
        DecodingResult::F64(v) => conv(v, |x| x, nodata),
        DecodingResult::F32(v) => {
            // compare in f32 so that e.g. "-3.4028234663852886e+38" matches
            let nd32 = nodata.map(|x| x as f32);
            v.into_iter()
                .map(|x| {
                    if nd32.is_some_and(|n| !n.is_nan() && x == n) {
                        f64::NAN
                    } else {
                        x as f64
                    }
                })
                .collect()
        }
        DecodingResult::F16(v) => conv(v, |x| f64::from(f32::from(x)), nodata),
        #[allow(unreachable_patterns)]
        _ => return Err("an unsupported sample type"),
    })
}

/// Reads a single-band GeoTIFF. See the module documentation.
pub fn read_tif(path: &Path) -> Result<(Raster<f64>, Crs), IoError> {
    let bytes = read_bytes(path)?;
    let (raster, geokeys) = no_panic(path, "TIFF", || decode_tif(path, &bytes))?;
    let crs = Crs {
        wkt: read_sidecar(&prj_path(path))?,
        geokeys,
    };
    Ok((raster, crs))
}

fn decode_tif(path: &Path, bytes: &[u8]) -> Result<(Raster<f64>, Option<GeoKeys>), IoError> {
    let te = |e| tiff_err(path, e);
    let mut limits = Limits::default();
    limits.decoding_buffer_size = usize::try_from(2u64 << 30).unwrap_or(usize::MAX); // 2 GiB: a 16000^2 f64 DEM
    limits.intermediate_buffer_size = 1 << 30;
    let mut dec = Decoder::new(Cursor::new(bytes)).map_err(te)?.with_limits(limits);
    let (w, h) = dec.dimensions().map_err(te)?;
    let (w, h) = (w as usize, h as usize);
    match dec.colortype().map_err(te)? {
        ColorType::Gray(_) | ColorType::Multiband { num_samples: 1, .. } => {}
        ColorType::Palette(_) => {
            return Err(IoError::format(
                path,
                format!("is a palette (colour-mapped) image, not a grid of values — {REDO}"),
            ))
        }
        other => {
            return Err(IoError::format(
                path,
                format!("has several bands ({other:?}), a DEM or result must be a single band — extract one with gdal_translate -b 1"),
            ))
        }
    }

    // Georeferencing tags.
    let scale = find_f64s(path, &mut dec, Tag::ModelPixelScaleTag, "ModelPixelScale")?;
    let tie = find_f64s(path, &mut dec, Tag::ModelTiepointTag, "ModelTiepoint")?;
    let trans = find_f64s(path, &mut dec, Tag::ModelTransformationTag, "ModelTransformation")?;
    let dir = match dec.find_tag(Tag::GeoKeyDirectoryTag).map_err(te)? {
        None => None,
        Some(v) => Some(v.into_u16_vec().map_err(|_| {
            IoError::georef(
                path,
                format!("the GeoKeyDirectory tag is not a list of shorts — the georeferencing is corrupt; {REDO}"),
            )
        })?),
    };
    let geokeys = match dir {
        None => None,
        Some(directory) => {
            let doubles = find_f64s(path, &mut dec, Tag::GeoDoubleParamsTag, "GeoDoubleParams")?.unwrap_or_default();
            let ascii = match dec.find_tag(Tag::GeoAsciiParamsTag).map_err(te)? {
                None => String::new(),
                Some(v) => v.into_string().map_err(|_| {
                    IoError::georef(
                        path,
                        format!("the GeoAsciiParams tag is not text — the georeferencing is corrupt; {REDO}"),
                    )
                })?,
            };
            Some(GeoKeys { directory, doubles, ascii })
        }
    };
    let nodata = match dec.find_tag(Tag::GdalNodata).map_err(te)? {
        None => None,
        Some(v) => {
            let s = v
                .into_string()
                .map_err(|_| IoError::format(path, format!("the GDAL_NODATA tag (42113) is not text — {REDO}")))?;
            let t = s.trim().trim_matches(char::from(0)).trim();
            if t.is_empty() {
                None
            } else {
                Some(t.parse::<f64>().map_err(|_| {
                    IoError::format(
                        path,
                        format!("the GDAL_NODATA tag holds '{t}', not a number — fix it (gdal_edit -a_nodata) or {REDO}"),
                    )
                })?)
            }
        }
    };
    let pixel_is_point = geokeys
        .as_ref()
        .and_then(|g| geokey_short(&g.directory, GT_RASTER_TYPE_GEO_KEY))
        .is_some_and(|v| v == RASTER_PIXEL_IS_POINT);

    // (x, y) of raster point (0, 0), x step per column, y step *down* per row.
    let (x0, y0, sx, sy) = if let Some(t) = trans.as_ref().filter(|t| t.len() >= 8) {
        let (a, b, d, e, f, hh) = (t[0], t[1], t[3], t[4], t[5], t[7]);
        let size = a.abs().max(f.abs());
        if b.abs() > 1e-9 * size || e.abs() > 1e-9 * size {
            return Err(IoError::georef(
                path,
                "the raster is rotated or sheared (ModelTransformation with off-diagonal terms) — warp it to a north-up grid first (gdalwarp)",
            ));
        }
        (d, hh, a, -f)
    } else if let (Some(s), Some(t)) = (scale.as_ref(), tie.as_ref()) {
        if s.len() < 2 || t.len() < 6 {
            return Err(IoError::georef(
                path,
                format!(
                    "ModelPixelScale/ModelTiepoint have too few values ({} and {}) — the georeferencing is corrupt; {REDO}",
                    s.len(),
                    t.len()
                ),
            ));
        }
        if t.len() > 6 {
            // Several tiepoints without a scale would be a warp grid; with a
            // scale GDAL uses the first one, so do we.
        }
        (t[3] - t[0] * s[0], t[4] + t[1] * s[1], s[0], s[1])
    } else {
        return Err(IoError::georef(
            path,
            "has no georeferencing (needs ModelPixelScale + ModelTiepoint or ModelTransformation tags) — georeference it (gdal_translate -a_ullr ... -a_srs ...) or provide an ESRI ASCII grid",
        ));
    };
    if !(x0.is_finite() && y0.is_finite() && sx.is_finite() && sy.is_finite()) || sx <= 0.0 || sy == 0.0 {
        return Err(IoError::georef(
            path,
            format!("invalid pixel size ({sx}, {sy}) or origin ({x0}, {y0}) — the georeferencing is corrupt; {REDO}"),
        ));
    }
    if ((sx - sy.abs()) / sx).abs() > 1e-9 {
        return Err(IoError::georef(
            path,
            format!(
                "the cells are not square (pixel size {sx} x {}) — resample to square cells first (gdalwarp -tr {sx} {sx})",
                sy.abs()
            ),
        ));
    }
    let csz = sx;
    // Centre of the first stored pixel.
    let (cx0, cy0) = if pixel_is_point { (x0, y0) } else { (x0 + 0.5 * sx, y0 - 0.5 * sy) };
    let north_up = sy > 0.0;
    let xll = cx0;
    let yll = if north_up { cy0 - (h.saturating_sub(1)) as f64 * sy } else { cy0 };

    let img = dec.read_image().map_err(te)?;
    let vals = samples_to_f64(img, nodata).map_err(|what| IoError::format(path, format!("holds {what} — {REDO}")))?;
    let n = w
        .checked_mul(h)
        .ok_or_else(|| IoError::format(path, "the image dimensions overflow — the file is corrupt"))?;
    if vals.len() < n {
        return Err(IoError::format(
            path,
            format!(
                "decoded {} samples for a {w} x {h} image — the file is truncated or corrupt; {REDO}",
                vals.len()
            ),
        ));
    }
    let data = if north_up {
        let mut data = Vec::with_capacity(n);
        for j in 0..h {
            let r = h - 1 - j;
            data.extend_from_slice(&vals[r * w..(r + 1) * w]);
        }
        data
    } else {
        let mut v = vals;
        v.truncate(n);
        v
    };
    Ok((
        Raster {
            geom: GridGeom::new(w, h, xll, yll, csz),
            data,
        },
        geokeys,
    ))
}

/// Writes a single-band float32 GeoTIFF (see [`write_tif_as`]).
pub fn write_tif(path: &Path, r: &Raster<f64>, crs: &Crs) -> Result<(), IoError> {
    write_tif_as(path, r, crs, TifSampleFormat::F32)
}

/// Encodes a raster as GeoTIFF bytes (Deflate, northern row first).
pub fn encode_tif(r: &Raster<f64>, crs: &Crs, format: TifSampleFormat) -> Result<Vec<u8>, TiffError> {
    let g = &r.geom;
    let (w, h) = (g.ncols, g.nrows);
    let w32 = u32::try_from(w).map_err(|_| TiffError::LimitsExceeded)?;
    let h32 = u32::try_from(h).map_err(|_| TiffError::LimitsExceeded)?;
    let x_ul = g.xll - 0.5 * g.csz;
    let y_ul = g.yll + (h as f64 - 0.5) * g.csz;
    let mut buf = Cursor::new(Vec::with_capacity(r.data.len() * 2 + 4096));
    {
        let mut enc = TiffEncoder::new(&mut buf)?.with_compression(Compression::Deflate(DeflateLevel::Balanced));
        macro_rules! write_image {
            ($ct:ty, $t:ty) => {{
                let mut data: Vec<$t> = Vec::with_capacity(w * h);
                for j in (0..h).rev() {
                    data.extend(
                        r.data[j * w..(j + 1) * w]
                            .iter()
                            .map(|&v| if v.is_nan() { TIF_NODATA as $t } else { v as $t }),
                    );
                }
                let mut img = enc.new_image::<$ct>(w32, h32)?;
                let e = img.encoder();
                e.write_tag(Tag::ModelPixelScaleTag, &[g.csz, g.csz, 0.0][..])?;
                e.write_tag(Tag::ModelTiepointTag, &[0.0, 0.0, 0.0, x_ul, y_ul, 0.0][..])?;
                if let Some(gk) = crs.geokeys.as_ref().filter(|gk| gk.directory.len() >= 4) {
                    let mut dir = gk.directory.clone();
                    if geokey_short(&dir, GT_RASTER_TYPE_GEO_KEY) == Some(RASTER_PIXEL_IS_POINT) {
                        set_geokey_short(&mut dir, GT_RASTER_TYPE_GEO_KEY, RASTER_PIXEL_IS_AREA);
                    }
                    e.write_tag(Tag::GeoKeyDirectoryTag, &dir[..])?;
                    if !gk.doubles.is_empty() {
                        e.write_tag(Tag::GeoDoubleParamsTag, &gk.doubles[..])?;
                    }
                    if !gk.ascii.is_empty() {
                        e.write_tag(Tag::GeoAsciiParamsTag, gk.ascii.as_str())?;
                    }
                }
                e.write_tag(Tag::GdalNodata, "-9999")?;
                img.write_data(&data)?;
            }};
        }
        match format {
            TifSampleFormat::F32 => write_image!(colortype::Gray32Float, f32),
            TifSampleFormat::F64 => write_image!(colortype::Gray64Float, f64),
        }
    }
    Ok(buf.into_inner())
}

/// Writes a single-band GeoTIFF atomically in the given sample format:
/// Deflate, `PixelIsArea` tiepoint at the upper-left corner, `GDAL_NODATA`
/// "-9999" with NaN written as -9999, the GeoKeys of `crs` copied (a
/// `PixelIsPoint` raster type is rewritten to `PixelIsArea` to match the
/// tiepoint), and a `<stem>.prj` sidecar when `crs.wkt` is set.
pub fn write_tif_as(path: &Path, r: &Raster<f64>, crs: &Crs, format: TifSampleFormat) -> Result<(), IoError> {
    check_raster(path, r)?;
    let bytes = encode_tif(r, crs, format).map_err(|e| {
        IoError::invalid(
            path,
            format!("the GeoTIFF encoder failed: {e} — the raster may be too large for a classic TIFF; write a .asc instead"),
        )
    })?;
    write_atomic(path, &bytes)?;
    if let Some(wkt) = &crs.wkt {
        write_atomic(&path.with_extension("prj"), wkt.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests;
