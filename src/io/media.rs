//! Media input: command-line paths to images and videos; still images read and written
//! (PNG by the `png`/`image` crates, JPEG by libjpeg-turbo, the rest by `image`). Videos
//! are read by [`crate::io::video`]. OpenCV's imgcodecs is not used: loading it and the
//! ~80 libraries it links (GDAL...) cost every command 0.12 s at start-up.

use anyhow::{anyhow, bail, Context, Result};
use opencv::core::Mat;
use opencv::prelude::*;
use std::path::{Path, PathBuf};

/// File extensions read as still images.
pub const IMAGE_EXTENSIONS: [&str; 10] = [
    "png", "jpg", "jpeg", "bmp", "tif", "tiff", "webp", "pgm", "ppm", "pnm",
];
/// File extensions read as videos.
pub const VIDEO_EXTENSIONS: [&str; 10] = [
    "mp4", "avi", "mov", "mkv", "webm", "m4v", "mpg", "mpeg", "wmv", "mjpeg",
];

/// One input of the calibration: an image file or a video file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Input {
    /// A still image.
    Image(PathBuf),
    /// A video whose frames are views.
    Video(PathBuf),
}

/// Expands the command-line inputs: files are classified by extension, folders are
/// replaced by the images and videos they contain (sorted by name).
pub fn collect_inputs(paths: &[PathBuf]) -> Result<Vec<Input>> {
    let mut out = Vec::new();
    for p in paths {
        if !p.exists() {
            bail!("{}: no such file or folder", p.display());
        }
        if p.is_dir() {
            let entries = folder_media(p)?;
            if entries.is_empty() {
                bail!("{}: folder holds no images or videos", p.display());
            }
            out.extend(entries.into_iter().filter_map(|e| classify(&e)));
        } else {
            out.push(classify(p).unwrap_or_else(|| Input::Image(p.clone())));
        }
    }
    Ok(out)
}

/// The images and videos a folder holds (by extension, not its subfolders), sorted by
/// name: what [`collect_inputs`] reads of a folder.
pub fn folder_media(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list folder", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|e| e.is_file() && classify(e).is_some())
        .collect();
    entries.sort();
    Ok(entries)
}

/// An input given again: (the repeat, the file it repeats).
pub type Repeat = (PathBuf, PathBuf);

/// The files of `paths` with each file once: the same file (after resolving links) or a
/// byte-identical copy under another name counts once, in the order first given. The
/// repeats are returned with the file they repeat, for a warning: an input used twice
/// would count twice (a floor frame's covariance halved, a video's frames doubled).
pub fn distinct_files(paths: &[PathBuf]) -> Result<(Vec<PathBuf>, Vec<Repeat>)> {
    let mut out = Vec::new();
    let mut repeats = Vec::new();
    for (p, first) in paths.iter().zip(earlier_copies(paths)?) {
        match first {
            Some(j) => repeats.push((p.clone(), paths[j].clone())),
            None => out.push(p.clone()),
        }
    }
    Ok((out, repeats))
}

/// For each of `paths`, the index of the first earlier path that is the same file or a
/// byte-identical copy (as [`distinct_files`] decides), or None for a first copy.
///
/// Only files whose length another one shares are read (their ends hashed, then compared
/// whole with a candidate): a length no other file has cannot be a copy, so a set of
/// views of different lengths (compressed images) costs one `stat` each.
pub fn earlier_copies(paths: &[PathBuf]) -> Result<Vec<Option<usize>>> {
    let lens = paths
        .iter()
        .map(|p| {
            std::fs::metadata(p)
                .map(|m| m.len())
                .with_context(|| format!("{}: cannot read", p.display()))
        })
        .collect::<Result<Vec<u64>>>()?;
    let mut per_len: std::collections::HashMap<u64, usize> = std::collections::HashMap::new();
    for l in &lens {
        *per_len.entry(*l).or_default() += 1;
    }
    let mut seen: Vec<(String, usize)> = Vec::new();
    let mut out = Vec::with_capacity(paths.len());
    for (i, p) in paths.iter().enumerate() {
        if per_len[&lens[i]] < 2 {
            out.push(None);
            continue;
        }
        let key = content_key(p)?;
        let mut first = None;
        for (k, j) in &seen {
            // The key (length and ends) only proposes a copy: the whole files decide.
            if *k == key && same_contents(&paths[*j], p)? {
                first = Some(*j);
                break;
            }
        }
        if first.is_none() {
            seen.push((key, i));
        }
        out.push(first);
    }
    Ok(out)
}

