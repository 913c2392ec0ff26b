//! Loading images and listing image folders, with errors that name the file.

use std::cmp::Ordering;
use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};

#[derive(Debug, thiserror::Error)]
pub enum ImageIoError {
    #[error("{path}: cannot read image: {reason}")]
    Decode { path: String, reason: String },
    #[error("{path}: cannot list folder: {source}")]
    Folder { path: String, source: std::io::Error },
    #[error("{path}: no images (.png, .jpg, .jpeg, .bmp) in this folder")]
    Empty { path: String },
}

/// Why image bytes do not decode (the caller names the file).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DecodeError {
    #[error("empty file (0 bytes)")]
    Empty,
    #[error("not an image this build reads (PNG, JPEG, BMP)")]
    UnknownFormat,
    #[error("JPEG data ends early (premature end of data: no end-of-image marker after the last scan)")]
    JpegEndsEarly,
    /// The codec's own message (bad CRC, missing data, …).
    #[error("{0}")]
    Codec(String),
}

/// File endings read as images.
pub const IMAGE_EXTENSIONS: [&str; 4] = ["png", "jpg", "jpeg", "bmp"];

pub fn is_image_path(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| IMAGE_EXTENSIONS.iter().any(|x| x.eq_ignore_ascii_case(e)))
}

/// Whether JPEG data holds its end-of-image marker after its last scan.
/// Inside entropy-coded data 0xFF is always followed by 0x00 or a restart
/// marker, so FF D9 after the last start-of-scan (FF DA) is the end; data a
/// camera appends after it is allowed.
pub fn jpeg_is_complete(data: &[u8]) -> bool {
    let last_scan = data.windows(2).rposition(|w| w == [0xFF, 0xDA]);
    last_scan.is_some_and(|s| data[s..].windows(2).any(|w| w == [0xFF, 0xD9]))
}

/// Decodes image bytes as 8-bit RGB, strictly: empty data and JPEG data
/// that ends early are errors (the decoder alone would fill the missing
/// part with grey); PNG's own checks catch bad CRCs and missing data.
pub fn decode_rgb(data: &[u8]) -> Result<RgbImage, DecodeError> {
    if data.is_empty() {
        return Err(DecodeError::Empty);
    }
    let format = image::guess_format(data).map_err(|_| DecodeError::UnknownFormat)?;
    if format == image::ImageFormat::Jpeg && !jpeg_is_complete(data) {
        return Err(DecodeError::JpegEndsEarly);
    }
    let img = image::load_from_memory_with_format(data, format).map_err(|e| DecodeError::Codec(e.to_string()))?;
    Ok(img.into_rgb8())
}

/// An image's size from its header, without decoding; an empty file says so.
pub fn header_size(path: &Path) -> Result<(u32, u32), ImageIoError> {
    let err = |reason: String| ImageIoError::Decode { path: path.display().to_string(), reason };
    if std::fs::metadata(path).map_err(|e| err(e.to_string()))?.len() == 0 {
        return Err(err("empty file (0 bytes)".into()));
    }
    image::image_dimensions(path).map_err(|e| err(e.to_string()))
}

/// Decodes an image file as 8-bit RGB (see [`decode_rgb`]); errors name the file.
pub fn load_rgb(path: &Path) -> Result<RgbImage, ImageIoError> {
    let err = |reason: String| ImageIoError::Decode { path: path.display().to_string(), reason };
    let data = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    decode_rgb(&data).map_err(|e| err(e.to_string()))
}

/// Decodes an image and keeps, per pixel, its brightest channel.
pub fn load_max_channel(path: &Path) -> Result<GrayImage, ImageIoError> {
    let rgb = load_rgb(path)?;
    Ok(GrayImage::from_fn(rgb.width(), rgb.height(), |x, y| {
        let p = rgb.get_pixel(x, y).0;
        image::Luma([p[0].max(p[1]).max(p[2])])
    }))
}

/// The images in a folder, in natural order (frame2 before frame10).
pub fn list_images(dir: &Path) -> Result<Vec<PathBuf>, ImageIoError> {
    let folder_err = |source| ImageIoError::Folder { path: dir.display().to_string(), source };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(folder_err)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && is_image_path(p))
        .collect();
    if files.is_empty() {
        return Err(ImageIoError::Empty { path: dir.display().to_string() });
    }
    files.sort_by(|a, b| natural_cmp(&file_name(a), &file_name(b)));
    Ok(files)
}

