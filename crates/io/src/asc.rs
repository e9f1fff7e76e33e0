//! ESRI ASCII grid (`.asc`) reader and writer.
//!
//! Header keys in any case: `ncols`, `nrows`, `xllcorner` | `xllcenter`,
//! `yllcorner` | `yllcenter`, `cellsize`, optional `nodata_value` (a number
//! or `nan`). Values are whitespace separated and may span lines; the first
//! data row is the northern one. In memory row 0 is the south and
//! `xll`/`yll` are the centre of the lower-left cell (see
//! `lawine_terrain::raster`).

use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

use lawine_terrain::{Crs, GridGeom, Raster};

use crate::atomic::write_atomic;
use crate::error::{prj_path, read_bytes, read_sidecar, IoError};

/// Value written for missing cells.
pub const ASC_NODATA: f64 = -9999.0;

#[derive(Default)]
struct Header {
    ncols: Option<usize>,
    nrows: Option<usize>,
    /// (value, is_centre)
    xll: Option<(f64, bool)>,
    yll: Option<(f64, bool)>,
    cellsize: Option<f64>,
    nodata: Option<f64>,
}

const REDO: &str = "re-export the grid as an ESRI ASCII grid";

fn parse_count(path: &Path, line: usize, key: &str, tok: &str) -> Result<usize, IoError> {
    let bad = || {
        IoError::parse(
            path,
            line,
            format!("{key} must be a positive whole number, found '{tok}' — fix the header or {REDO}"),
        )
    };
    let n = match tok.parse::<usize>() {
        Ok(n) => n,
        Err(_) => {
            let f = tok.parse::<f64>().map_err(|_| bad())?;
            if f.fract() != 0.0 || !(1.0..=1e12).contains(&f) {
                return Err(bad());
            }
            f as usize
        }
    };
    if n == 0 {
        return Err(bad());
    }
    Ok(n)
}

fn parse_real(path: &Path, line: usize, key: &str, tok: &str) -> Result<f64, IoError> {
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(IoError::parse(
            path,
            line,
            format!("{key} must be a finite number, found '{tok}' — fix the header or {REDO}"),
        )),
    }
}

/// Is this token the start of a data line (a number, `nan`, `inf`)?
fn is_value_token(tok: &str) -> bool {
    tok.parse::<f64>().is_ok()
}

