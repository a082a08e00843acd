//! JPEG decoding through libjpeg-turbo (TurboJPEG 3, built with its SIMD code): straight to
//! grey (the luma component only: no chroma upsampling, no colour conversion), optionally
//! only a rectangle of the image (through libjpeg's own API, csrc/jpeg_rows.c: rows above
//! it are entropy-decoded but not transformed, rows below it not read at all, columns
//! outside it not transformed; TurboJPEG's own cropping would entropy-decode every row
//! below it too) and optionally at a reduced scale (1/2 to 1/8, in the DCT).
//!
//! Used for MJPEG video frames (each packet is a JPEG image) and for JPEG photos. A
//! warning from the library (a damaged or truncated image that decoded partly) is an
//! error here: such pixels are never measured.

use anyhow::{anyhow, bail, Result};
use turbojpeg::raw;

/// A rectangle of an image (pixels).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelRect {
    /// Left column.
    pub x: usize,
    /// Top row.
    pub y: usize,
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
}

/// A JPEG image's size and the horizontal block size a crop must start on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JpegHeader {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// Width of the image's MCU (8 or 16 px): a cropped decode starts on a multiple of it.
    pub mcu_width: usize,
}

/// A TurboJPEG decompressor (one per thread).
pub struct JpegDecoder {
    handle: raw::tjhandle,
}

// SAFETY: a TurboJPEG handle may move between threads; it is used by one at a time (&mut).
unsafe impl Send for JpegDecoder {}

impl Drop for JpegDecoder {
    fn drop(&mut self) {
        // SAFETY: the handle came from tj3Init and is destroyed once.
        unsafe { raw::tj3Destroy(self.handle) }
    }
}

impl JpegDecoder {
    /// A new decompressor.
    pub fn new() -> Result<JpegDecoder> {
        // SAFETY: plain constructor call.
        let handle = unsafe { raw::tj3Init(raw::TJINIT_TJINIT_DECOMPRESS as libc::c_int) };
        if handle.is_null() {
            bail!("cannot create a libjpeg-turbo decompressor");
        }
        let d = JpegDecoder { handle };
        // Stop on warnings (corrupt data): a partly decoded image is an error.
        // SAFETY: valid handle, documented parameter.
        unsafe { raw::tj3Set(d.handle, raw::TJPARAM_TJPARAM_STOPONWARNING as i32, 1) };
        Ok(d)
    }

    fn error(&self) -> anyhow::Error {
        // SAFETY: the handle is valid; the string is owned by the handle and copied here.
        let msg = unsafe { std::ffi::CStr::from_ptr(raw::tj3GetErrorStr(self.handle)) };
        anyhow!("JPEG: {}", msg.to_string_lossy())
    }

    /// Reads the header of `data`.
    pub fn header(&mut self, data: &[u8]) -> Result<JpegHeader> {
        // SAFETY: data is a valid slice for the call.
        let r = unsafe { raw::tj3DecompressHeader(self.handle, data.as_ptr(), data.len() as _) };
        if r != 0 {
            return Err(self.error());
        }
        // SAFETY: valid handle; read-only parameters set by the header call.
        let get = |p: raw::TJPARAM| unsafe { raw::tj3Get(self.handle, p as i32) };
        let (w, h) = (
            get(raw::TJPARAM_TJPARAM_JPEGWIDTH),
            get(raw::TJPARAM_TJPARAM_JPEGHEIGHT),
        );
        if w <= 0 || h <= 0 {
            bail!("JPEG: no image size in the header");
        }
        let subsamp = get(raw::TJPARAM_TJPARAM_SUBSAMP);
        // 4:2:2 and 4:2:0 (and 4:1:1) have 16 or 32 px wide MCUs; 4:4:4, 4:4:0 and grey 8.
        let mcu_width = match subsamp as raw::TJSAMP {
            raw::TJSAMP_TJSAMP_422 | raw::TJSAMP_TJSAMP_420 => 16,
            raw::TJSAMP_TJSAMP_411 | raw::TJSAMP_TJSAMP_441 => 32,
            _ => 8,
        };
        Ok(JpegHeader {
            width: w as usize,
            height: h as usize,
            mcu_width,
        })
    }

