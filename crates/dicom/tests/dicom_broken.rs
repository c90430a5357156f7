//! Broken and unusual series, made by jawcad's writer in a temporary folder and then damaged byte by
//! byte: each must give the expected typed error naming the file (and no volume), or, where the options
//! allow it, the volume a closed form predicts.

use jawcad_core::{Matrix3, Point3, Vector3};
use jawcad_dicom::dicom_geometry::{SpacingPolicy, TiltPolicy};
use jawcad_dicom::dicom_read::{read_dicom_series, DicomReadOptions, SeriesSelect};
use jawcad_dicom::dicom_write::{write_dicom_series, DicomWriteOptions, PixelEncoding};
use jawcad_dicom::{read_scan, DicomError, ScanReadOptions};
use jawcad_volume::Volume;
use std::path::{Path, PathBuf};

const DX: f64 = 0.3; // column spacing (mm)
const DY: f64 = 0.45; // row spacing (mm)
const DZ: f64 = 1.5; // slice step (mm)

/// 7 × 5 × `nk` voxels, value `100 + 20·z` at slice position z = k·DZ (linear along the normal, so
/// linear interpolation between slices is exact) plus `i + 10·j` (to see in-plane shifts).
fn ramp(nk: usize) -> Volume<i16> {
    let (nx, ny) = (7, 5);
    let mut data = Vec::new();
    for k in 0..nk {
        for j in 0..ny {
            for i in 0..nx {
                data.push((100.0 + 20.0 * k as f64 * DZ) as i16 + (i + 10 * j) as i16);
            }
        }
    }
    Volume::from_data([nx, ny, nk], [DX, DY, DZ], Point3::new(-20.0, 10.0, 50.0), Matrix3::identity(), data)
        .unwrap()
}

fn series(tmp: &Path, name: &str, v: &Volume<i16>) -> PathBuf {
    let dir = tmp.join(name);
    write_dicom_series(&dir, v, &DicomWriteOptions::default()).unwrap();
    dir
}

fn im(dir: &Path, k: usize) -> PathBuf {
    dir.join(format!("IM{k:04}.dcm"))
}

/// (tag, header start, value start, value length) of each top-level element of an explicit-VR LE file.
fn elements(b: &[u8]) -> Vec<(u32, usize, usize, usize)> {
    let mut out = Vec::new();
    let mut pos = 132;
    while pos + 8 <= b.len() {
        let tag = ((u16::from_le_bytes([b[pos], b[pos + 1]]) as u32) << 16)
            | u16::from_le_bytes([b[pos + 2], b[pos + 3]]) as u32;
        let vr = &b[pos + 4..pos + 6];
        let (len, hdr) = if matches!(vr, b"OB" | b"OW" | b"SQ" | b"UN" | b"UT") {
            (u32::from_le_bytes([b[pos + 8], b[pos + 9], b[pos + 10], b[pos + 11]]) as usize, 12)
        } else {
            (u16::from_le_bytes([b[pos + 6], b[pos + 7]]) as usize, 8)
        };
        out.push((tag, pos, pos + hdr, len));
        pos += hdr + len;
    }
    out
}

/// Replaces the value of a short-VR element (padding to even length with a space).
fn set_text(path: &Path, tag: u32, value: &str) {
    let b = std::fs::read(path).unwrap();
    let (_, h, v, len) = *elements(&b).iter().find(|e| e.0 == tag).unwrap();
    let mut val = value.as_bytes().to_vec();
    if val.len() % 2 == 1 {
        val.push(if tag == 0x0020_000E { 0 } else { b' ' });
    }
    let mut out = b[..v].to_vec();
    out[h + 6..h + 8].copy_from_slice(&(val.len() as u16).to_le_bytes());
    out.extend_from_slice(&val);
    out.extend_from_slice(&b[v + len..]);
    std::fs::write(path, out).unwrap();
}

fn set_us(path: &Path, tag: u32, value: u16) {
    let mut b = std::fs::read(path).unwrap();
    let (_, _, v, _) = *elements(&b).iter().find(|e| e.0 == tag).unwrap();
    b[v..v + 2].copy_from_slice(&value.to_le_bytes());
    std::fs::write(path, b).unwrap();
}

