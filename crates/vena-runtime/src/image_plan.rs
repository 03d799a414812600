//! The insertion planned from a near-infrared vein image (vena-vision), as every front-end
//! plans it (`vena run --target-image`, `vena serve`'s `target_image`): the image analysed,
//! its best site that the robot reaches, and what the trial's record keeps of it.

use std::path::Path;

use vena_control::{Plan, RobotLimits, Target};
use vena_vision::{Analysis, DEFAULT_MM_PER_PX, Gray, Segmenter, Site, SiteRules, VisionError};

/// The range of the image's scale, in mm per px: a forearm camera's, from 0.05 (a 2048 px
/// image 10 cm across) to 2 (a 64 px image 13 cm across).
pub const MM_PER_PX: (f64, f64) = (0.05, 2.0);

/// Why no insertion was planned from an image.
#[derive(Debug, thiserror::Error)]
pub enum ImagePlanError {
    /// The scale is out of [`MM_PER_PX`].
    #[error("{name} {value} is out of range: must be {}..{} mm per px", MM_PER_PX.0, MM_PER_PX.1)]
    Scale {
        /// The option's name as the front-end spells it (`--mm-per-px`, `mm_per_px`).
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// The image could not be read, or is not a PNG of the allowed size.
    #[error("{path}: {reason}")]
    Image {
        /// The image's path.
        path: String,
        /// Why.
        reason: VisionError,
    },
    /// The image has no safe site (a runtime failure: never a poor one).
    #[error(
        "no safe site in {path}: no straight stretch of vein of the needle's travel each way, \
         wide enough for its gauge, clear of junctions, the arm's edge and the image's border, \
         with confidence (each rejected candidate's reason: `vena target --json`)"
    )]
    NoVein {
        /// The image's path.
        path: String,
    },
    /// The image at the record's path is no longer the one the trial was planned from.
    #[error("{path} has changed since the trial was planned from it (its SHA-256 was {sha256})")]
    Changed {
        /// The image's path.
        path: String,
        /// The hash the record keeps.
        sha256: String,
    },
    /// Sites, but none that the robot reaches with a yaw in its range.
    #[error(
        "{path}: none of its {sites} sites fits the robot (the image's centre is over the \
         workspace's centre): {why}"
    )]
    NoSiteFits {
        /// The image's path.
        path: String,
        /// How many sites it has.
        sites: usize,
        /// Each site's reason, `; `-separated.
        why: String,
    },
}

impl ImagePlanError {
    /// Whether the error is the input's fault (the scale, the image, no site that fits)
    /// rather than the system's (a file that cannot be read) or the subject's (no vein).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Self::Scale { .. } | Self::NoSiteFits { .. } | Self::Changed { .. } => true,
            Self::Image { reason, .. } => reason.is_bad_input(),
            Self::NoVein { .. } => false,
        }
    }
}

/// The scale given as `name`, checked, or the default ([`DEFAULT_MM_PER_PX`]).
///
/// # Errors
/// [`ImagePlanError::Scale`] when it is out of [`MM_PER_PX`] or not finite.
pub fn mm_per_px(name: &'static str, given: Option<f64>) -> Result<f64, ImagePlanError> {
    let value = given.unwrap_or(DEFAULT_MM_PER_PX);
    if value.is_finite() && (MM_PER_PX.0..=MM_PER_PX.1).contains(&value) {
        Ok(value)
    } else {
        Err(ImagePlanError::Scale { name, value })
    }
}

/// An image analysed: what `vena target` prints and a plan is made from.
#[derive(Debug)]
pub struct Targeted {
    /// SHA-256 of the image file.
    pub sha256: String,
    /// The analysis.
    pub analysis: Analysis,
    /// The image, grey.
    pub gray: Gray,
    /// The rules the sites were found by.
    pub rules: SiteRules,
}

/// Loads and analyses an image at `mm_per_px` with `model`.
///
/// # Errors
/// [`ImagePlanError::Image`] when it cannot be read or is not a PNG of the allowed size.
pub fn target_image(
    image: &Path,
    mm_per_px: f64,
    model: Segmenter<'_>,
) -> Result<Targeted, ImagePlanError> {
    let loaded = vena_vision::image::load(image).map_err(|reason| ImagePlanError::Image {
        path: image.display().to_string(),
        reason,
    })?;
    let rules = SiteRules {
        mm_per_px,
        ..SiteRules::default()
    };
    let analysis = vena_vision::analyse(&loaded.gray, model, &rules).map_err(|reason| {
        ImagePlanError::Image {
            path: image.display().to_string(),
            reason,
        }
    })?;
    Ok(Targeted {
        sha256: loaded.sha256,
        analysis,
        gray: loaded.gray,
        rules,
    })
}

/// The error of an image with no site.
pub fn no_vein(image: &Path) -> ImagePlanError {
    ImagePlanError::NoVein {
        path: image.display().to_string(),
    }
}