    /// Decodes the luma of `data` into `out` (rows of `rect.width` bytes, no padding; `out`
    /// is resized and reused) at 1/`scale_denom` of its size (1, 2, 4 or 8), or only the
    /// rectangle `crop` at full scale. Returns the rectangle decoded, in the full-scale
    /// image's pixels for a crop (its left edge moved down to a multiple of the MCU width),
    /// in scaled pixels otherwise.
    pub fn decode_gray(
        &mut self,
        data: &[u8],
        scale_denom: usize,
        crop: Option<PixelRect>,
        out: &mut Vec<u8>,
    ) -> Result<PixelRect> {
        if let Some(c) = crop {
            if scale_denom == 1 {
                let hdr = self.header(data)?;
                return decode_gray_rows(data, clamp_crop(c, &hdr)?, hdr.mcu_width, out);
            }
        }
        let region = self.prepare(data, scale_denom, crop)?;
        out.resize(region.width * region.height, 0);
        self.decompress(data, out, region.width)?;
        Ok(region)
    }

    /// Like [`JpegDecoder::decode_gray`] of the whole image at full scale, into `out`
    /// (exactly width x height bytes, rows `width` apart), e.g. an OpenCV matrix's buffer.
    pub fn decode_gray_full_into(&mut self, data: &[u8], out: &mut [u8]) -> Result<PixelRect> {
        let region = self.prepare(data, 1, None)?;
        if out.len() != region.width * region.height {
            bail!(
                "JPEG: a {}x{} image for a buffer of {} bytes",
                region.width,
                region.height,
                out.len()
            );
        }
        self.decompress(data, out, region.width)?;
        Ok(region)
    }

    /// Decodes `data` in colour (BGR, 3 bytes per pixel, rows of `3 * width` bytes; `out`
    /// is resized and reused) at 1/`scale_denom` of its size (1, 2, 4 or 8; scaled in the
    /// DCT, so a quarter-size preview costs a fraction of a full decode). Returns the
    /// decoded size.
    pub fn decode_bgr(
        &mut self,
        data: &[u8],
        scale_denom: usize,
        out: &mut Vec<u8>,
    ) -> Result<PixelRect> {
        let region = self.prepare(data, scale_denom, None)?;
        out.resize(region.width * region.height * 3, 0);
        // SAFETY: `out` holds width * height * 3 bytes, pitch = 3 * width.
        let r = unsafe {
            raw::tj3Decompress8(
                self.handle,
                data.as_ptr(),
                data.len() as _,
                out.as_mut_ptr(),
                (region.width * 3) as i32,
                raw::TJPF_TJPF_BGR,
            )
        };
        if r != 0 {
            return Err(self.error());
        }
        Ok(region)
    }

    /// Reads the header and sets the scale and crop; returns the rectangle to decode.
    fn prepare(
        &mut self,
        data: &[u8],
        scale_denom: usize,
        crop: Option<PixelRect>,
    ) -> Result<PixelRect> {
        let hdr = self.header(data)?;
        if !matches!(scale_denom, 1 | 2 | 4 | 8) || (crop.is_some() && scale_denom != 1) {
            bail!("JPEG: scale 1/{scale_denom} with a crop {crop:?} is not supported");
        }
        let sf = raw::tjscalingfactor {
            num: 1,
            denom: scale_denom as i32,
        };
        // SAFETY: valid handle and scaling factor.
        if unsafe { raw::tj3SetScalingFactor(self.handle, sf) } != 0 {
            return Err(self.error());
        }
        let scaled = |d: usize| d.div_ceil(scale_denom);
        let region = match crop {
            Some(c) => clamp_crop(c, &hdr)?,
            None => PixelRect {
                x: 0,
                y: 0,
                width: scaled(hdr.width),
                height: scaled(hdr.height),
            },
        };
        let tjr = match crop {
            Some(_) => raw::tjregion {
                x: region.x as i32,
                y: region.y as i32,
                w: region.width as i32,
                h: region.height as i32,
            },
            None => raw::tjregion {
                x: 0,
                y: 0,
                w: 0,
                h: 0,
            },
        };
        // SAFETY: valid handle; the region was checked against the header.
        if unsafe { raw::tj3SetCroppingRegion(self.handle, tjr) } != 0 {
            return Err(self.error());
        }
        Ok(region)
    }