pub fn file_name(p: &Path) -> String {
    p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

pub fn file_stem(p: &Path) -> String {
    p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

/// Compares strings with digit runs read as numbers ("frame2" < "frame10"),
/// ignoring case first and using it only to break ties.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    natural_cmp_bytes(a.to_ascii_lowercase().as_bytes(), b.to_ascii_lowercase().as_bytes()).then_with(|| a.cmp(b))
}

fn natural_cmp_bytes(mut a: &[u8], mut b: &[u8]) -> Ordering {
    loop {
        match (a.first(), b.first()) {
            (None, None) => return Ordering::Equal,
            (None, _) => return Ordering::Less,
            (_, None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let (da, ra) = split_digits(a);
                let (db, rb) = split_digits(b);
                let (ta, tb) = (trim_zeros(da), trim_zeros(db));
                let ord = ta.len().cmp(&tb.len()).then(ta.cmp(tb)).then(da.len().cmp(&db.len()));
                if ord != Ordering::Equal {
                    return ord;
                }
                (a, b) = (ra, rb);
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                (a, b) = (&a[1..], &b[1..]);
            }
        }
    }
}

fn split_digits(s: &[u8]) -> (&[u8], &[u8]) {
    let n = s.iter().take_while(|c| c.is_ascii_digit()).count();
    s.split_at(n)
}

fn trim_zeros(s: &[u8]) -> &[u8] {
    let n = s.iter().take_while(|&&c| c == b'0').count();
    &s[n.min(s.len().saturating_sub(1))..]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order() {
        let mut v = vec!["frame10.jpg", "frame2.jpg", "frame1.jpg", "Frame3.jpg", "frame02.jpg"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, ["frame1.jpg", "frame2.jpg", "frame02.jpg", "Frame3.jpg", "frame10.jpg"]);
    }

    #[test]
    fn truncated_and_missing_files_are_errors() {
        let dir = crate::fsutil::ScratchDir::new("unit-imageio-truncated").unwrap();
        let good = dir.join("a.png");
        RgbImage::from_pixel(64, 64, image::Rgb([10, 200, 30])).save(&good).unwrap();
        let bytes = std::fs::read(&good).unwrap();
        let cut = dir.join("cut.png");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let e = load_rgb(&cut).unwrap_err().to_string();
        assert!(e.contains("cut.png"), "{e}");
        assert!(load_rgb(&dir.join("none.png")).is_err());
        let empty = dir.join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        assert!(matches!(list_images(&empty), Err(ImageIoError::Empty { .. })));
    }

    fn encoded(format: image::ImageFormat) -> Vec<u8> {
        let img = RgbImage::from_fn(64, 48, |x, y| image::Rgb([(x * 4) as u8, (y * 5) as u8, 90]));
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, format).unwrap();
        out.into_inner()
    }

    #[test]
    fn truncated_and_foreign_data_are_errors() {
        let jpeg = encoded(image::ImageFormat::Jpeg);
        assert!(decode_rgb(&jpeg).is_ok() && jpeg_is_complete(&jpeg));
        let mut trailer = jpeg.clone();
        trailer.extend(b"camera trailer");
        assert!(decode_rgb(&trailer).is_ok(), "data after the end marker is allowed");
        for cut in [jpeg.len() / 2, jpeg.len() - 2] {
            let e = decode_rgb(&jpeg[..cut]).unwrap_err();
            assert_eq!(e, DecodeError::JpegEndsEarly);
            assert!(e.to_string().contains("JPEG data ends early"), "{e}");
        }
        let png = encoded(image::ImageFormat::Png);
        assert!(decode_rgb(&png).is_ok());
        assert!(decode_rgb(&png[..png.len() / 2]).is_err(), "truncated PNG");
        let mut bad_crc = png.clone();
        // The IHDR chunk's CRC sits at bytes 29..33.
        bad_crc[30] ^= 0xFF;
        assert!(decode_rgb(&bad_crc).is_err(), "PNG with a bad CRC");
        assert_eq!(decode_rgb(&[]).unwrap_err().to_string(), "empty file (0 bytes)");
        let e = decode_rgb(b"just some notes").unwrap_err();
        assert!(e == DecodeError::UnknownFormat && e.to_string().contains("not an image"));
    }

    #[test]
    fn errors_name_the_file() {
        // Its own folder: tests run in parallel, and each removes its own.
        let dir = crate::fsutil::ScratchDir::new("unit-imageio-names").unwrap();
        let p = dir.join("frame3.jpg");
        let jpeg = encoded(image::ImageFormat::Jpeg);
        std::fs::write(&p, &jpeg[..jpeg.len() / 3]).unwrap();
        let e = load_rgb(&p).unwrap_err().to_string();
        assert!(e.contains("frame3.jpg") && e.contains("ends early"), "{e}");
    }
}
