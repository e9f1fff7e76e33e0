//! Tests of `geotiff.rs`.

use super::*;
use std::io::Write;
use tiff::encoder::{DirectoryEncoder, TiffKindStandard};
use tiff::tags::Predictor;

/// EPSG:31287 geokeys as GDAL writes them (model type projected, raster
/// type `raster`, projected CS 31287, linear unit metre).
fn mgi_geokeys(raster_type: u16) -> GeoKeys {
    GeoKeys {
        directory: vec![
            1,
            1,
            0,
            4,
            1024,
            0,
            1,
            1,
            1025,
            0,
            1,
            raster_type,
            1026,
            34737,
            22,
            0,
            3072,
            0,
            1,
            31287,
        ],
        doubles: vec![],
        ascii: "MGI / Austria Lambert|".into(),
    }
}

fn test_raster(w: usize, h: usize) -> Raster<f64> {
    let g = GridGeom::new(w, h, 100_002.5, 200_002.5, 5.0);
    let data = (0..w * h).map(|k| 1000.0 + k as f64 * 0.25).collect();
    Raster { geom: g, data }
}

/// Raw north-first decode with the tiff crate, for orientation checks.
fn raw_rows(path: &Path) -> (usize, Vec<f64>) {
    let b = std::fs::read(path).unwrap();
    let mut d = Decoder::new(Cursor::new(b)).unwrap();
    let (w, _) = d.dimensions().unwrap();
    let v = samples_to_f64(d.read_image().unwrap(), None).unwrap();
    (w as usize, v)
}

#[test]
fn round_trip_f32_and_f64_orientation_nodata_geokeys() {
    let d = tempfile::tempdir().unwrap();
    let mut r = test_raster(7, 5);
    r.set(2, 3, f64::NAN);
    r.set(0, 0, -12.5); // south-west corner
    r.set(6, 4, 77.0); // north-east corner
    let crs = Crs {
        wkt: None,
        geokeys: Some(mgi_geokeys(RASTER_PIXEL_IS_AREA)),
    };
    for fmt in [TifSampleFormat::F32, TifSampleFormat::F64] {
        let p = d.path().join(format!("{fmt:?}.tif"));
        write_tif_as(&p, &r, &crs, fmt).unwrap();
        let (back, crs2) = read_tif(&p).unwrap();
        assert_eq!(back.geom, r.geom, "{fmt:?}");
        assert_eq!(crs2, crs);
        for (a, b) in r.data.iter().zip(&back.data) {
            assert!(a.is_nan() && b.is_nan() || (a - b).abs() <= 1e-6 * a.abs(), "{a} {b}");
        }
        assert_eq!(back.get(0, 0), -12.5);
        assert_eq!(back.get(6, 4), 77.0);
        assert!(back.get(2, 3).is_nan());
        // in the file the first row is the northern one; NaN stored as -9999
        let (w, raw) = raw_rows(&p);
        assert_eq!(w, 7);
        assert_eq!(raw[6], 77.0);
        assert_eq!(raw[4 * 7], -12.5);
        assert_eq!(raw[7 + 2], -9999.0);
    }
    // float64 is lossless
    let p = d.path().join("F64.tif");
    let (back, _) = read_tif(&p).unwrap();
    for (a, b) in r.data.iter().zip(&back.data) {
        assert!(a.is_nan() && b.is_nan() || a == b);
    }
}