    /// Decompresses into `out` (rows of `pitch` bytes) as set up by `prepare`.
    fn decompress(&mut self, data: &[u8], out: &mut [u8], pitch: usize) -> Result<()> {
        // SAFETY: `out` holds the prepared region's width * height bytes, pitch = width.
        let r = unsafe {
            raw::tj3Decompress8(
                self.handle,
                data.as_ptr(),
                data.len() as _,
                out.as_mut_ptr(),
                pitch as i32,
                raw::TJPF_TJPF_GRAY,
            )
        };
        if r != 0 {
            return Err(self.error());
        }
        Ok(())
    }
}

extern "C" {
    /// csrc/jpeg_rows.c: rows [y, y + h) of the luma, columns from x (moved down to the
    /// iMCU boundary) over at least w, into `out` (rows of `*w_out` bytes); 0, or -1 with a
    /// message in `msg`.
    fn omni_jpeg_gray_rows(
        data: *const u8,
        len: std::ffi::c_ulong,
        x: std::ffi::c_uint,
        y: std::ffi::c_uint,
        w: std::ffi::c_uint,
        h: std::ffi::c_uint,
        out: *mut u8,
        out_cap: usize,
        x_out: *mut std::ffi::c_uint,
        w_out: *mut std::ffi::c_uint,
        msg: *mut std::ffi::c_char,
        msg_len: usize,
    ) -> std::ffi::c_int;
}

/// Decodes the luma of the rectangle `crop` (its left edge on the MCU grid) and stops after
/// its last row: the entropy-coded rows below it are never read (csrc/jpeg_rows.c).
/// Returns the rectangle decoded (possibly wider than asked, to whole MCUs).
fn decode_gray_rows(
    data: &[u8],
    crop: PixelRect,
    mcu_width: usize,
    out: &mut Vec<u8>,
) -> Result<PixelRect> {
    // The decoded columns may widen to whole MCUs on either side.
    let cap = (crop.width + 2 * mcu_width) * crop.height;
    if out.len() < cap {
        out.resize(cap, 0);
    }
    let (mut x_out, mut w_out) = (0, 0);
    let mut msg = [0 as std::ffi::c_char; 200];
    // SAFETY: `data` and `out` are valid for their lengths, which are passed; the C side
    // writes at most `cap` bytes into `out` and a NUL-terminated message into `msg`.
    let r = unsafe {
        omni_jpeg_gray_rows(
            data.as_ptr(),
            data.len() as std::ffi::c_ulong,
            crop.x as std::ffi::c_uint,
            crop.y as std::ffi::c_uint,
            crop.width as std::ffi::c_uint,
            crop.height as std::ffi::c_uint,
            out.as_mut_ptr(),
            cap,
            &mut x_out,
            &mut w_out,
            msg.as_mut_ptr(),
            msg.len(),
        )
    };
    if r != 0 {
        // SAFETY: the C side always NUL-terminates `msg`.
        let text = unsafe { std::ffi::CStr::from_ptr(msg.as_ptr()) };
        bail!("JPEG: {}", text.to_string_lossy().trim());
    }
    let region = PixelRect {
        x: x_out as usize,
        y: crop.y,
        width: w_out as usize,
        height: crop.height,
    };
    out.truncate(region.width * region.height);
    Ok(region)
}

