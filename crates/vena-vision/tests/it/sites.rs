//! The segmentation and the sites: on the dataset's images, on a drawn vein, on a blank image.

use vena_vision::eval::{load_dataset, site_on_vein};
use vena_vision::morph::{angle_between, thin};
use vena_vision::segment::{dice, overlap};
use vena_vision::{Gray, SiteRules, VeinModel, analyse};

#[test]
fn the_built_in_model_finds_the_veins_and_a_site_on_one() {
    let model = VeinModel::builtin();
    for e in load_dataset(&crate::data()).unwrap() {
        let a = analyse(&e.gray, &model, &SiteRules::default());
        let d = dice(overlap(&a.mask, &e.truth));
        // The reference (scikit-image's frangi, top 3% of the arm) reaches Dice 0.16.
        assert!(d > 0.3, "{}: Dice {d}", e.name);
        let best = a.sites.first().expect("a site");
        assert!(
            site_on_vein(best, &e.truth, &thin(&e.truth)),
            "{}: {best:?}",
            e.name
        );
        // Best first; every site meets the rules.
        assert!(a.sites.windows(2).all(|p| p[0].score >= p[1].score));
        for s in &a.sites {
            assert!(s.straight_mm >= 6.0 && (0.0..180.0).contains(&s.direction_deg));
            assert!(s.x_px >= 24.0 && s.y_px >= 24.0 && s.x_px <= 487.0 && s.y_px <= 487.0);
            assert!(
                a.mask.px[s.y_px as usize * 512 + s.x_px as usize],
                "{s:?} off the mask"
            );
        }
    }
}

/// A bright arm with one dark, straight vein at 30 deg from +x (downwards), about 7 px wide.
fn drawn_vein() -> Gray {
    let (w, h) = (512usize, 512usize);
    let mut g = Gray::filled(w, h, 0.1);
    let a = 30f32.to_radians();
    let (dx, dy) = (a.cos(), a.sin());
    for y in 0..h {
        for x in 0..w {
            let (px, py) = (x as f32 - 256.0, y as f32 - 256.0);
            let arm = (py * 0.9 - px * 0.3).abs() < 150.0;
            if !arm {
                continue;
            }
            let across = -px * dy + py * dx;
            let along = px * dx + py * dy;
            let vein = if along.abs() < 140.0 {
                0.1 * (-across * across / (2.0 * 2.5 * 2.5)).exp()
            } else {
                0.0
            };
            g.px[y * w + x] = 0.8 - vein + 0.01 * ((x * 7 + y * 13) % 5) as f32;
        }
    }
    g
}

#[test]
fn a_drawn_vein_gets_a_site_on_its_centreline_along_it() {
    let a = analyse(&drawn_vein(), &VeinModel::builtin(), &SiteRules::default());
    let best = a.sites.first().expect("a site");
    // On the line through the centre at 30 deg.
    let a30 = 30f64.to_radians();
    let (px, py) = (best.x_px - 256.0, best.y_px - 256.0);
    let off = (-px * a30.sin() + py * a30.cos()).abs();
    assert!(off <= 2.0, "{best:?} is {off} px off the centreline");
    let angle = angle_between((best.direction_deg as f32).to_radians(), 30f32.to_radians());
    assert!(angle.to_degrees() < 8.0, "{best:?}");
    assert!(best.straight_mm >= 6.0 && best.width_mm > 0.8, "{best:?}");
}

#[test]
fn a_blank_image_has_no_vein() {
    for level in [0.0, 0.5, 1.0] {
        let a = analyse(
            &Gray::filled(512, 512, level),
            &VeinModel::builtin(),
            &SiteRules::default(),
        );
        assert!(a.sites.is_empty() && a.mask.count() == 0);
    }
    // Faint noise is blank too.
    let mut g = Gray::filled(128, 128, 0.5);
    for (i, p) in g.px.iter_mut().enumerate() {
        *p += 0.005 * ((i * 31 % 7) as f32 - 3.0) / 3.0;
    }
    assert!(vena_vision::is_blank(&g));
}

#[test]
fn the_model_beats_the_frangi_reference_on_the_test_images() {
    let examples = load_dataset(&crate::data()).unwrap();
    let reference = vena_vision::eval::frangi_baseline(&examples);
    let model = VeinModel::builtin();
    let ours: f64 = examples
        .iter()
        .map(|e| {
            let a = analyse(&e.gray, &model, &SiteRules::default());
            dice(overlap(&a.mask, &e.truth))
        })
        .sum::<f64>()
        / examples.len() as f64;
    assert!(reference.mean_dice > 0.0 && reference.mean_dice < 1.0);
    assert!(ours > reference.mean_dice + 0.1, "{ours} vs {reference:?}");
}