#[test]
fn written_file_is_deflate_with_tiepoint_at_upper_left_corner() {
    let d = tempfile::tempdir().unwrap();
    let r = test_raster(4, 3);
    let p = d.path().join("a.tif");
    write_tif(&p, &r, &Crs::default()).unwrap();
    let b = std::fs::read(&p).unwrap();
    let mut dec = Decoder::new(Cursor::new(b)).unwrap();
    assert_eq!(dec.get_tag_u32(Tag::Compression).unwrap(), 8);
    let tie = dec.get_tag_f64_vec(Tag::ModelTiepointTag).unwrap();
    assert_eq!(tie, vec![0.0, 0.0, 0.0, 100_000.0, 200_015.0, 0.0]);
    assert_eq!(dec.get_tag_f64_vec(Tag::ModelPixelScaleTag).unwrap(), vec![5.0, 5.0, 0.0]);
    assert_eq!(dec.get_tag_ascii_string(Tag::GdalNodata).unwrap(), "-9999");
    assert!(dec.find_tag(Tag::GeoKeyDirectoryTag).unwrap().is_none());
}

#[test]
fn pixel_is_point_geokeys_are_rewritten_and_geometry_kept() {
    let d = tempfile::tempdir().unwrap();
    let r = test_raster(3, 4);
    let crs = Crs {
        wkt: Some("WKT".into()),
        geokeys: Some(mgi_geokeys(RASTER_PIXEL_IS_POINT)),
    };
    let p = d.path().join("p.tif");
    write_tif(&p, &r, &crs).unwrap();
    let (back, crs2) = read_tif(&p).unwrap();
    assert_eq!(back.geom, r.geom);
    let gk = crs2.geokeys.unwrap();
    assert_eq!(geokey_short(&gk.directory, GT_RASTER_TYPE_GEO_KEY), Some(RASTER_PIXEL_IS_AREA));
    assert_eq!(geokey_short(&gk.directory, PROJECTED_CS_TYPE_GEO_KEY), Some(31287));
    assert_eq!(crs2.wkt.as_deref(), Some("WKT"));
    assert!(d.path().join("p.prj").exists());
}

#[test]
fn set_geokey_inserts_sorted() {
    let mut dir = vec![1, 1, 0, 1, 3072, 0, 1, 31287];
    set_geokey_short(&mut dir, 1025, 1);
    assert_eq!(dir, vec![1, 1, 0, 2, 1025, 0, 1, 1, 3072, 0, 1, 31287]);
    set_geokey_short(&mut dir, 1025, 2);
    assert_eq!(geokey_short(&dir, 1025), Some(2));
    assert_eq!(geokey_short(&[1, 1], 1025), None);
    assert_eq!(geokey_short(&[1, 1, 0, 5, 1025], 1025), None); // truncated: no panic
}

type Dir<'a> = DirectoryEncoder<'a, &'a mut Cursor<Vec<u8>>, TiffKindStandard>;

/// Writes georeferencing tags onto a directory.
fn georef(e: &mut Dir<'_>, scale: &[f64], tie: &[f64], raster_type: Option<u16>) {
    e.write_tag(Tag::ModelPixelScaleTag, scale).unwrap();
    e.write_tag(Tag::ModelTiepointTag, tie).unwrap();
    if let Some(rt) = raster_type {
        e.write_tag(Tag::GeoKeyDirectoryTag, &mgi_geokeys(rt).directory[..]).unwrap();
        e.write_tag(Tag::GeoAsciiParamsTag, "MGI / Austria Lambert|").unwrap();
    }
}