/// The crop inside the image, its left edge moved down to a multiple of the MCU width.
fn clamp_crop(c: PixelRect, hdr: &JpegHeader) -> Result<PixelRect> {
    let x0 = (c.x.min(hdr.width.saturating_sub(1)) / hdr.mcu_width) * hdr.mcu_width;
    let x1 = (c.x + c.width).min(hdr.width);
    let y0 = c.y.min(hdr.height);
    let y1 = (c.y + c.height).min(hdr.height);
    if x1 <= x0 || y1 <= y0 {
        bail!(
            "JPEG: crop {c:?} lies outside the {}x{} image",
            hdr.width,
            hdr.height
        );
    }
    Ok(PixelRect {
        x: x0,
        y: y0,
        width: x1 - x0,
        height: y1 - y0,
    })
}

/// Decodes a JPEG file's luma at full size straight into a new 8-bit grey matrix (no
/// copy of the pixels).
pub fn read_gray_mat(path: &std::path::Path) -> Result<opencv::core::Mat> {
    use opencv::prelude::*;
    let data = std::fs::read(path).map_err(|e| anyhow!("{}: cannot read: {e}", path.display()))?;
    let named = |e: anyhow::Error| anyhow!("{}: {e}", path.display());
    let mut d = JpegDecoder::new()?;
    let hdr = d.header(&data).map_err(named)?;
    let (Ok(rows), Ok(cols)) = (i32::try_from(hdr.height), i32::try_from(hdr.width)) else {
        bail!(
            "{}: JPEG of {}x{} px",
            path.display(),
            hdr.width,
            hdr.height
        );
    };
    // SAFETY: an 8-bit matrix with no destructor-relevant content; every byte is written
    // by the decoder below before it is read, and the matrix is dropped unread if
    // decoding fails.
    let mut m = unsafe { opencv::core::Mat::new_rows_cols(rows, cols, opencv::core::CV_8UC1)? };
    d.decode_gray_full_into(&data, m.data_bytes_mut()?)
        .map_err(named)?;
    Ok(m)
}

/// Where the first JPEG image in `data` ends (just after its end-of-image marker) when
/// what follows holds a scan of another image (a start-of-scan marker): a Motion-JPEG
/// packet that holds the remains of a second frame, whose start-of-image marker was
/// destroyed so that the stream's parser did not split it off. `None` for a single image
/// (trailing padding included) and for data that is not a whole JPEG image.
pub fn image_followed_by_another(data: &[u8]) -> Option<usize> {
    let end = image_end(data)?;
    data[end..]
        .windows(2)
        .any(|w| w == [0xFF, 0xDA])
        .then_some(end)
}

/// The end of the JPEG image `d` starts with: its marker segments walked by their lengths,
/// each scan's entropy-coded data to the next marker that is not a stuffed byte or a
/// restart, up to the end-of-image marker.
fn image_end(d: &[u8]) -> Option<usize> {
    if !d.starts_with(&[0xFF, 0xD8]) {
        return None;
    }
    let mut i = 2;
    loop {
        if *d.get(i)? != 0xFF {
            return None;
        }
        let m = *d.get(i + 1)?;
        match m {
            0xFF => i += 1,
            0xD9 => return Some(i + 2),
            0x01 | 0xD0..=0xD7 => i += 2,
            _ => {
                let len = u16::from_be_bytes([*d.get(i + 2)?, *d.get(i + 3)?]) as usize;
                i += 2 + len;
                if m == 0xDA {
                    i = scan_end(d, i)?;
                }
            }
        }
    }
}

/// The position of the marker that ends the entropy-coded data starting at `i`.
fn scan_end(d: &[u8], mut i: usize) -> Option<usize> {
    loop {
        let j = i + memchr::memchr(0xFF, d.get(i..)?)?;
        match *d.get(j + 1)? {
            0x00 | 0xD0..=0xD7 => i = j + 2,
            0xFF => i = j + 1,
            _ => return Some(j),
        }
    }
}