/// Reads an ESRI ASCII grid. Missing values (the `NODATA_value`, or `nan`)
/// become `NaN`. When `<stem>.prj` exists its text becomes `Crs::wkt`.
pub fn read_asc(path: &Path) -> Result<(Raster<f64>, Crs), IoError> {
    let bytes = read_bytes(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|e| {
        IoError::format(
            path,
            format!(
                "not a text file (invalid UTF-8 at byte {}) — an ESRI ASCII grid is plain text; {REDO}",
                e.valid_up_to()
            ),
        )
    })?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);

    let mut h = Header::default();
    let mut lines = text.lines().enumerate().peekable();
    // Header lines: the first token is a key, not a number.
    while let Some(&(ln, line)) = lines.peek() {
        let line_no = ln + 1;
        let mut toks = line.split_ascii_whitespace();
        let Some(key) = toks.next() else {
            lines.next();
            continue; // blank line
        };
        if is_value_token(key) {
            break;
        }
        lines.next();
        let lkey = key.to_ascii_lowercase();
        let val = toks
            .next()
            .ok_or_else(|| IoError::parse(path, line_no, format!("header key '{key}' has no value — fix the header or {REDO}")))?;
        if let Some(extra) = toks.next() {
            return Err(IoError::parse(
                path,
                line_no,
                format!("header line '{key}' has an extra token '{extra}' — fix the header or {REDO}"),
            ));
        }
        let dup = |set: bool| -> Result<(), IoError> {
            if set {
                Err(IoError::parse(
                    path,
                    line_no,
                    format!("header key '{key}' is given twice — keep one and fix the header"),
                ))
            } else {
                Ok(())
            }
        };
        match lkey.as_str() {
            "ncols" => {
                dup(h.ncols.is_some())?;
                h.ncols = Some(parse_count(path, line_no, "ncols", val)?);
            }
            "nrows" => {
                dup(h.nrows.is_some())?;
                h.nrows = Some(parse_count(path, line_no, "nrows", val)?);
            }
            "xllcorner" | "xllcenter" | "xllcentre" => {
                dup(h.xll.is_some())?;
                h.xll = Some((parse_real(path, line_no, key, val)?, lkey != "xllcorner"));
            }
            "yllcorner" | "yllcenter" | "yllcentre" => {
                dup(h.yll.is_some())?;
                h.yll = Some((parse_real(path, line_no, key, val)?, lkey != "yllcorner"));
            }
            "cellsize" => {
                dup(h.cellsize.is_some())?;
                let c = parse_real(path, line_no, "cellsize", val)?;
                if c <= 0.0 {
                    return Err(IoError::parse(
                        path,
                        line_no,
                        format!("cellsize must be positive, found {val} — fix the header or {REDO}"),
                    ));
                }
                h.cellsize = Some(c);
            }
            "nodata_value" | "nodata" => {
                dup(h.nodata.is_some())?;
                let v = val.parse::<f64>().map_err(|_| {
                    IoError::parse(
                        path,
                        line_no,
                        format!("NODATA_value must be a number or nan, found '{val}' — fix the header or {REDO}"),
                    )
                })?;
                h.nodata = Some(v);
            }
            "dx" | "dy" | "xdim" | "ydim" => {
                return Err(IoError::parse(
                    path,
                    line_no,
                    format!("the grid has non-square cells ('{key}') — resample it to square cells (one cellsize) first"),
                ));
            }
            "byteorder" => {
                return Err(IoError::parse(
                    path,
                    line_no,
                    "this is the header of a binary grid (.hdr/.flt), not an ESRI ASCII grid — convert it to .asc or GeoTIFF",
                ));
            }
            _ => {
                return Err(IoError::parse(
                    path,
                    line_no,
                    format!(
                        "unknown header key '{key}' (expected ncols, nrows, xllcorner/xllcenter, yllcorner/yllcenter, cellsize, NODATA_value) — the file is corrupt or not an ESRI ASCII grid; {REDO}"
                    ),
                ));
            }
        }
    }
    let missing = |k: &str| IoError::format(path, format!("header key '{k}' is missing — add it to the header or {REDO}"));
    let ncols = h.ncols.ok_or_else(|| missing("ncols"))?;
    let nrows = h.nrows.ok_or_else(|| missing("nrows"))?;
    let (x0, xc) = h.xll.ok_or_else(|| missing("xllcorner"))?;
    let (y0, yc) = h.yll.ok_or_else(|| missing("yllcorner"))?;
    let csz = h.cellsize.ok_or_else(|| missing("cellsize"))?;
    let xll = if xc { x0 } else { x0 + 0.5 * csz };
    let yll = if yc { y0 } else { y0 + 0.5 * csz };
    let n = ncols
        .checked_mul(nrows)
        .filter(|&n| n <= (1usize << 34))
        .ok_or_else(|| IoError::format(path, format!("ncols x nrows = {ncols} x {nrows} is too large — check the header")))?;

    // Data, northern row first; written into row nrows-1-r.
    // Values in file order; the capacity is bounded by what the file can
    // hold (a value takes at least 2 bytes), so a lying header cannot make
    // us allocate more than the file size.
    let lines: Vec<(usize, &str)> = lines.collect();
    // fast path: the lines parsed in parallel, in chunks kept in file order; any
    // problem (a bad token, a wrong count) and the serial pass below finds and
    // reports it exactly
    // (a few chunks per thread: a DEM of a few hundred rows is parsed by all of them)
    let chunk = (lines.len() / (4 * rayon::current_num_threads())).clamp(8, 512);
    let parts: Option<Vec<Vec<f64>>> = lines
        .par_chunks(chunk)
        .map(|ch| {
            let mut v = Vec::new();
            for (_, line) in ch {
                for tok in line.split_ascii_whitespace() {
                    v.push(parse_value(tok)?);
                }
            }
            Some(v)
        })
        .collect();
    if let Some(parts) = parts.filter(|p| p.iter().map(Vec::len).sum::<usize>() == n) {
        // file value g = r * ncols + c goes to raster row nrows-1-r
        let mut data = vec![0.0; n];
        for (g, v) in parts.iter().flatten().enumerate() {
            let (r, c) = (g / ncols, g % ncols);
            data[(nrows - 1 - r) * ncols + c] = *v;
        }
        return finish_asc(path, &h, ncols, nrows, xll, yll, csz, data);
    }
    let mut vals: Vec<f64> = Vec::with_capacity(n.min(text.len() / 2 + 1));
    let mut count = 0usize;
    let mut last_line = 0usize;
    for (ln, line) in lines {
        let line_no = ln + 1;
        for tok in line.split_ascii_whitespace() {
            let v = parse_value(tok).ok_or_else(|| {
                IoError::parse(
                    path,
                    line_no,
                    format!(
                        "'{tok}' is not a number (value {} of row {}) — the file is corrupt; {REDO}",
                        count % ncols + 1,
                        count / ncols + 1
                    ),
                )
            })?;
            if count >= n {
                return Err(IoError::parse(
                    path,
                    line_no,
                    format!(
                        "more values than ncols x nrows = {ncols} x {nrows} = {n} — the header does not match the data; fix ncols/nrows or {REDO}"
                    ),
                ));
            }
            vals.push(v);
            count += 1;
        }
        last_line = line_no;
    }
    if count < n {
        let row = count / ncols;
        return Err(IoError::parse(
            path,
            last_line.max(1),
            format!(
                "expected {ncols} values in row {} (of {nrows}), found {} — the file is truncated or corrupt; {REDO}",
                row + 1,
                count % ncols
            ),
        ));
    }
    // First file row is the north: file row r goes to raster row nrows-1-r.
    let mut data = Vec::with_capacity(n);
    for r in (0..nrows).rev() {
        data.extend_from_slice(&vals[r * ncols..(r + 1) * ncols]);
    }
    drop(vals);
    finish_asc(path, &h, ncols, nrows, xll, yll, csz, data)
}