fn file_name(e: &DicomError) -> String {
    e.path().file_name().unwrap().to_string_lossy().into_owned()
}

fn ipp_of(v: &Volume<i16>, k: usize) -> Point3 {
    v.index_to_lps([0.0, 0.0, k as f64])
}

fn set_ipp(path: &Path, p: Point3) {
    set_text(path, 0x0020_0032, &format!("{}\\{}\\{}", p.x, p.y, p.z));
}

#[test]
fn broken_missing_slice_is_refused_by_default_and_interpolated_on_request() {
    let tmp = tempfile::tempdir().unwrap();
    let v = ramp(6);
    let dir = series(tmp.path(), "s", &v);
    std::fs::remove_file(im(&dir, 4)).unwrap();
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    match &e {
        DicomError::MissingSlice { path, next, gap_mm, step_mm, n_missing } => {
            assert!(path.ends_with("IM0003.dcm") && next.ends_with("IM0005.dcm"), "{e}");
            assert!(
                (gap_mm - 2.0 * DZ).abs() < 1e-9 && (step_mm - DZ).abs() < 1e-9 && *n_missing == 1,
                "{e}"
            );
        }
        _ => panic!("expected MissingSlice, got {e}"),
    }
    // Accept does not accept a gap either.
    let accept = DicomReadOptions { spacing: SpacingPolicy::Accept, ..Default::default() };
    assert!(matches!(read_dicom_series(&dir, &accept), Err(DicomError::MissingSlice { .. })));
    // Resample: 6 slices again at 1.5 mm; the missing one is the linear ramp's value there exactly.
    let opts = DicomReadOptions { spacing: SpacingPolicy::Resample, ..Default::default() };
    let (r, info) = read_dicom_series(&dir, &opts).unwrap();
    assert_eq!(r.dims(), [7, 5, 6]);
    assert_eq!(r.data(), v.data());
    assert!((r.spacing()[2] - DZ).abs() < 1e-12);
    assert!(info.spacing.resampled && !info.spacing.uniform);
    assert_eq!(info.spacing.missing.len(), 1);
    assert_eq!(info.n_slices, 5);
}

#[test]
fn broken_uneven_spacing_refused_accepted_or_resampled() {
    let tmp = tempfile::tempdir().unwrap();
    let v = ramp(5);
    let dir = series(tmp.path(), "s", &v);
    // Slice 3 (k = 2, z = 3 mm) moved 0.3 mm up: steps 1.5, 1.8, 1.2, 1.5.
    let p = ipp_of(&v, 2) + Vector3::new(0.0, 0.0, 0.3);
    set_ipp(&im(&dir, 3), p);
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    assert!(matches!(e, DicomError::UnevenSpacing { .. }), "{e}");
    assert_eq!(file_name(&e), "IM0002.dcm");
    let accept = DicomReadOptions { spacing: SpacingPolicy::Accept, ..Default::default() };
    let (a, info) = read_dicom_series(&dir, &accept).unwrap();
    assert_eq!(a.data(), v.data());
    assert!((info.spacing.max_position_error_mm - 0.3).abs() < 1e-9, "{:?}", info.spacing);
    assert_eq!(info.spacing.n_uneven_steps, 2);
    // Resample at the median step (1.5 mm): output slice 2 (z = 3) lies between inputs at 1.5 and 3.3,
    // weight 1.5/1.8 of the upper one, whose stored value is still the ramp at z = 3.
    let res = DicomReadOptions { spacing: SpacingPolicy::Resample, ..Default::default() };
    let (r, _) = read_dicom_series(&dir, &res).unwrap();
    assert_eq!(r.dims(), [7, 5, 5]);
    let (lo, hi) = (v.get(3, 2, 1).unwrap() as f64, v.get(3, 2, 2).unwrap() as f64);
    let w = 1.5 / 1.8;
    assert_eq!(r.get(3, 2, 2).unwrap(), (lo * (1.0 - w) + hi * w).round() as i16);
    assert_eq!(r.get(3, 2, 0).unwrap(), v.get(3, 2, 0).unwrap());
}