/// Why the structure of the JPEG image `d` is damaged, if it is: its marker segments and
/// scans walked as [`image_end`] does (no entropy decoding: a scan of memory), a byte
/// that is not a marker where one must be, a marker no JPEG image holds (FF 02 to FF BF,
/// as overwritten entropy-coded data shows), or the end of the data before the
/// end-of-image marker (a truncated frame). A cropped decode stops after its last row, so
/// damage below it would go unseen without this.
pub fn structure_damage(d: &[u8]) -> Option<String> {
    if !d.starts_with(&[0xFF, 0xD8]) {
        return Some("no start-of-image marker".into());
    }
    let truncated = |i: usize| {
        Some(format!(
            "the data ends at byte {i} of {} before the end-of-image marker (truncated)",
            d.len()
        ))
    };
    let mut i = 2;
    loop {
        match d.get(i) {
            None => return truncated(i),
            Some(0xFF) => {}
            Some(b) => return Some(format!("byte {b:#04x} at {i} where a marker must be")),
        }
        let Some(&m) = d.get(i + 1) else {
            return truncated(i);
        };
        match m {
            0xFF => i += 1,
            0xD9 => return None,
            0x01 | 0xD0..=0xD7 => i += 2,
            0xC0..=0xFE => {
                let (Some(&a), Some(&b)) = (d.get(i + 2), d.get(i + 3)) else {
                    return truncated(i);
                };
                i += 2 + u16::from_be_bytes([a, b]) as usize;
                if m == 0xDA {
                    match scan_end(d, i) {
                        Some(j) => i = j,
                        None => return truncated(d.len()),
                    }
                }
            }
            _ => return Some(format!("an invalid marker FF {m:02X} at byte {i}")),
        }
    }
}