/// Whether two files hold the same bytes (the same file does), read side by side.
fn same_contents(a: &Path, b: &Path) -> Result<bool> {
    if crate::io::outputs::same_file(a, b) {
        return Ok(true);
    }
    let open =
        |p: &Path| std::fs::File::open(p).with_context(|| format!("{}: cannot read", p.display()));
    let (mut fa, mut fb) = (open(a)?, open(b)?);
    let (mut ba, mut bb) = (vec![0u8; 1 << 16], vec![0u8; 1 << 16]);
    loop {
        let n =
            read_full(&mut fa, &mut ba).with_context(|| format!("{}: cannot read", a.display()))?;
        let m =
            read_full(&mut fb, &mut bb).with_context(|| format!("{}: cannot read", b.display()))?;
        if n != m || ba[..n] != bb[..m] {
            return Ok(false);
        }
        if n == 0 {
            return Ok(true);
        }
    }
}

/// Reads until `buf` is full or the file ends; the bytes read.
fn read_full(f: &mut std::fs::File, buf: &mut [u8]) -> std::io::Result<usize> {
    use std::io::Read;
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

/// A file's length and the SHA-256 of its first and last MiB (the whole file when
/// shorter): equal for the same file and for byte-identical copies.
fn content_key(p: &Path) -> Result<String> {
    use sha2::{Digest, Sha256};
    use std::io::{Read, Seek, SeekFrom};
    const END: u64 = 1 << 20;
    let ctx = || format!("{}: cannot read", p.display());
    let mut f = std::fs::File::open(p).with_context(ctx)?;
    let len = f.metadata().with_context(ctx)?.len();
    let mut h = Sha256::new();
    let mut buf = Vec::with_capacity(END as usize);
    (&mut f).take(END).read_to_end(&mut buf).with_context(ctx)?;
    h.update(&buf);
    if len > END {
        f.seek(SeekFrom::Start((len - END).max(END)))
            .with_context(ctx)?;
        buf.clear();
        f.take(END).read_to_end(&mut buf).with_context(ctx)?;
        h.update(&buf);
    }
    Ok(format!("{len}:{:x}", h.finalize()))
}

fn classify(p: &Path) -> Option<Input> {
    let ext = p.extension()?.to_string_lossy().to_lowercase();
    if IMAGE_EXTENSIONS.contains(&ext.as_str()) {
        Some(Input::Image(p.to_path_buf()))
    } else if VIDEO_EXTENSIONS.contains(&ext.as_str()) {
        Some(Input::Video(p.to_path_buf()))
    } else {
        None
    }
}

/// Reads an image as 8-bit grey, with an error naming the file. JPEG is decoded with
/// libjpeg-turbo ([`crate::io::jpeg`], the luma only), the rest with the `image` crate
/// (several times faster than OpenCV 4.6's libpng path on large PNGs).
pub fn read_gray(path: &Path) -> Result<Mat> {
    if !path.is_file() {
        bail!("{}: no such file", path.display());
    }
    if matches!(extension(path).as_str(), "jpg" | "jpeg") {
        // libjpeg-turbo straight to the luma plane (no colour decoding at all), into the
        // matrix's own buffer.
        return crate::io::jpeg::read_gray_mat(path);
    }
    let g = decode(path)?.into_luma8();
    mat_from_bytes(g.as_raw(), g.height(), 1)
}

/// Reads an image as stored, 8 bits a channel: grey images one channel, colour ones
/// three in OpenCV's BGR order (alpha dropped). For whole-image work (undistort).
pub fn read_image(path: &Path) -> Result<Mat> {
    if !path.is_file() {
        bail!("{}: no such file", path.display());
    }
    let img = decode(path)?;
    if !img.color().has_color() {
        let g = img.into_luma8();
        return mat_from_bytes(g.as_raw(), g.height(), 1);
    }
    let mut bgr = img.into_rgb8();
    for p in bgr.pixels_mut() {
        p.0.swap(0, 2);
    }
    mat_from_bytes(bgr.as_raw(), bgr.height(), 3)
}

/// Writes an 8-bit grey or BGR matrix to `path` into the output set: PNG (fast
/// compression) or JPEG at `jpeg_quality` (1-100; grey or 4:2:0), by the extension.
pub fn write_image(
    set: &crate::io::OutputSet,
    path: &Path,
    m: &impl MatTraitConst,
    jpeg_quality: i32,
) -> Result<()> {
    write_image_noted(set, path, m, jpeg_quality, None)
}

/// Like [`write_image`], with `note` stored in the file (a PNG `Comment` text chunk, a
/// JPEG comment segment), read back by [`image_note`].
pub fn write_image_noted(
    set: &crate::io::OutputSet,
    path: &Path,
    m: &impl MatTraitConst,
    jpeg_quality: i32,
    note: Option<&str>,
) -> Result<()> {
    let named = |e: anyhow::Error| anyhow!("{}: cannot write the image: {e}", path.display());
    let channels = m.channels();
    if m.depth() != opencv::core::CV_8U || !(channels == 1 || channels == 3) || m.empty() {
        bail!(
            "{}: cannot write the image: not an 8-bit grey or BGR image",
            path.display()
        );
    }
    let owned: Mat;
    let bytes = if m.is_continuous() {
        m.data_bytes()?
    } else {
        owned = m.try_clone()?;
        owned.data_bytes()?
    };
    let (w, h) = (m.cols() as usize, m.rows() as usize);
    match extension(path).as_str() {
        "jpg" | "jpeg" => {
            let jpeg = encode_jpeg(bytes, (w, h), channels, jpeg_quality).map_err(named)?;
            set.write(path, &with_jpeg_comment(jpeg, note))
        }
        "png" => set.write_with(path, |out| {
            let mut enc = png::Encoder::new(out, w as u32, h as u32);
            enc.set_color(if channels == 1 {
                png::ColorType::Grayscale
            } else {
                png::ColorType::Rgb
            });
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Fast);
            if let Some(n) = note {
                enc.add_text_chunk(PNG_NOTE_KEY.to_string(), n.to_string())?;
            }
            let mut writer = enc.write_header()?;
            if channels == 1 {
                writer.write_image_data(bytes)?;
            } else {
                let rgb: Vec<u8> = bytes
                    .chunks_exact(3)
                    .flat_map(|p| [p[2], p[1], p[0]])
                    .collect();
                writer.write_image_data(&rgb)?;
            }
            writer.finish()?;
            Ok(())
        }),
        other => bail!(
            "{}: cannot write images as `.{other}` (PNG or JPEG)",
            path.display()
        ),
    }
}