#[test]
fn broken_gantry_tilt_is_resampled_exactly_or_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let v = ramp(4);
    let dir = series(tmp.path(), "s", &v);
    // Each slice shifted one row (DY) further along the column direction (+y): tilt atan(DY/DZ).
    for k in 0..4 {
        set_ipp(&im(&dir, k + 1), ipp_of(&v, k) + Vector3::new(0.0, k as f64 * DY, 0.0));
    }
    let (r, info) = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap();
    let angle = (DY / DZ).atan().to_degrees();
    assert!(info.tilt.detected && info.tilt.resampled);
    assert!((info.tilt.angle_deg - angle).abs() < 1e-9, "{} vs {angle}", info.tilt.angle_deg);
    assert!((info.tilt.max_shift_mm - 3.0 * DY).abs() < 1e-9);
    // The grid is the first slice's, stacked along the true normal: voxel (i, j, k) of the output is
    // input pixel (i, j − k) of slice k (an exact whole-pixel shift), air where that is outside.
    assert_eq!(r.origin(), ipp_of(&v, 0));
    assert_eq!(*r.direction(), Matrix3::identity());
    assert_eq!(r.dims(), [7, 5, 4]);
    for k in 0..4 {
        for j in 0..5 {
            for i in 0..7 {
                let expect = if j >= k { v.get(i, j - k, k).unwrap() } else { -1024 };
                assert_eq!(r.get(i, j, k).unwrap(), expect, "({i}, {j}, {k})");
            }
        }
    }
    let refuse = DicomReadOptions { tilt: TiltPolicy::Refuse, ..Default::default() };
    match read_dicom_series(&dir, &refuse) {
        Err(DicomError::GantryTilt { tilt_deg, path, .. }) => {
            assert!((tilt_deg - angle).abs() < 1e-9);
            assert_eq!(path, dir);
        }
        other => panic!("expected GantryTilt, got {other:?}"),
    }
}

#[test]
fn broken_mixed_series_lists_both_and_reads_the_chosen_one() {
    let tmp = tempfile::tempdir().unwrap();
    let v = ramp(4);
    let dir = series(tmp.path(), "s", &v);
    let other = "2.25.1234567";
    for k in [3, 4] {
        set_text(&im(&dir, k), 0x0020_000E, other);
        set_text(&im(&dir, k), 0x0020_0011, "7");
        set_text(&im(&dir, k), 0x0008_103E, "bone");
    }
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    let DicomError::SeveralSeries { series, path } = &e else { panic!("expected SeveralSeries, got {e}") };
    assert_eq!(path, &dir);
    assert_eq!(series.len(), 2);
    let s = series.iter().find(|s| s.series_instance_uid == other).unwrap();
    assert_eq!((s.series_number, s.description.as_str(), s.n_files, s.size), (Some(7), "bone", 2, [7, 5]));
    let msg = e.to_string();
    assert!(msg.contains(other) && msg.contains("2 slices of 7×5") && msg.contains("\"bone\""), "{msg}");
    // By number, by UID prefix, by exact UID.
    for sel in [SeriesSelect::Number(7), SeriesSelect::Uid("2.25.1234".into()), SeriesSelect::from_arg(other)]
    {
        let (r, info) =
            read_dicom_series(&dir, &DicomReadOptions { series: sel, ..Default::default() }).unwrap();
        assert_eq!((r.dims(), info.series_instance_uid.as_str()), ([7, 5, 2], other));
        assert_eq!(r.data(), &v.data()[2 * 35..]);
    }
    assert_eq!(SeriesSelect::from_arg("7"), SeriesSelect::Number(7));
    let e =
        read_dicom_series(&dir, &DicomReadOptions { series: SeriesSelect::Number(3), ..Default::default() })
            .unwrap_err();
    assert!(matches!(e, DicomError::NoSuchSeries { .. }), "{e}");
    // "2.25." prefixes both.
    let e = read_dicom_series(
        &dir,
        &DicomReadOptions { series: SeriesSelect::Uid("2.25.".into()), ..Default::default() },
    )
    .unwrap_err();
    assert!(matches!(&e, DicomError::NoSuchSeries { why, .. } if why.contains("several")), "{e}");
}