/// A plan made from a vein image: the first site, best first, that the robot can reach with a
/// yaw in its range, and what the trial record keeps of it.
#[derive(Debug)]
pub struct ImagePlan {
    /// The plan.
    pub plan: Plan,
    /// The image's path and hash, the scale, the chosen site (its rank, 1 the best) and the
    /// stages' pose, for the trial's configuration (`target_image`).
    pub record: vena_store::ImageSite,
}

/// The camera's frame on the robot's: the image's centre over the workspace's centre, image
/// columns (+x) along the robot's +x, rows (+y, downwards in the image) along its +y. Returns
/// the site in the robot's frame, in m, and the vein's direction there in (-90, 90] deg: a
/// vein has no sense, so the needle may run either way along it, and the way nearer the
/// robot's +x is the one within its yaw range.
pub fn to_robot(site: &Site, image_mm: (f64, f64), workspace: [f64; 3]) -> ([f64; 2], f64) {
    let x = (site.x_mm - 0.5 * image_mm.0) * 1e-3 + 0.5 * workspace[0];
    let y = (site.y_mm - 0.5 * image_mm.1) * 1e-3 + 0.5 * workspace[1];
    let direction = if site.direction_deg > 90.0 {
        site.direction_deg - 180.0
    } else {
        site.direction_deg
    };
    ([x, y], direction)
}

/// Plans an insertion from a vein image (the default model): each site in turn (best first)
/// until one is in the workspace and the yaw range of `limits` (a rig's); the vein's depth and
/// radius, the pitch
/// and the yaw to the vein are the profile's (`template`, as `vena_rig::plan_for` makes it).
///
/// # Errors
/// [`ImagePlanError::NoVein`] when the image has no site; [`ImagePlanError::NoSiteFits`]
/// naming each site's reason when none fits; the errors of [`target_image`].
pub fn plan_from_image(
    image: &Path,
    mm_per_px: f64,
    limits: &RobotLimits,
    template: &Target,
    approach: f64,
) -> Result<ImagePlan, ImagePlanError> {
    let t = target_image(image, mm_per_px, Segmenter::builtin())?;
    let sites = &t.analysis.sites;
    if sites.is_empty() {
        return Err(no_vein(image));
    }
    let image_mm = (
        t.gray.width as f64 * mm_per_px,
        t.gray.height as f64 * mm_per_px,
    );
    let mut why = Vec::new();
    for (rank, site) in sites.iter().enumerate() {
        let (xy, direction_deg) = to_robot(site, image_mm, limits.workspace);
        let target = Target {
            site: xy,
            vein_direction: direction_deg.to_radians(),
            ..*template
        };
        match limits.plan(&target, approach) {
            Ok(plan) => {
                let record = vena_store::ImageSite {
                    image: image.display().to_string(),
                    sha256: t.sha256.clone(),
                    mm_per_px,
                    site_rank: rank as u64 + 1,
                    site: vein_site(site),
                    stage_x_mm: xy[0] * 1e3,
                    stage_y_mm: xy[1] * 1e3,
                    stage_yaw_deg: plan.pose.yaw.to_degrees(),
                };
                return Ok(ImagePlan { plan, record });
            }
            Err(e) => why.push(format!(
                "site {} ({:.0}, {:.0}) px: {e}",
                rank + 1,
                site.x_px,
                site.y_px
            )),
        }
    }
    Err(ImagePlanError::NoSiteFits {
        path: image.display().to_string(),
        sites: sites.len(),
        why: why.join("; "),
    })
}

/// The overlay (PNG) of the image a trial was planned from (`vena target --overlay-out`'s
/// picture: the vein's outline, the sites, the needle's travel), if the file at `image` is
/// still the one of hash `sha256`.
///
/// # Errors
/// [`ImagePlanError::Changed`] when the file is another; the errors of [`target_image`].
pub fn overlay_png(image: &Path, mm_per_px: f64, sha256: &str) -> Result<Vec<u8>, ImagePlanError> {
    let t = target_image(image, mm_per_px, Segmenter::builtin())?;
    if t.sha256 != sha256 {
        return Err(ImagePlanError::Changed {
            path: image.display().to_string(),
            sha256: sha256.to_owned(),
        });
    }
    let travel_px = t.rules.travel_mm / mm_per_px;
    let a = &t.analysis;
    vena_vision::overlay::overlay(&t.gray, &a.mask, &a.sites, &a.rejected, travel_px)
        .to_png()
        .map_err(|reason| ImagePlanError::Image {
            path: image.display().to_string(),
            reason,
        })
}

/// The record's copy of a vision site, field for field (destructured, so that a field added to
/// `Site` fails to compile here until the record's `VeinSite` has it too).
fn vein_site(s: &vena_vision::Site) -> vena_store::VeinSite {
    let vena_vision::Site {
        x_px,
        y_px,
        x_mm,
        y_mm,
        direction_deg,
        width_mm,
        straight_mm,
        segment_mm,
        deviation_mm,
        confidence,
        score,
    } = *s;
    vena_store::VeinSite {
        x_px,
        y_px,
        x_mm,
        y_mm,
        direction_deg,
        width_mm,
        straight_mm,
        segment_mm,
        deviation_mm,
        confidence,
        score,
    }
}
