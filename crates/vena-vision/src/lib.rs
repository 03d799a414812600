//! vena-vision: the puncture site from a near-infrared (NIR) image of a forearm's veins.
//!
//! The chain: a bounded PNG loader ([`image`]), the vein probability of each pixel from a
//! small U-Net run by tract ([`unet`], the default) or from the classic per-pixel network
//! over a multi-scale Hessian ([`features`], [`model`]), a threshold into a vein mask
//! ([`segment`]), the centreline and the sites a clinician would choose on it, with the
//! reasons of each rejected candidate ([`morph`], [`site`]), and an overlay to check by eye
//! ([`overlay`]). [`eval`] cross-validates both on a folder of images and masks laid out as
//! the VEINCV-RL dataset (Leli et al., ICARCV 2020).

pub mod error;
pub mod eval;
pub mod features;
pub mod filter;
pub mod image;
pub mod model;
pub mod morph;
pub mod overlay;
pub mod segment;
pub mod site;
pub mod unet;

pub use error::VisionError;
pub use image::{Gray, Loaded, Mask};
pub use model::{TrainConfig, VeinModel};
pub use segment::SegmentParams;
pub use site::{Rejected, Site, SiteRules, Sites};
pub use unet::UnetModel;

/// The scale assumed when none is given, in mm per px: the VEINCV-RL images do not state
/// theirs; a forearm spans most of a 512 px frame, about 0.3 to 0.5 mm per px (the dataset's
/// README), and 0.4 is the middle of it. A real camera's calibration must be given instead.
pub const DEFAULT_MM_PER_PX: f64 = 0.4;

/// An image whose grey levels vary less than this (standard deviation, in [0, 1] grey levels)
/// is blank: it has no vein to find.
pub const BLANK_STD: f32 = 0.01;

/// The segmentation model: the U-Net (`--model unet`) or the classic per-pixel network (the
/// default while it cross-validates better).
#[derive(Clone, Copy, Debug)]
pub enum Segmenter<'a> {
    /// The U-Net ([`unet`]), thresholded at its fitted [`UnetModel::threshold`].
    Unet(&'a UnetModel),
    /// The classic network over the Hessian features ([`model`]), with its fitted
    /// hysteresis.
    Classic(&'a VeinModel),
}

impl Segmenter<'static> {
    /// The default model: the classic network. The U-Net as trained so far (README:
    /// "Puncture site from a vein image") cross-validates worse (a lower Dice, more wrong
    /// sites); it is [`Segmenter::unet`] (`--model unet`) until a better-trained one beats
    /// the classic model.
    pub fn builtin() -> Self {
        static CLASSIC: std::sync::OnceLock<VeinModel> = std::sync::OnceLock::new();
        Self::Classic(CLASSIC.get_or_init(VeinModel::builtin))
    }

    /// The built-in U-Net.
    pub fn unet() -> Self {
        Self::Unet(UnetModel::builtin())
    }
}

/// The U-Net's mask: the pixels of probability at least this, for a model whose own fitted
/// threshold ([`UnetModel::threshold`]) is not in the manifest.
pub const UNET_THRESHOLD: f32 = 0.5;
/// The U-Net's smallest piece of vein kept, in px (fixed before any scoring).
pub const UNET_MIN_COMPONENT_PX: usize = 40;

/// What the analysis of one image finds.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The vein mask.
    pub mask: Mask,
    /// The vein probability of each pixel.
    pub probability: Vec<f32>,
    /// The arm's mask.
    pub arm: Mask,
    /// The candidate sites, best first (empty: no safe site).
    pub sites: Vec<Site>,
    /// The centreline's segments without a site, and why.
    pub rejected: Vec<Rejected>,
}

/// Segments `gray` with `model` and finds the sites by `rules`.
///
/// # Errors
/// [`VisionError::Model`] if the U-Net fails to run (it does not on a valid model).
pub fn analyse(
    gray: &Gray,
    model: Segmenter<'_>,
    rules: &SiteRules,
) -> Result<Analysis, VisionError> {
    let (w, h) = (gray.width, gray.height);
    if is_blank(gray) || is_noise(gray) {
        return Ok(Analysis {
            mask: Mask::empty(w, h),
            probability: vec![0.0; w * h],
            arm: Mask::empty(w, h),
            sites: Vec::new(),
            rejected: Vec::new(),
        });
    }
    let (probability, mask, brightness) = match model {
        Segmenter::Unet(net) => {
            let p = net.probability(gray)?;
            let params = SegmentParams {
                high: net.threshold,
                low: net.threshold,
                min_component_px: UNET_MIN_COMPONENT_PX,
            };
            let mask = segment::segment(&p, w, h, &params);
            (p, mask, filter::box_mean(gray, features::CONTRAST_RADIUS))
        }
        Segmenter::Classic(m) => {
            let f = features::features(gray);
            let p = m.probability(&f);
            let mask = segment::segment(&p, w, h, &m.segmentation);
            (p, mask, f.brightness)
        }
    };
    let arm = segment::arm_mask(&brightness);
    let Sites { sites, rejected } = site::find_sites(&mask, &probability, &arm, rules);
    Ok(Analysis {
        mask,
        probability,
        arm,
        sites,
        rejected,
    })
}

/// An image whose neighbouring pixels differ, in RMS, by more than this fraction of what
/// two independent pixels would (`sqrt(2)` times its standard deviation) is noise: no
/// structure at the scale of a vein (a real NIR image's is about 0.1).
pub const NOISE_RATIO: f64 = 0.5;

/// Whether an image is noise (see [`NOISE_RATIO`]).
pub fn is_noise(gray: &Gray) -> bool {
    let n = gray.px.len() as f64;
    let mean = gray.px.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let var = gray
        .px
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n;
    let (mut sum, mut count) = (0.0f64, 0.0f64);
    for row in gray.px.chunks_exact(gray.width) {
        for p in row.windows(2) {
            sum += (f64::from(p[1]) - f64::from(p[0])).powi(2);
            count += 1.0;
        }
    }
    var > 0.0 && count > 0.0 && (sum / count / (2.0 * var)).sqrt() > NOISE_RATIO
}

/// Whether an image is blank (its grey levels' standard deviation below [`BLANK_STD`]).
pub fn is_blank(gray: &Gray) -> bool {
    let n = gray.px.len() as f64;
    let mean = gray.px.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let var = gray
        .px
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n;
    var.sqrt() < f64::from(BLANK_STD)
}