/// Why a JPEG image is damaged, if it is: what libjpeg-turbo reports when decoding all of
/// it (a warning such as corrupt entropy-coded data or a premature end of the file, or an
/// error); `None` when it decodes cleanly. Decoders that fill the damaged part in grey and
/// say nothing (the `image` crate's) cannot tell.
pub fn damage_of(data: &[u8]) -> Option<String> {
    let mut d = match JpegDecoder::new() {
        Ok(d) => d,
        Err(e) => return Some(format!("{e:#}")),
    };
    let mut out = Vec::new();
    d.decode_gray(data, 1, None, &mut out)
        .err()
        .map(|e| format!("{e:#}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4:2:2 colour JPEG of a known luma pattern, written by the image crate's encoder...
    /// the image crate writes 4:2:0; the check below needs only that the luma matches.
    fn test_jpeg(w: u32, h: u32) -> (Vec<u8>, Vec<u8>) {
        let mut rgb = image::RgbImage::new(w, h);
        let mut luma = Vec::with_capacity((w * h) as usize);
        for y in 0..h {
            for x in 0..w {
                let v = (((x / 16 + y / 16) % 2) * 200 + 28) as u8;
                rgb.put_pixel(x, y, image::Rgb([v, v, v]));
                luma.push(v);
            }
        }
        let mut bytes = Vec::new();
        let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 95);
        image::DynamicImage::ImageRgb8(rgb)
            .write_with_encoder(enc)
            .unwrap();
        (bytes, luma)
    }

    fn mean_abs(a: &[u8], b: &[u8]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (*x as f64 - *y as f64).abs())
            .sum::<f64>()
            / a.len() as f64
    }

    #[test]
    fn grey_full_cropped_and_scaled_agree_with_the_image() {
        let (jpeg, luma) = test_jpeg(320, 240);
        let mut d = JpegDecoder::new().unwrap();
        let hdr = d.header(&jpeg).unwrap();
        assert_eq!((hdr.width, hdr.height), (320, 240));
        let mut out = Vec::new();
        let full = d.decode_gray(&jpeg, 1, None, &mut out).unwrap();
        assert_eq!((full.width, full.height), (320, 240));
        assert!(mean_abs(&out, &luma) < 3.0, "{}", mean_abs(&out, &luma));
        let whole = out.clone();
        // A crop: the same pixels as the full decode, from an MCU-aligned left edge.
        let want = PixelRect {
            x: 37,
            y: 51,
            width: 90,
            height: 70,
        };
        let r = d.decode_gray(&jpeg, 1, Some(want), &mut out).unwrap();
        assert_eq!(r.x % hdr.mcu_width, 0);
        assert!(r.x <= want.x && r.x + r.width >= want.x + want.width);
        assert_eq!((r.y, r.height), (51, 70));
        for row in 0..r.height {
            let a = &out[row * r.width..(row + 1) * r.width];
            let s = (r.y + row) * 320 + r.x;
            assert_eq!(a, &whole[s..s + r.width], "row {row}");
        }
        // 1/4 scale.
        let q = d.decode_gray(&jpeg, 4, None, &mut out).unwrap();
        assert_eq!((q.width, q.height), (80, 60));
    }

    #[test]
    fn a_file_decodes_into_a_matrix_like_the_buffer_decode() {
        use opencv::prelude::*;
        let (jpeg, _) = test_jpeg(320, 240);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.jpg");
        std::fs::write(&path, &jpeg).unwrap();
        let m = read_gray_mat(&path).unwrap();
        assert_eq!((m.cols(), m.rows()), (320, 240));
        let mut out = Vec::new();
        JpegDecoder::new()
            .unwrap()
            .decode_gray(&jpeg, 1, None, &mut out)
            .unwrap();
        assert_eq!(m.data_bytes().unwrap(), &out[..]);
        assert!(read_gray_mat(&dir.path().join("none.jpg")).is_err());
    }

    #[test]
    fn a_second_image_after_the_first_is_found_and_padding_is_not() {
        let (jpeg, _) = test_jpeg(64, 48);
        assert_eq!(image_followed_by_another(&jpeg), None);
        let mut padded = jpeg.clone();
        padded.extend_from_slice(&[0; 300]);
        assert_eq!(image_followed_by_another(&padded), None);
        // The next frame without its start-of-image marker.
        let mut two = jpeg.clone();
        two.extend_from_slice(&[0, 0]);
        two.extend_from_slice(&jpeg[2..]);
        assert_eq!(image_followed_by_another(&two), Some(jpeg.len()));
        assert!(damage_of(&jpeg).is_none());
        assert!(damage_of(&two[jpeg.len()..]).is_some());
        assert!(damage_of(&jpeg[..jpeg.len() / 2]).is_some());
    }

    #[test]
    fn damaged_data_is_an_error() {
        let (mut jpeg, _) = test_jpeg(320, 240);
        let mut d = JpegDecoder::new().unwrap();
        let mut out = Vec::new();
        jpeg.truncate(jpeg.len() / 2);
        assert!(d.decode_gray(&jpeg, 1, None, &mut out).is_err());
        assert!(d.decode_gray(b"not a jpeg", 1, None, &mut out).is_err());
    }

    #[test]
    fn damage_below_a_crop_is_found_by_the_structure_walk() {
        let (jpeg, _) = test_jpeg(320, 240);
        assert_eq!(structure_damage(&jpeg), None);
        let mut d = JpegDecoder::new().unwrap();
        let mut out = Vec::new();
        let top = PixelRect {
            x: 0,
            y: 0,
            width: 64,
            height: 16,
        };
        // Truncated at 3/4: the top rows still decode (the decode stops after them), the
        // structure walk says why the frame is damaged.
        let cut = &jpeg[..jpeg.len() * 3 / 4];
        assert!(d.decode_gray(cut, 1, Some(top), &mut out).is_ok());
        let why = structure_damage(cut).unwrap();
        assert!(why.contains("truncated"), "{why}");
        // Entropy-coded data overwritten in its second half (as tests/video_input.rs does).
        let mut hit = jpeg.clone();
        let n = hit.len();
        for (i, b) in hit[n / 2..n - 10].iter_mut().enumerate() {
            *b = (i as u8).wrapping_mul(37) ^ 0x5a;
        }
        let why = structure_damage(&hit).unwrap();
        assert!(why.contains("invalid marker"), "{why}");
        assert!(structure_damage(b"not a jpeg").is_some());
    }
}