/// The PNG text chunk that holds a note.
const PNG_NOTE_KEY: &str = "Comment";

/// The JPEG with a comment segment holding `note` right after its start marker.
fn with_jpeg_comment(jpeg: Vec<u8>, note: Option<&str>) -> Vec<u8> {
    let Some(n) = note.filter(|n| n.len() < 60_000 && jpeg.starts_with(&[0xFF, 0xD8])) else {
        return jpeg;
    };
    let len = (n.len() + 2) as u16;
    let mut out = Vec::with_capacity(jpeg.len() + n.len() + 4);
    out.extend_from_slice(&jpeg[..2]);
    out.extend_from_slice(&[0xFF, 0xFE]);
    out.extend_from_slice(&len.to_be_bytes());
    out.extend_from_slice(n.as_bytes());
    out.extend_from_slice(&jpeg[2..]);
    out
}

/// The note [`write_image_noted`] stored in a PNG or JPEG image (its first text chunk
/// `Comment`, or its first comment segment); None when there is none or the file cannot
/// be read as either.
pub fn image_note(path: &Path) -> Option<String> {
    use std::io::Read;
    let mut head = Vec::new();
    std::fs::File::open(path)
        .ok()?
        .take(1 << 20)
        .read_to_end(&mut head)
        .ok()?;
    if head.starts_with(&[0xFF, 0xD8]) {
        return jpeg_comment(&head);
    }
    let reader = png::Decoder::new(std::io::Cursor::new(head))
        .read_info()
        .ok()?;
    let info = reader.info();
    info.uncompressed_latin1_text
        .iter()
        .find(|t| t.keyword == PNG_NOTE_KEY)
        .map(|t| t.text.clone())
}

/// The first comment segment of a JPEG's header (before its scan data).
fn jpeg_comment(b: &[u8]) -> Option<String> {
    let mut i = 2;
    while i + 4 <= b.len() && b[i] == 0xFF {
        let marker = b[i + 1];
        if marker == 0xDA || marker == 0xD9 {
            return None;
        }
        let len = u16::from_be_bytes([b[i + 2], b[i + 3]]) as usize;
        if marker == 0xFE {
            let text = b.get(i + 4..i + 2 + len)?;
            return Some(String::from_utf8_lossy(text).into_owned());
        }
        i += 2 + len;
    }
    None
}