/// i16, LZW, horizontal predictor, nodata -32768, PixelIsPoint.
#[test]
fn reads_lzw_predictor_i16_pixel_is_point() {
    let d = tempfile::tempdir().unwrap();
    let (w, h) = (6u32, 4u32);
    let data: Vec<i16> = (0..(w * h) as i16).map(|k| k * 7 - 50).collect();
    let mut data = data;
    data[3] = -32768;
    let mut buf = Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf)
            .unwrap()
            .with_compression(Compression::Lzw)
            .with_predictor(Predictor::Horizontal);
        let mut img = enc.new_image::<colortype::GrayI16>(w, h).unwrap();
        // tiepoint = centre of the upper-left pixel
        georef(
            img.encoder(),
            &[2.0, 2.0, 0.0],
            &[0.0, 0.0, 0.0, 10.0, 20.0, 0.0],
            Some(RASTER_PIXEL_IS_POINT),
        );
        img.encoder().write_tag(Tag::GdalNodata, "-32768").unwrap();
        img.write_data(&data).unwrap();
    }
    let p = d.path().join("i16.tif");
    std::fs::write(&p, buf.into_inner()).unwrap();
    let (r, crs) = read_tif(&p).unwrap();
    assert_eq!(r.geom, GridGeom::new(6, 4, 10.0, 14.0, 2.0));
    // file row 0 (north) -> raster row 3
    assert_eq!(r.get(0, 3), -50.0);
    assert_eq!(r.get(1, 3), -43.0);
    assert!(r.get(3, 3).is_nan());
    assert_eq!(r.get(5, 0), f64::from(23 * 7 - 50));
    assert!(crs.geokeys.is_some());
    assert_eq!(crs.geokeys.unwrap().ascii, "MGI / Austria Lambert|");
}

/// u16/u8/i32 deflate, f64 uncompressed, f32 LZW: all sample formats.
#[test]
fn reads_all_sample_formats() {
    let d = tempfile::tempdir().unwrap();
    let (w, h) = (5u32, 3u32);
    let n = (w * h) as usize;
    let tie = [0.0, 0.0, 0.0, 0.0, 15.0, 0.0];
    macro_rules! case {
        ($name:literal, $ct:ty, $t:ty, $comp:expr) => {{
            let data: Vec<$t> = (0..n).map(|k| (k * 3) as $t).collect();
            let mut buf = Cursor::new(Vec::new());
            {
                let mut enc = TiffEncoder::new(&mut buf).unwrap().with_compression($comp);
                let mut img = enc.new_image::<$ct>(w, h).unwrap();
                georef(img.encoder(), &[5.0, 5.0, 0.0], &tie, None);
                img.write_data(&data).unwrap();
            }
            let p = d.path().join($name);
            std::fs::write(&p, buf.into_inner()).unwrap();
            let (r, crs) = read_tif(&p).expect($name);
            assert_eq!(r.geom, GridGeom::new(5, 3, 2.5, 2.5, 5.0), $name);
            assert_eq!(r.get(0, 2), 0.0, $name);
            assert_eq!(r.get(4, 2), 12.0, $name);
            assert_eq!(r.get(4, 0), 42.0, $name);
            assert!(crs.geokeys.is_none());
        }};
    }
    case!("u8.tif", colortype::Gray8, u8, Compression::Deflate(DeflateLevel::Fast));
    case!("u16.tif", colortype::Gray16, u16, Compression::Deflate(DeflateLevel::Balanced));
    case!("i32.tif", colortype::GrayI32, i32, Compression::Deflate(DeflateLevel::Best));
    case!("u32.tif", colortype::Gray32, u32, Compression::Packbits);
    case!("f64.tif", colortype::Gray64Float, f64, Compression::Uncompressed);
    case!("f32.tif", colortype::Gray32Float, f32, Compression::Lzw);
}

