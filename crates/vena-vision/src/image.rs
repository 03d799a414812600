//! Grey-level images and their bounded PNG loading and encoding.
//!
//! The loader reads the PNG header's dimensions before decoding anything, refuses an image
//! smaller than [`MIN_SIDE`] or larger than [`MAX_SIDE`] on a side, and caps the decoder's
//! memory, so that a hostile file costs bounded memory and time.

use std::io::Read;
use std::path::Path;

use sha2::{Digest, Sha256};

use crate::VisionError;

/// Smallest side of an image, in px: below it there is no room for a 6 mm stretch of vein.
pub const MIN_SIDE: usize = 64;
/// Largest side of an image, in px (the dataset's images are 512).
pub const MAX_SIDE: usize = 2048;
/// Largest PNG file read, in bytes: an uncompressed 16-bit RGBA image of the largest size.
pub const MAX_FILE_BYTES: u64 = (MAX_SIDE * MAX_SIDE * 8 + (1 << 20)) as u64;

/// A grey-level image, row-major, values in [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Gray {
    /// Width, in px.
    pub width: usize,
    /// Height, in px.
    pub height: usize,
    /// The pixels, `width * height`, row after row.
    pub px: Vec<f32>,
}

impl Gray {
    /// A constant image.
    pub fn filled(width: usize, height: usize, value: f32) -> Self {
        Self {
            width,
            height,
            px: vec![value; width * height],
        }
    }

    /// The pixel at column `x`, row `y`.
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.px[y * self.width + x]
    }
}

/// A binary mask, row-major, `true` = vein.
#[derive(Clone, Debug, PartialEq)]
pub struct Mask {
    /// Width, in px.
    pub width: usize,
    /// Height, in px.
    pub height: usize,
    /// The pixels, `width * height`, row after row.
    pub px: Vec<bool>,
}

impl Mask {
    /// An empty mask.
    pub fn empty(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            px: vec![false; width * height],
        }
    }

    /// Pixels set.
    pub fn count(&self) -> usize {
        self.px.iter().filter(|&&p| p).count()
    }

    /// The mask as an 8-bit grey PNG (0 or 255).
    ///
    /// # Errors
    /// Only if encoding fails (it does not on a valid mask).
    pub fn to_png(&self) -> Result<Vec<u8>, VisionError> {
        let bytes: Vec<u8> = self.px.iter().map(|&p| if p { 255 } else { 0 }).collect();
        encode_png(self.width, self.height, png::ColorType::Grayscale, &bytes)
    }
}

/// A decoded image: its grey levels and the SHA-256 of the file's bytes.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The grey levels (the mean of the colour channels).
    pub gray: Gray,
    /// SHA-256 of the PNG file, lower-case hex.
    pub sha256: String,
}

/// Reads a PNG file (bounded: see the module's doc). Only a regular file is read: a FIFO,
/// a device or a folder is refused at once, never waited on (a FIFO with no writer would
/// otherwise block the caller, and a device never ends).
///
/// # Errors
/// [`VisionError::NotAFile`] for a path that is missing or not a regular file;
/// [`VisionError::Io`] if the file cannot be read; the errors of [`decode`].
pub fn load(path: &Path) -> Result<Loaded, VisionError> {
    let bytes = read_regular(path, MAX_FILE_BYTES)?;
    let gray = decode(&bytes)?;
    Ok(Loaded {
        gray,
        sha256: sha256_hex(&bytes),
    })
}

/// The bytes of the regular file at `path`, at most `max` (more is
/// [`VisionError::FileTooLarge`]). Opened without blocking (a FIFO's open waits for a writer
/// otherwise), then refused unless the opened file is a regular one.
fn read_regular(path: &Path, max: u64) -> Result<Vec<u8>, VisionError> {
    use std::os::unix::fs::OpenOptionsExt as _;
    let shown = || path.display().to_string();
    let io = |source| VisionError::Io {
        path: shown(),
        source,
    };
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(rustix::fs::OFlags::NONBLOCK.bits().cast_signed())
        .open(path)
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => VisionError::NotAFile {
                path: shown(),
                what: "no such file",
            },
            _ => io(e),
        })?;
    let kind = file.metadata().map_err(io)?.file_type();
    if !kind.is_file() {
        use std::os::unix::fs::FileTypeExt as _;
        let what = if kind.is_dir() {
            "a directory, not an image file"
        } else if kind.is_fifo() {
            "a FIFO, not an image file"
        } else if kind.is_char_device() || kind.is_block_device() {
            "a device, not an image file"
        } else {
            "not a regular file"
        };
        return Err(VisionError::NotAFile {
            path: shown(),
            what,
        });
    }
    // A regular file's reads do not block: O_NONBLOCK has no effect on them.
    let mut bytes = Vec::new();
    file.take(max + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > max {
        return Err(VisionError::FileTooLarge { max_mb: max >> 20 });
    }
    Ok(bytes)
}