/// JPEG of 8-bit grey (one channel) or BGR (three) pixels by libjpeg-turbo.
fn encode_jpeg(
    pixels: &[u8],
    (w, h): (usize, usize),
    channels: i32,
    quality: i32,
) -> Result<Vec<u8>> {
    if !(1..=100).contains(&quality) {
        bail!("JPEG quality must be 1-100, got {quality}");
    }
    let (format, subsamp) = if channels == 1 {
        (turbojpeg::PixelFormat::GRAY, turbojpeg::Subsamp::Gray)
    } else {
        (turbojpeg::PixelFormat::BGR, turbojpeg::Subsamp::Sub2x2)
    };
    let image = turbojpeg::Image {
        pixels,
        width: w,
        pitch: w * channels as usize,
        height: h,
        format,
    };
    let mut c = turbojpeg::Compressor::new()?;
    c.set_quality(quality)?;
    c.set_subsamp(subsamp)?;
    Ok(c.compress_to_vec(image)?)
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default()
}

/// Decodes any image format the `image` crate reads, naming the file on failure.
fn decode(path: &Path) -> Result<image::DynamicImage> {
    let img = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| anyhow!("{}: cannot read as an image: {e}", path.display()))?
        .decode()
        .map_err(|e| anyhow!("{}: cannot read as an image: {e}", path.display()))?;
    if img.width() == 0 || img.height() == 0 {
        bail!("{}: empty image", path.display());
    }
    Ok(img)
}