/// Tiled float32, Deflate with the floating-point predictor (GDAL's
/// PREDICTOR=3), built tag by tag; nodata "nan" plus real NaN values.
#[test]
fn reads_tiled_deflate_floating_point_predictor() {
    let d = tempfile::tempdir().unwrap();
    let (w, h, tw, th) = (20usize, 10usize, 16usize, 16usize);
    let val = |c: usize, r: usize| {
        if (c, r) == (17, 2) {
            f32::NAN
        } else {
            1500.0 + c as f32 * 0.5 - r as f32 * 3.25
        }
    };
    let mut tiles = Vec::new();
    for tx in 0..w.div_ceil(tw) {
        let mut tile = Vec::new();
        for r in 0..th {
            let row: Vec<f32> = (0..tw).map(|c| val(tx * tw + c, r)).collect();
            // byte planes, most significant first, then byte differencing
            let mut bytes = vec![0u8; tw * 4];
            for (i, v) in row.iter().enumerate() {
                for (b, byte) in v.to_be_bytes().iter().enumerate() {
                    bytes[b * tw + i] = *byte;
                }
            }
            for k in (1..bytes.len()).rev() {
                bytes[k] = bytes[k].wrapping_sub(bytes[k - 1]);
            }
            tile.extend_from_slice(&bytes);
        }
        let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        z.write_all(&tile).unwrap();
        tiles.push(z.finish().unwrap());
    }
    let mut buf = Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let mut e = enc.image_directory().unwrap();
        let mut offsets = Vec::new();
        let mut counts = Vec::new();
        for t in &tiles {
            offsets.push(e.write_data(&t[..]).unwrap() as u32);
            counts.push(t.len() as u32);
        }
        e.write_tag(Tag::ImageWidth, w as u32).unwrap();
        e.write_tag(Tag::ImageLength, h as u32).unwrap();
        e.write_tag(Tag::BitsPerSample, 32u16).unwrap();
        e.write_tag(Tag::Compression, 8u16).unwrap();
        e.write_tag(Tag::PhotometricInterpretation, 1u16).unwrap();
        e.write_tag(Tag::SamplesPerPixel, 1u16).unwrap();
        e.write_tag(Tag::Predictor, 3u16).unwrap();
        e.write_tag(Tag::TileWidth, tw as u32).unwrap();
        e.write_tag(Tag::TileLength, th as u32).unwrap();
        e.write_tag(Tag::TileOffsets, &offsets[..]).unwrap();
        e.write_tag(Tag::TileByteCounts, &counts[..]).unwrap();
        e.write_tag(Tag::SampleFormat, 3u16).unwrap();
        georef(
            &mut e,
            &[10.0, 10.0, 0.0],
            &[0.0, 0.0, 0.0, 500.0, 900.0, 0.0],
            Some(RASTER_PIXEL_IS_AREA),
        );
        e.write_tag(Tag::GdalNodata, "nan").unwrap();
        e.finish().unwrap();
    }
    let p = d.path().join("tiled.tif");
    std::fs::write(&p, buf.into_inner()).unwrap();
    let (r, _) = read_tif(&p).unwrap();
    assert_eq!(r.geom, GridGeom::new(20, 10, 505.0, 905.0 - 100.0, 10.0));
    for fr in 0..h {
        for c in 0..w {
            let want = val(c, fr);
            let got = r.get(c, h - 1 - fr);
            assert!(want.is_nan() && got.is_nan() || got == want as f64, "({c},{fr}): {got} vs {want}");
        }
    }
}