#[test]
fn broken_no_pixel_data_truncation_and_non_dicom_files() {
    let tmp = tempfile::tempdir().unwrap();
    let v = ramp(3);
    let dir = series(tmp.path(), "s", &v);
    // A non-DICOM file is skipped and counted.
    std::fs::write(dir.join("notes.txt"), b"scanned on a Tuesday").unwrap();
    let (_, info) = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap();
    assert_eq!((info.n_not_dicom, info.n_slices), (1, 3));
    // No PixelData: the file ends right before (7FE0,0010).
    let p = im(&dir, 2);
    let b = std::fs::read(&p).unwrap();
    let px = elements(&b).iter().find(|e| e.0 == 0x7FE0_0010).unwrap().1;
    std::fs::write(&p, &b[..px]).unwrap();
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    assert!(matches!(e, DicomError::NoPixelData { .. }), "{e}");
    assert_eq!(file_name(&e), "IM0002.dcm");
    // Truncated in the middle of the pixel data.
    std::fs::write(&p, &b[..b.len() - 11]).unwrap();
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    assert!(matches!(e, DicomError::Truncated { .. }), "{e}");
    assert_eq!(file_name(&e), "IM0002.dcm");
    // Truncated inside the header.
    std::fs::write(&p, &b[..300]).unwrap();
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    assert!(matches!(e, DicomError::Truncated { .. }), "{e}");
    assert_eq!(file_name(&e), "IM0002.dcm");
    // No volume comes out of read_scan either.
    assert!(read_scan(&dir, &ScanReadOptions::default()).is_err());
}

#[test]
fn broken_rescale_tags_name_the_file_and_tag() {
    let tmp = tempfile::tempdir().unwrap();
    let v = ramp(3);
    let dir = series(tmp.path(), "s", &v);
    let p = im(&dir, 3);
    for (value, why) in [("0", "slope of 0"), ("abc", "not a decimal"), ("NaN", "not finite")] {
        set_text(&p, 0x0028_1053, value);
        let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
        match &e {
            DicomError::BadRescale { tag, value: got, why: w, .. } => {
                assert!(
                    tag.starts_with("RescaleSlope (0028,1053)") && got == value && w.contains(why),
                    "{e}"
                );
            }
            _ => panic!("expected BadRescale, got {e}"),
        }
        assert_eq!(file_name(&e), "IM0003.dcm");
    }
    set_text(&p, 0x0028_1053, "1");
    set_text(&p, 0x0028_1052, "-10x");
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    assert!(matches!(&e, DicomError::BadRescale { tag, .. } if tag.starts_with("RescaleIntercept")), "{e}");
    // Empty rescale values in a CT: slope 1, intercept 0, counted.
    set_text(&p, 0x0028_1052, "");
    set_text(&p, 0x0028_1053, "");
    let (r, info) = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap();
    assert_eq!(info.n_rescale_defaulted, 1);
    assert_eq!(r.data(), v.data());
    // A slope that overflows i16: every voxel of that slice clamped to 32767 and counted.
    set_text(&p, 0x0028_1053, "1000");
    let (r, info) = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap();
    assert_eq!((info.n_clamped, info.rescale_varies), (35, true));
    assert!(r.data()[70..].iter().all(|&x| x == i16::MAX));
    set_text(&p, 0x0028_1053, "");
    // ... but not in an MR: its values are not HU.
    for k in 1..=3 {
        set_text(&im(&dir, k), 0x0008_0060, "MR");
    }
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    assert!(matches!(e, DicomError::MissingTag { .. }), "{e}");
    assert_eq!(file_name(&e), "IM0003.dcm");
}