/// The raster of [`read_asc`] from its values (south row first): nodata to NaN, the .prj beside it.
#[allow(clippy::too_many_arguments)]
fn finish_asc(
    path: &Path,
    h: &Header,
    ncols: usize,
    nrows: usize,
    xll: f64,
    yll: f64,
    csz: f64,
    mut data: Vec<f64>,
) -> Result<(Raster<f64>, Crs), IoError> {
    if let Some(nd) = h.nodata {
        if !nd.is_nan() {
            for v in data.iter_mut() {
                if *v == nd {
                    *v = f64::NAN;
                }
            }
        }
    }
    let crs = Crs {
        wkt: read_sidecar(&prj_path(path))?,
        geokeys: None,
    };
    Ok((
        Raster {
            geom: GridGeom::new(ncols, nrows, xll, yll, csz),
            data,
        },
        crs,
    ))
}

/// Checks that a raster handed to a writer is consistent.
pub(crate) fn check_raster(path: &Path, r: &Raster<f64>) -> Result<(), IoError> {
    let g = &r.geom;
    if g.ncols == 0 || g.nrows == 0 {
        return Err(IoError::invalid(
            path,
            format!("the raster is empty ({} x {} cells)", g.ncols, g.nrows),
        ));
    }
    if g.ncols.checked_mul(g.nrows) != Some(r.data.len()) {
        return Err(IoError::invalid(
            path,
            format!(
                "the raster has {} values but its grid is {} x {} — a bug in the caller",
                r.data.len(),
                g.ncols,
                g.nrows
            ),
        ));
    }
    if !(g.csz.is_finite() && g.csz > 0.0 && g.xll.is_finite() && g.yll.is_finite()) {
        return Err(IoError::invalid(
            path,
            format!(
                "invalid grid geometry (cellsize {}, xll {}, yll {}) — a bug in the caller",
                g.csz, g.xll, g.yll
            ),
        ));
    }
    Ok(())
}