/// A new matrix of `rows` rows of `channels`-channel 8-bit pixels copied from `bytes`.
fn mat_from_bytes(bytes: &[u8], rows: u32, channels: i32) -> Result<Mat> {
    Ok(Mat::from_slice(bytes)?
        .reshape(channels, rows as i32)?
        .try_clone()?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_a_link_to_it_and_a_copy_count_once() {
        let d = tempfile::tempdir().unwrap();
        let (a, b) = (d.path().join("a.png"), d.path().join("b.png"));
        std::fs::write(&a, b"image a").unwrap();
        std::fs::write(&b, b"image b").unwrap();
        let copy = d.path().join("a copy.png");
        std::fs::copy(&a, &copy).unwrap();
        let link = d.path().join("link.png");
        #[cfg(unix)]
        std::os::unix::fs::symlink(&a, &link).unwrap();
        #[cfg(not(unix))]
        std::fs::copy(&a, &link).unwrap();
        let (once, repeats) =
            distinct_files(&[a.clone(), b.clone(), copy.clone(), link.clone(), a.clone()]).unwrap();
        assert_eq!(once, vec![a.clone(), b]);
        assert_eq!(
            repeats,
            vec![(copy, a.clone()), (link, a.clone()), (a.clone(), a)]
        );
    }

    #[test]
    fn files_alike_at_their_ends_but_not_inside_are_two_files() {
        // 5 MB each (beyond the first and last MiB the key hashes), one byte apart in
        // the middle: an uncompressed image of the same size with other middle rows.
        let d = tempfile::tempdir().unwrap();
        let bytes: Vec<u8> = (0..5_000_000u32).map(|i| (i % 241) as u8).collect();
        let (a, b) = (d.path().join("a.ppm"), d.path().join("b.ppm"));
        std::fs::write(&a, &bytes).unwrap();
        let mut other = bytes.clone();
        other[2_500_000] ^= 1;
        std::fs::write(&b, &other).unwrap();
        let (once, repeats) = distinct_files(&[a.clone(), b.clone()]).unwrap();
        assert_eq!(once, vec![a.clone(), b]);
        assert!(repeats.is_empty());
        let c = d.path().join("c.ppm");
        std::fs::write(&c, &bytes).unwrap();
        assert_eq!(
            distinct_files(&[a.clone(), c.clone()]).unwrap().1,
            vec![(c, a)]
        );
    }
    use opencv::core::{Scalar, Vec3b, CV_8UC1, CV_8UC3};

    /// A 64 x 48 BGR image: pure blue left half, a grey ramp right half.
    fn bgr() -> Mat {
        let mut m = Mat::new_rows_cols_with_default(48, 64, CV_8UC3, Scalar::all(0.0)).unwrap();
        for y in 0..48 {
            for x in 0..64 {
                let v = (4 * x) as u8;
                *m.at_2d_mut::<Vec3b>(y, x).unwrap() = if x < 32 {
                    Vec3b::from([255, 0, 0])
                } else {
                    Vec3b::from([v, v, v])
                };
            }
        }
        m
    }

    #[test]
    fn png_round_trips_exactly_in_grey_and_in_bgr_order() {
        let d = tempfile::tempdir().unwrap();
        let set = crate::io::OutputSet::at_once();
        let colour = bgr();
        write_image(&set, &d.path().join("c.png"), &colour, 95).unwrap();
        let back = read_image(&d.path().join("c.png")).unwrap();
        assert_eq!(back.typ(), CV_8UC3);
        assert_eq!(back.data_bytes().unwrap(), colour.data_bytes().unwrap());
        let mut grey = Mat::new_rows_cols_with_default(48, 64, CV_8UC1, Scalar::all(0.0)).unwrap();
        for (i, p) in grey.data_bytes_mut().unwrap().iter_mut().enumerate() {
            *p = (i % 251) as u8;
        }
        write_image(&set, &d.path().join("g.png"), &grey, 95).unwrap();
        let back = read_image(&d.path().join("g.png")).unwrap();
        assert_eq!(back.typ(), CV_8UC1, "a grey PNG is read as one channel");
        assert_eq!(back.data_bytes().unwrap(), grey.data_bytes().unwrap());
        assert_eq!(
            read_gray(&d.path().join("g.png"))
                .unwrap()
                .data_bytes()
                .unwrap(),
            grey.data_bytes().unwrap()
        );
    }

    #[test]
    fn jpeg_keeps_colours_and_a_part_of_a_matrix_is_written_as_itself() {
        let d = tempfile::tempdir().unwrap();
        let set = crate::io::OutputSet::at_once();
        let colour = bgr();
        write_image(&set, &d.path().join("c.jpg"), &colour, 95).unwrap();
        let back = read_image(&d.path().join("c.jpg")).unwrap();
        let p = *back.at_2d::<Vec3b>(24, 8).unwrap();
        assert!(
            p[0] > 240 && p[1] < 15 && p[2] < 15,
            "blue stays blue: {p:?}"
        );
        // A region of a larger matrix (not continuous) is written as the region.
        let part = Mat::roi(&colour, opencv::core::Rect::new(32, 0, 32, 48)).unwrap();
        write_image(&set, &d.path().join("p.png"), &part, 95).unwrap();
        let back = read_image(&d.path().join("p.png")).unwrap();
        assert_eq!((back.cols(), back.rows()), (32, 48));
        assert_eq!(
            *back.at_2d::<Vec3b>(0, 31).unwrap(),
            Vec3b::from([252, 252, 252])
        );
    }

    #[test]
    fn a_note_is_kept_in_png_and_jpeg_and_read_back() {
        let d = tempfile::tempdir().unwrap();
        let set = crate::io::OutputSet::at_once();
        for name in ["n.png", "n.jpg"] {
            let p = d.path().join(name);
            write_image_noted(&set, &p, &bgr(), 95, Some("omnitrack test note")).unwrap();
            assert_eq!(
                image_note(&p).as_deref(),
                Some("omnitrack test note"),
                "{name}"
            );
            let back = read_image(&p).unwrap();
            assert_eq!((back.cols(), back.rows()), (64, 48), "{name}");
            write_image(&set, &p, &bgr(), 95).unwrap();
            assert_eq!(image_note(&p), None, "{name}");
        }
        std::fs::write(d.path().join("t.png"), b"text").unwrap();
        assert_eq!(image_note(&d.path().join("t.png")), None);
    }

    #[test]
    fn unwritable_formats_and_bad_files_are_one_line_naming_the_file() {
        let d = tempfile::tempdir().unwrap();
        let set = crate::io::OutputSet::at_once();
        let e = write_image(&set, &d.path().join("x.gif"), &bgr(), 95).unwrap_err();
        assert!(format!("{e}").contains("x.gif") && format!("{e}").contains("PNG or JPEG"));
        assert!(!d.path().join("x.gif").exists());
        let e = write_image(&set, &d.path().join("x.jpg"), &bgr(), 0).unwrap_err();
        assert!(format!("{e:#}").contains("quality"), "{e:#}");
        std::fs::write(d.path().join("bad.png"), b"not a png").unwrap();
        let e = read_image(&d.path().join("bad.png")).unwrap_err();
        assert!(format!("{e}").contains("bad.png"), "{e}");
    }
}