#[test]
fn broken_inconsistent_slices_name_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let v = ramp(3);
    let dir = series(tmp.path(), "s", &v);
    set_text(&im(&dir, 2), 0x0028_0030, "0.45\\0.31");
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    assert!(matches!(&e, DicomError::InconsistentSlice { field, .. } if field == "PixelSpacing"), "{e}");
    assert_eq!(file_name(&e), "IM0002.dcm");
    set_text(&im(&dir, 2), 0x0028_0030, "0.45\\0.3");
    set_text(&im(&dir, 3), 0x0020_0037, "1\\0\\0\\0\\0.9\\0.43589");
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    assert!(
        matches!(&e, DicomError::InconsistentSlice { field, .. } if field == "ImageOrientationPatient"),
        "{e}"
    );
    assert_eq!(file_name(&e), "IM0003.dcm");
    set_text(&im(&dir, 3), 0x0020_0037, "1\\0\\0\\0\\1\\0");
    set_us(&im(&dir, 1), 0x0028_0010, 4);
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    assert!(matches!(&e, DicomError::InconsistentSlice { field, .. } if field == "Columns×Rows"), "{e}");
    // The first slice in file-name order is the reference, so the other two are "inconsistent".
    assert_eq!(file_name(&e), "IM0002.dcm");
    set_us(&im(&dir, 1), 0x0028_0010, 5);
    // Two files at one position.
    set_ipp(&im(&dir, 3), ipp_of(&v, 1));
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    assert!(matches!(e, DicomError::DuplicateSlice { .. }), "{e}");
    assert_eq!(file_name(&e), "IM0003.dcm");
}

/// RLE lossless (PS3.5 Annex G) written by hand: literal runs only, one fragment per frame.
fn rle_frame(pixels: &[u8]) -> Vec<u8> {
    let n = pixels.len() / 2;
    let mut segs = Vec::new();
    for byte in [1usize, 0] {
        let plane: Vec<u8> = (0..n).map(|p| pixels[2 * p + byte]).collect();
        let mut s = Vec::new();
        for run in plane.chunks(128) {
            s.push((run.len() - 1) as u8);
            s.extend_from_slice(run);
        }
        if s.len() % 2 == 1 {
            s.push(0x80); // no-op, pads the segment to even length
        }
        segs.push(s);
    }
    let mut f = vec![0u8; 64];
    f[0..4].copy_from_slice(&2u32.to_le_bytes());
    f[4..8].copy_from_slice(&64u32.to_le_bytes());
    f[8..12].copy_from_slice(&(64 + segs[0].len() as u32).to_le_bytes());
    f.extend_from_slice(&segs[0]);
    f.extend_from_slice(&segs[1]);
    f
}

#[test]
fn rle_lossless_and_unknown_transfer_syntaxes() {
    let tmp = tempfile::tempdir().unwrap();
    let v = ramp(3);
    let dir = tmp.path().join("s");
    write_dicom_series(
        &dir,
        &v,
        &DicomWriteOptions { pixel: PixelEncoding::UnsignedOffset1024, ..Default::default() },
    )
    .unwrap();
    let to_rle = |p: &Path, ts: &[u8; 20]| {
        let b = std::fs::read(p).unwrap();
        let els = elements(&b);
        let (_, ts_h, ts_v, _) = *els.iter().find(|e| e.0 == 0x0002_0010).unwrap();
        assert_eq!(ts_v - ts_h, 8);
        let (_, px_h, px_v, px_len) = *els.iter().find(|e| e.0 == 0x7FE0_0010).unwrap();
        let mut out = b[..px_h].to_vec();
        out[ts_v..ts_v + 20].copy_from_slice(ts);
        out.extend_from_slice(&[0xE0, 0x7F, 0x10, 0x00, b'O', b'B', 0, 0, 0xFF, 0xFF, 0xFF, 0xFF]);
        out.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0, 0, 0, 0, 0]);
        let frame = rle_frame(&b[px_v..px_v + px_len]);
        out.extend_from_slice(&[0xFE, 0xFF, 0x00, 0xE0]);
        out.extend_from_slice(&(frame.len() as u32).to_le_bytes());
        out.extend_from_slice(&frame);
        out.extend_from_slice(&[0xFE, 0xFF, 0xDD, 0xE0, 0, 0, 0, 0]);
        std::fs::write(p, out).unwrap();
    };
    for k in 1..=3 {
        to_rle(&im(&dir, k), b"1.2.840.10008.1.2.5\0");
    }
    let (r, info) = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap();
    assert_eq!(r.data(), v.data());
    assert_eq!(info.transfer_syntaxes, ["1.2.840.10008.1.2.5"]);
    // JPEG-LS: refused naming the syntax and its name.
    let b = std::fs::read(im(&dir, 2)).unwrap();
    let at = b.windows(20).position(|w| w == b"1.2.840.10008.1.2.5\0").unwrap();
    let mut c = b.clone();
    c[at..at + 22].copy_from_slice(b"1.2.840.10008.1.2.4.80");
    // The value grew by 2 bytes: fix its length and the meta group length.
    let add2 = |c: &mut [u8], at: usize, n: usize| {
        let mut w = [0u8; 4];
        w[..n].copy_from_slice(&c[at..at + n]);
        let v = u32::from_le_bytes(w) + 2;
        c[at..at + n].copy_from_slice(&v.to_le_bytes()[..n]);
    };
    add2(&mut c, at - 2, 2);
    add2(&mut c, 140, 4);
    std::fs::write(im(&dir, 2), [&c[..at + 22], &b[at + 20..]].concat()).unwrap();
    let e = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap_err();
    match &e {
        DicomError::UnsupportedTransferSyntax { uid, name, .. } => {
            assert_eq!(
                (uid.as_str(), name.as_str()),
                ("1.2.840.10008.1.2.4.80", "JPEG-LS Lossless Image Compression")
            );
        }
        _ => panic!("expected UnsupportedTransferSyntax, got {e}"),
    }
    assert_eq!(file_name(&e), "IM0002.dcm");
}