fn write_with(name: &str, dir: &Path, f: impl FnOnce(&mut Dir<'_>)) -> std::path::PathBuf {
    let mut buf = Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let mut img = enc.new_image::<colortype::Gray32Float>(3, 2).unwrap();
        f(img.encoder());
        img.write_data(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
    }
    let p = dir.join(name);
    std::fs::write(&p, buf.into_inner()).unwrap();
    p
}

#[test]
fn model_transformation_and_georef_errors() {
    let d = tempfile::tempdir().unwrap();
    // north-up transformation: x = 100 + 4 i, y = 50 - 4 j
    let t = [4.0, 0.0, 0.0, 100.0, 0.0, -4.0, 0.0, 50.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    let p = write_with("t.tif", d.path(), |e| e.write_tag(Tag::ModelTransformationTag, &t[..]).unwrap());
    let (r, _) = read_tif(&p).unwrap();
    assert_eq!(r.geom, GridGeom::new(3, 2, 102.0, 44.0, 4.0));
    assert_eq!(r.get(0, 1), 1.0);
    // south-up transformation: row 0 of the file is the south
    let t = [4.0, 0.0, 0.0, 100.0, 0.0, 4.0, 0.0, 50.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    let p = write_with("s.tif", d.path(), |e| e.write_tag(Tag::ModelTransformationTag, &t[..]).unwrap());
    let (r, _) = read_tif(&p).unwrap();
    assert_eq!(r.geom, GridGeom::new(3, 2, 102.0, 52.0, 4.0));
    assert_eq!(r.get(0, 0), 1.0);
    // rotated
    let t = [4.0, 0.5, 0.0, 100.0, 0.5, -4.0, 0.0, 50.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    let p = write_with("rot.tif", d.path(), |e| e.write_tag(Tag::ModelTransformationTag, &t[..]).unwrap());
    let e = read_tif(&p).unwrap_err().to_string();
    assert!(e.contains("rotated") && e.contains("rot.tif"), "{e}");
    // non-square
    let p = write_with("ns.tif", d.path(), |e| georef(e, &[5.0, 4.0, 0.0], &[0.0; 6], None));
    let e = read_tif(&p).unwrap_err().to_string();
    assert!(e.contains("not square"), "{e}");
    // none
    let p = write_with("none.tif", d.path(), |_| {});
    let e = read_tif(&p).unwrap_err().to_string();
    assert!(e.contains("no georeferencing"), "{e}");
    // bad nodata text
    let p = write_with("nd.tif", d.path(), |e| {
        georef(e, &[5.0, 5.0, 0.0], &[0.0; 6], None);
        e.write_tag(Tag::GdalNodata, "abc").unwrap();
    });
    let e = read_tif(&p).unwrap_err().to_string();
    assert!(e.contains("GDAL_NODATA"), "{e}");
}

#[test]
fn rgb_is_rejected() {
    let d = tempfile::tempdir().unwrap();
    let mut buf = Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf).unwrap();
        let mut img = enc.new_image::<colortype::RGB8>(2, 2).unwrap();
        georef(img.encoder(), &[5.0, 5.0, 0.0], &[0.0; 6], None);
        img.write_data(&[0u8; 12]).unwrap();
    }
    let p = d.path().join("rgb.tif");
    std::fs::write(&p, buf.into_inner()).unwrap();
    let e = read_tif(&p).unwrap_err().to_string();
    assert!(e.contains("single band"), "{e}");
}

#[test]
fn garbage_and_truncated_files_are_errors() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("g.tif");
    std::fs::write(&p, b"this is not a tiff file at all, just text\n").unwrap();
    let e = read_tif(&p).unwrap_err();
    assert!(matches!(e, IoError::Format { .. }), "{e}");
    assert!(e.to_string().contains("g.tif"));
    std::fs::write(&p, []).unwrap();
    assert!(read_tif(&p).is_err());
    // pseudo-random bytes after a valid header
    let mut x: u32 = 12345;
    let mut junk = b"II*\0".to_vec();
    for _ in 0..4000 {
        x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
        junk.push((x >> 16) as u8);
    }
    std::fs::write(&p, &junk).unwrap();
    assert!(read_tif(&p).is_err());
    // every truncation of a valid file
    let r = test_raster(40, 30);
    let good = d.path().join("good.tif");
    write_tif(
        &good,
        &r,
        &Crs {
            wkt: None,
            geokeys: Some(mgi_geokeys(1)),
        },
    )
    .unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let t = d.path().join("t.tif");
    for cut in (0..bytes.len() - 1).step_by(7) {
        std::fs::write(&t, &bytes[..cut]).unwrap();
        assert!(read_tif(&t).is_err(), "cut at {cut} of {}", bytes.len());
    }
    // flipped bytes must not panic
    for k in (8..bytes.len()).step_by(13) {
        let mut b = bytes.clone();
        b[k] ^= 0xa5;
        std::fs::write(&t, &b).unwrap();
        let _ = read_tif(&t);
    }
    assert!(matches!(read_tif(&d.path().join("missing.tif")).unwrap_err(), IoError::Read { .. }));
}