/// SHA-256 of `bytes`, lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The width and height in a PNG's header (its signature and IHDR chunk), without decoding.
///
/// # Errors
/// [`VisionError::NotPng`] if the bytes do not start with a PNG signature and IHDR.
pub fn png_dimensions(bytes: &[u8]) -> Result<(u64, u64), VisionError> {
    const SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];
    if bytes.len() < 24 || bytes[..8] != SIGNATURE {
        return Err(VisionError::NotPng("no PNG signature".into()));
    }
    if &bytes[12..16] != b"IHDR" {
        return Err(VisionError::NotPng("the first chunk is not IHDR".into()));
    }
    let be = |b: &[u8]| u64::from(u32::from_be_bytes([b[0], b[1], b[2], b[3]]));
    Ok((be(&bytes[16..20]), be(&bytes[20..24])))
}

/// Decodes a PNG (any bit depth and colour type) to grey levels, after checking its size.
///
/// # Errors
/// [`VisionError::NotPng`] for bytes that are not a valid PNG, [`VisionError::Size`] for an image
/// outside [`MIN_SIDE`]..=[`MAX_SIDE`].
pub fn decode(bytes: &[u8]) -> Result<Gray, VisionError> {
    let (width, height) = png_dimensions(bytes)?;
    let side = MIN_SIDE as u64..=MAX_SIDE as u64;
    if !side.contains(&width) || !side.contains(&height) {
        return Err(VisionError::Size {
            width,
            height,
            min: MIN_SIDE,
            max: MAX_SIDE,
        });
    }
    let limits = png::Limits {
        bytes: MAX_SIDE * MAX_SIDE * 8,
    };
    let mut decoder = png::Decoder::new_with_limits(bytes, limits);
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let not_png = |e: png::DecodingError| VisionError::NotPng(e.to_string());
    let mut reader = decoder.read_info().map_err(not_png)?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(not_png)?;
    let (w, h) = (info.width as usize, info.height as usize);
    let channels = match info.color_type {
        png::ColorType::Grayscale => 1,
        png::ColorType::GrayscaleAlpha => 2,
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        png::ColorType::Indexed => {
            return Err(VisionError::NotPng("an unexpanded palette".into()));
        }
    };
    // Alpha is ignored: the colour channels are averaged.
    let colours = if channels >= 3 { 3 } else { 1 };
    let data = &buf[..info.buffer_size()];
    let row = info.line_size;
    let mut px = Vec::with_capacity(w * h);
    for y in 0..h {
        let line = &data[y * row..y * row + w * channels];
        for p in line.chunks_exact(channels) {
            let sum: u32 = p[..colours].iter().map(|&v| u32::from(v)).sum();
            px.push(sum as f32 / (255.0 * colours as f32));
        }
    }
    Ok(Gray {
        width: w,
        height: h,
        px,
    })
}

/// Decodes a vein mask (any PNG; a pixel is vein when its grey level is above one half).
///
/// # Errors
/// As [`decode`].
pub fn decode_mask(bytes: &[u8]) -> Result<Mask, VisionError> {
    let g = decode(bytes)?;
    Ok(Mask {
        width: g.width,
        height: g.height,
        px: g.px.iter().map(|&v| v > 0.5).collect(),
    })
}

/// Encodes 8-bit pixels as a PNG.
pub(crate) fn encode_png(
    width: usize,
    height: usize,
    colour: png::ColorType,
    bytes: &[u8],
) -> Result<Vec<u8>, VisionError> {
    let mut out = Vec::new();
    let to_err = |e: png::EncodingError| VisionError::Invalid(format!("PNG encoding: {e}"));
    let mut encoder = png::Encoder::new(&mut out, width as u32, height as u32);
    encoder.set_color(colour);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(to_err)?;
    writer.write_image_data(bytes).map_err(to_err)?;
    writer.finish().map_err(to_err)?;
    Ok(out)
}