/// Replaces the TransferSyntaxUID of the meta group (fixing its length and the group length).
fn with_ts(b: &[u8], ts: &str) -> Vec<u8> {
    let els = elements(b);
    let (_, h, v, len) = *els.iter().find(|e| e.0 == 0x0002_0010).unwrap();
    let mut val = ts.as_bytes().to_vec();
    if val.len() % 2 == 1 {
        val.push(0);
    }
    let grow = val.len() as i64 - len as i64;
    let mut out = b[..v].to_vec();
    out[h + 6..h + 8].copy_from_slice(&(val.len() as u16).to_le_bytes());
    let gl = u32::from_le_bytes([out[140], out[141], out[142], out[143]]) as i64 + grow;
    out[140..144].copy_from_slice(&(gl as u32).to_le_bytes());
    out.extend_from_slice(&val);
    out.extend_from_slice(&b[v + len..]);
    out
}

#[test]
fn big_endian_and_deflated_syntaxes_read_back_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let v = ramp(3);
    for (name, ts) in [("be", "1.2.840.10008.1.2.2"), ("deflate", "1.2.840.10008.1.2.1.99")] {
        let dir = tmp.path().join(name);
        write_dicom_series(&dir, &v, &DicomWriteOptions::default()).unwrap();
        for k in 1..=3 {
            let p = im(&dir, k);
            let b = with_ts(&std::fs::read(&p).unwrap(), ts);
            let els = elements(&b);
            let start = els.iter().find(|e| e.0 >> 16 != 0x0002).unwrap().1;
            let mut out = b[..start].to_vec();
            if name == "be" {
                // PS3.5 7.3: tags, lengths and binary values big endian; text unchanged.
                for &(tag, h, v, len) in els.iter().filter(|e| e.0 >> 16 != 0x0002) {
                    out.extend_from_slice(&((tag >> 16) as u16).to_be_bytes());
                    out.extend_from_slice(&(tag as u16).to_be_bytes());
                    let vr = &b[h + 4..h + 6];
                    out.extend_from_slice(vr);
                    if v - h == 12 {
                        out.extend_from_slice(&[0, 0]);
                        out.extend_from_slice(&(len as u32).to_be_bytes());
                    } else {
                        out.extend_from_slice(&(len as u16).to_be_bytes());
                    }
                    if vr == b"US" || vr == b"OW" {
                        for w in b[v..v + len].chunks_exact(2) {
                            out.extend_from_slice(&[w[1], w[0]]);
                        }
                    } else {
                        out.extend_from_slice(&b[v..v + len]);
                    }
                }
            } else {
                use std::io::Write;
                let mut e = flate2::write::DeflateEncoder::new(Vec::new(), flate2::Compression::default());
                e.write_all(&b[start..]).unwrap();
                out.extend_from_slice(&e.finish().unwrap());
            }
            std::fs::write(&p, out).unwrap();
        }
        let (r, info) = read_dicom_series(&dir, &DicomReadOptions::default()).unwrap();
        assert_eq!(r.data(), v.data(), "{name}");
        assert_eq!(r.origin(), v.origin());
        assert_eq!(info.transfer_syntaxes, [ts]);
    }
}
