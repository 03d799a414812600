//! The bounded loader: clear errors for what is not an image or is too small or too large,
//! never a panic.

use proptest::prelude::*;
use vena_vision::VisionError;
use vena_vision::image::{MAX_SIDE, decode, decode_mask, png_dimensions};

use crate::png_bytes;

#[test]
fn decodes_grey_rgb_rgba_and_16_bit() {
    let (w, h) = (64u32, 80u32);
    let n = (w * h) as usize;
    let grey: Vec<u8> = (0..n).map(|i| (i % 256) as u8).collect();
    let g = decode(&png_bytes(
        w,
        h,
        png::ColorType::Grayscale,
        png::BitDepth::Eight,
        &grey,
    ))
    .unwrap();
    assert_eq!((g.width, g.height), (64, 80));
    assert!((g.at(3, 0) - 3.0 / 255.0).abs() < 1e-6);
    // RGB (10, 20, 30) is grey 20; alpha is ignored.
    let rgb: Vec<u8> = (0..n).flat_map(|_| [10, 20, 30]).collect();
    let g = decode(&png_bytes(
        w,
        h,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        &rgb,
    ))
    .unwrap();
    assert!((g.at(5, 5) - 20.0 / 255.0).abs() < 1e-6);
    let rgba: Vec<u8> = (0..n).flat_map(|_| [10, 20, 30, 0]).collect();
    let g = decode(&png_bytes(
        w,
        h,
        png::ColorType::Rgba,
        png::BitDepth::Eight,
        &rgba,
    ))
    .unwrap();
    assert!((g.at(5, 5) - 20.0 / 255.0).abs() < 1e-6);
    let wide: Vec<u8> = (0..n).flat_map(|_| [0xff, 0xff]).collect();
    let g = decode(&png_bytes(
        w,
        h,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &wide,
    ))
    .unwrap();
    assert!((g.at(1, 1) - 1.0).abs() < 1e-6);
}

#[test]
fn refuses_tiny_and_huge_images_from_the_header() {
    let tiny = png_bytes(
        32,
        32,
        png::ColorType::Grayscale,
        png::BitDepth::Eight,
        &[0; 1024],
    );
    let e = decode(&tiny).unwrap_err();
    assert!(matches!(e, VisionError::Size { width: 32, .. }), "{e}");
    assert!(e.to_string().contains("64 to 2048"), "{e}");
    // A header that claims 100000 x 100000 px: refused before anything is decoded or allocated.
    let mut huge = tiny[..33].to_vec();
    huge[16..20].copy_from_slice(&100_000u32.to_be_bytes());
    huge[20..24].copy_from_slice(&100_000u32.to_be_bytes());
    assert_eq!(png_dimensions(&huge).unwrap(), (100_000, 100_000));
    assert!(matches!(
        decode(&huge).unwrap_err(),
        VisionError::Size { .. }
    ));
    let over = MAX_SIDE as u32 + 1;
    huge[16..20].copy_from_slice(&over.to_be_bytes());
    huge[20..24].copy_from_slice(&64u32.to_be_bytes());
    assert!(matches!(
        decode(&huge).unwrap_err(),
        VisionError::Size { .. }
    ));
}

#[test]
fn refuses_what_is_not_a_png() {
    for bytes in [&b""[..], b"GIF89a", b"\x89PNG\r\n\x1a\n", &[0u8; 100]] {
        let e = decode(bytes).unwrap_err();
        assert!(matches!(e, VisionError::NotPng(_)), "{e}");
        assert!(e.is_bad_input());
    }
    // A valid header whose image data is cut short.
    let px = vec![7u8; 100 * 100];
    let full = png_bytes(
        100,
        100,
        png::ColorType::Grayscale,
        png::BitDepth::Eight,
        &px,
    );
    let e = decode(&full[..full.len() / 2]).unwrap_err();
    assert!(matches!(e, VisionError::NotPng(_)), "{e}");
}

#[test]
fn a_mask_round_trips_through_its_png() {
    let mut m = vena_vision::Mask::empty(70, 65);
    m.px[5 * 70 + 9] = true;
    m.px[64 * 70 + 69] = true;
    let back = decode_mask(&m.to_png().unwrap()).unwrap();
    assert_eq!(back, m);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Random bytes are refused with an error, never a panic.
    #[test]
    fn random_bytes_are_refused(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        prop_assert!(decode(&bytes).is_err());
    }

    /// A real PNG with some bytes changed decodes or is refused, never panics, and whatever
    /// decodes has the size its header says, within the bounds.
    #[test]
    fn damaged_pngs_never_panic(edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..16)) {
        let px: Vec<u8> = (0..96 * 72 * 3).map(|i| (i * 7 % 251) as u8).collect();
        let mut bytes = png_bytes(96, 72, png::ColorType::Rgb, png::BitDepth::Eight, &px);
        for (at, v) in edits {
            let n = bytes.len();
            bytes[at % n] = v;
        }
        if let Ok(g) = decode(&bytes) {
            prop_assert_eq!(g.px.len(), g.width * g.height);
            prop_assert!((64..=MAX_SIDE).contains(&g.width) && (64..=MAX_SIDE).contains(&g.height));
        }
    }
}

#[test]
fn the_hash_is_sha_256() {
    // FIPS 180-2's example.
    assert_eq!(
        vena_vision::image::sha256_hex(b"abc"),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
}