/// Appends `v` with at least 6 decimals or 7 significant digits (whichever is
/// more precise, so the value reads back to 1e-6 absolute or 5e-7 relative),
/// trailing zeros removed. NaN/inf are written as the nodata value.
fn push_value(s: &mut String, v: f64) {
    if !v.is_finite() {
        s.push_str("-9999");
        return;
    }
    if v == v.trunc() && v.abs() < 1e15 {
        let _ = write!(s, "{}", v as i64);
        return;
    }
    let a = v.abs();
    if !(1e-12..1e15).contains(&a) {
        let _ = write!(s, "{v:e}");
        return;
    }
    let decimals = decimals_of(a);
    if let Some(r) = fixed_digits(a, decimals) {
        push_fixed(s, v < 0.0, r, decimals);
        return;
    }
    let start = s.len();
    let _ = write!(s, "{v:.decimals$}");
    // trim trailing zeros (there is a '.' since decimals >= 6)
    let trimmed = s[start..].trim_end_matches('0').trim_end_matches('.').len();
    s.truncate(start + trimmed);
    if &s[start..] == "-0" {
        s.truncate(start);
        s.push('0');
    }
}

/// The decimals [`push_value`] writes a non-integer magnitude `a` in `1e-12..1e15` with: 6,
/// or more below 1 (7 significant digits).
#[inline]
fn decimals_of(a: f64) -> usize {
    if a >= 1.0 {
        // log10(a) >= 0 (log10(1) = 0 exactly): 6
        return 6;
    }
    let mag = a.log10().floor() as i32; // decimal exponent
    (6 - mag).clamp(6, 20) as usize
}

/// Powers of ten, each exact in f64 (up to 10^22).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// `a` (positive) rounded to `decimals` decimals as the integer `r` of `r / 10^decimals`, by
/// f64 arithmetic where that is exact: the product `t = a 10^decimals` and its rounding error
/// `e` (a fused multiply-add) hold the exact product `t + e`, whose nearest integer is
/// `round(t)` unless it lies near a half (then `None`, and the formatter decides: the same
/// digits as `format!("{a:.decimals$}")`, several times faster). `None` also for `t >= 2^52`.
#[inline]
fn fixed_digits(a: f64, decimals: usize) -> Option<u64> {
    let p = *POW10.get(decimals)?;
    let t = a * p;
    if t >= 4_503_599_627_370_496.0 {
        return None;
    }
    let e = a.mul_add(p, -t);
    let r = t.round();
    // exact: t and r are within one half of each other, below 2^52
    let f = t - r;
    (f.abs() + e.abs() < 0.499).then_some(r as u64)
}

/// Appends `r / 10^decimals` (with a `-` when `neg`) with its trailing zeros removed, as
/// `format!("{:.decimals$}")` and the trimming of [`push_value`] would.
fn push_fixed(s: &mut String, neg: bool, r: u64, decimals: usize) {
    let mut buf = [b'0'; 24];
    let mut n = 0;
    let mut q = r;
    while q > 0 {
        buf[n] = b'0' + (q % 10) as u8;
        q /= 10;
        n += 1;
    }
    // the digits, least significant first, padded to one digit before the point
    let n = n.max(decimals + 1);
    // the fraction's digits without its trailing zeros (the first nonzero from the right)
    let cut = buf[..decimals].iter().position(|&d| d != b'0').unwrap_or(decimals);
    if neg && r > 0 {
        s.push('-');
    }
    for &d in buf[decimals..n].iter().rev() {
        s.push(d as char);
    }
    if cut < decimals {
        s.push('.');
        for &d in buf[cut..decimals].iter().rev() {
            s.push(d as char);
        }
    }
}

/// A data value of a grid: an integer token (an optional `-` and at most 15 digits, exact in
/// f64) by integer arithmetic, anything else by `str::parse`; the same value either way, the
/// integer path several times faster (peak rasters are mostly the nodata value -9999).
#[inline]
fn parse_value(tok: &str) -> Option<f64> {
    let b = tok.as_bytes();
    let (neg, digits) = match b.strip_prefix(b"-") {
        Some(d) => (true, d),
        None => (false, b),
    };
    if !digits.is_empty() && digits.len() <= 15 && digits.iter().all(u8::is_ascii_digit) {
        let v = digits.iter().fold(0i64, |v, &d| v * 10 + i64::from(d - b'0')) as f64;
        return Some(if neg { -v } else { v });
    }
    tok.parse().ok()
}

