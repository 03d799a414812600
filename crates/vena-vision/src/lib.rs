//! vena-vision: the puncture site from a near-infrared (NIR) image of a forearm's veins.
//!
//! The chain: a bounded PNG loader ([`image`]), per-pixel features (local contrast
//! normalisation and a multi-scale Hessian, [`features`]), a small learned model of the vein
//! probability ([`model`]), hysteresis into a vein mask ([`segment`]), the centreline and its
//! straight, unbranched stretches ([`morph`], [`site`]), and an overlay to check by eye
//! ([`overlay`]). [`eval`] cross-validates it on a folder of images and masks laid out as the
//! VEINCV-RL dataset (Leli et al., ICARCV 2020).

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

pub use error::VisionError;
pub use image::{Gray, Loaded, Mask};
pub use model::{TrainConfig, VeinModel};
pub use segment::SegmentParams;
pub use site::{Site, SiteRules};

/// The scale assumed when none is given, in mm per px: the VEINCV-RL images do not state
/// theirs; a forearm spans most of a 512 px frame, about 0.3 to 0.5 mm per px (the dataset's
/// README), and 0.4 is the middle of it. A real camera's calibration must be given instead.
pub const DEFAULT_MM_PER_PX: f64 = 0.4;

/// An image whose grey levels vary less than this (standard deviation, in [0, 1] grey levels)
/// is blank: it has no vein to find.
pub const BLANK_STD: f32 = 0.01;

/// What the analysis of one image finds.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The vein mask.
    pub mask: Mask,
    /// The vein probability of each pixel.
    pub probability: Vec<f32>,
    /// The arm's mask.
    pub arm: Mask,
    /// The candidate sites, best first (empty: no vein found).
    pub sites: Vec<Site>,
}

/// Segments `gray` with `model` and finds the sites by `rules`.
pub fn analyse(gray: &Gray, model: &VeinModel, rules: &SiteRules) -> Analysis {
    let (w, h) = (gray.width, gray.height);
    if is_blank(gray) {
        return Analysis {
            mask: Mask::empty(w, h),
            probability: vec![0.0; w * h],
            arm: Mask::empty(w, h),
            sites: Vec::new(),
        };
    }
    let f = features::features(gray);
    let probability = model.probability(&f);
    let mask = segment::segment(&probability, w, h, &model.segmentation);
    let arm = segment::arm_mask(&f.brightness);
    let sites = site::find_sites(&mask, &probability, &arm, rules);
    Analysis {
        mask,
        probability,
        arm,
        sites,
    }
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