/// Turns `data` in place into the values [`read_asc`] returns from the file [`write_asc`]
/// writes for it: each value through its text (formatted as the writer does, parsed as the
/// reader does), NaN, infinities and the nodata value as NaN. A caller keeps what the file
/// holds without reading it back (the report's maps of a run just written).
pub fn values_as_written(data: &mut [f64]) {
    data.par_chunks_mut(4096).for_each(|d| {
        let mut s = String::with_capacity(32);
        for v in d.iter_mut() {
            if let Some(x) = fixed_value(*v) {
                // the value of the text `push_fixed` writes: the quotient of two exact f64,
                // correctly rounded, as the parser rounds the decimal
                *v = x;
            } else if v.is_finite() {
                s.clear();
                push_value(&mut s, *v);
                *v = parse_value(&s).filter(|&x| x != ASC_NODATA).unwrap_or(f64::NAN);
            } else {
                *v = f64::NAN;
            }
        }
    });
}

/// The value of the text [`push_value`] writes for `v` where it writes it by [`push_fixed`]
/// (`None` elsewhere): `r / 10^decimals` with its sign.
#[inline]
fn fixed_value(v: f64) -> Option<f64> {
    let a = v.abs();
    if !(1e-12..1e15).contains(&a) || v == v.trunc() {
        return None;
    }
    let decimals = decimals_of(a);
    let x = fixed_digits(a, decimals)? as f64 / POW10[decimals];
    Some(if v < 0.0 { -x } else { x })
}

/// Formats a raster as ESRI ASCII grid text (northern row first).
pub fn format_asc(r: &Raster<f64>) -> String {
    let mut v = Vec::with_capacity(200 + r.data.len() * 8);
    write_asc_text(r, &mut v).expect("writing into a Vec does not fail");
    String::from_utf8(v).expect("the grid text is ASCII")
}

/// The text of [`format_asc`] into `w`: groups of 32 rows formatted side by side, a few per
/// thread at a time (the memory of a batch, not of the file), written in file order.
fn write_asc_text(r: &Raster<f64>, w: &mut dyn std::io::Write) -> std::io::Result<()> {
    let g = &r.geom;
    let mut s = String::new();
    let _ = writeln!(s, "ncols        {}", g.ncols);
    let _ = writeln!(s, "nrows        {}", g.nrows);
    let _ = writeln!(s, "xllcorner    {:.12}", g.xll_corner());
    let _ = writeln!(s, "yllcorner    {:.12}", g.yll_corner());
    let _ = writeln!(s, "cellsize     {:.12}", g.csz);
    let _ = writeln!(s, "NODATA_value {}", ASC_NODATA);
    w.write_all(s.as_bytes())?;
    const ROWS: usize = 32;
    let groups = g.nrows.div_ceil(ROWS);
    let batch = 4 * rayon::current_num_threads();
    for b0 in (0..groups).step_by(batch) {
        let texts: Vec<String> = (b0..(b0 + batch).min(groups))
            .into_par_iter()
            .map(|q| {
                let mut t = String::with_capacity(ROWS * g.ncols * 8);
                for jj in q * ROWS..((q + 1) * ROWS).min(g.nrows) {
                    let j = g.nrows - 1 - jj;
                    let row = &r.data[j * g.ncols..(j + 1) * g.ncols];
                    for (i, &v) in row.iter().enumerate() {
                        if i > 0 {
                            t.push(' ');
                        }
                        push_value(&mut t, v);
                    }
                    t.push('\n');
                }
                t
            })
            .collect();
        for t in &texts {
            w.write_all(t.as_bytes())?;
        }
    }
    Ok(())
}

/// Writes an ESRI ASCII grid atomically (NaN as -9999, `xllcorner`/
/// `yllcorner` header) and, when `crs.wkt` is set, the `<stem>.prj` sidecar.
/// An existing `.prj` is left alone when `crs.wkt` is `None`.
pub fn write_asc(path: &Path, r: &Raster<f64>, crs: &Crs) -> Result<(), IoError> {
    check_raster(path, r)?;
    crate::atomic::write_atomic_with(path, |w| write_asc_text(r, w))?;
    if let Some(wkt) = &crs.wkt {
        write_atomic(&path.with_extension("prj"), wkt.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests;
