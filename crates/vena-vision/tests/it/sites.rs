//! The segmentation and the sites on the dataset's images, each scored only by a model that
//! was not trained on it (the fold model that held it out); blank, saturated and noise
//! images give no safe site.

use vena_vision::eval::{Example, load_dataset, score, site_on_vein};
use vena_vision::morph::thin;
use vena_vision::segment::{dice, overlap};
use vena_vision::{Gray, Segmenter, SiteRules, UnetModel, VeinModel, analyse};

/// The fold whose built-in U-Net was trained without `name` (exactly one is).
pub fn held_out_fold(name: &str) -> usize {
    let manifest: serde_json::Value = serde_json::from_str(vena_vision::unet::MANIFEST).unwrap();
    let folds: Vec<usize> = (0..vena_vision::unet::FOLD_MODELS)
        .filter(|k| {
            !manifest[k.to_string()]["trained_on"]
                .as_array()
                .unwrap()
                .iter()
                .any(|v| v == name)
        })
        .collect();
    assert_eq!(folds.len(), 1, "{name}: held out by folds {folds:?}");
    assert!(
        manifest["all"]["trained_on"]
            .as_array()
            .unwrap()
            .iter()
            .any(|v| v == name)
    );
    folds[0]
}

fn examples() -> Vec<Example> {
    load_dataset(&crate::data()).unwrap()
}

/// The recorded cross-validation (`vena target-eval --json`), the U-Net's report.
pub fn recorded(model: &str) -> serde_json::Value {
    let all: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(crate::data_dir().join("cv.json")).unwrap())
            .unwrap();
    all.as_array()
        .unwrap()
        .iter()
        .find(|r| r["model"] == model)
        .unwrap()
        .clone()
}

#[test]
fn each_test_image_scores_as_recorded_by_the_model_that_held_it_out() {
    let cv = recorded("unet");
    for e in examples() {
        let fold = held_out_fold(&e.name);
        let s = score(
            &e,
            fold,
            Segmenter::Unet(UnetModel::fold(fold)),
            &SiteRules::default(),
        )
        .unwrap();
        let want = cv["images"]
            .as_array()
            .unwrap()
            .iter()
            .find(|i| i["name"] == e.name.as_str())
            .unwrap();
        // The same fold, scores and site as the recorded run (within what another CPU's
        // kernels can change: a pixel or two at the threshold).
        assert_eq!(want["fold"], fold);
        crate::same_score(&serde_json::to_value(&s).unwrap(), want);
        // A held-out image is segmented, if not as well as the target (README).
        assert!(s.dice > 0.2, "{}: Dice {}", e.name, s.dice);
    }
}

#[test]
fn the_sites_meet_the_rules_and_come_best_first() {
    let rules = SiteRules::default();
    for e in examples() {
        let fold = held_out_fold(&e.name);
        let a = analyse(&e.gray, Segmenter::Unet(UnetModel::fold(fold)), &rules).unwrap();
        assert!(!a.sites.is_empty() || !a.rejected.is_empty(), "{}", e.name);
        assert!(a.sites.windows(2).all(|p| p[0].score >= p[1].score));
        for s in &a.sites {
            assert!(s.straight_mm >= 2.0 * rules.travel_mm, "{s:?}");
            assert!(s.width_mm >= f64::from(rules.needed_width_px()) * rules.mm_per_px - 1e-3);
            assert!(s.confidence >= rules.min_confidence && s.confidence <= 1.0);
            assert!((0.0..180.0).contains(&s.direction_deg));
            assert!(
                a.mask.px[s.y_px as usize * 512 + s.x_px as usize],
                "{s:?} off the mask"
            );
        }
        for r in &a.rejected {
            assert!(!r.reasons.is_empty(), "{r:?}");
        }
    }
}

#[test]
fn the_classic_model_runs_on_the_test_images() {
    // The classic built-in model was trained on all 75 pairs (these three included), so it
    // is not scored here as on test images: only that it runs and finds veins.
    let model = VeinModel::builtin();
    for e in examples() {
        let a = analyse(&e.gray, Segmenter::Classic(&model), &SiteRules::default()).unwrap();
        let d = dice(overlap(&a.mask, &e.truth));
        assert!(d > 0.2, "{}: Dice {d}", e.name);
        if let Some(s) = a.sites.first() {
            // Whatever it picks meets the same rules.
            assert!(s.confidence >= 0.6);
            let _ = site_on_vein(s, &e.truth, &thin(&e.truth));
        }
    }
}

/// Noise of amplitude `a` around 0.5 (a fixed sequence).
fn noise(w: usize, h: usize, a: f32) -> Gray {
    let mut g = Gray::filled(w, h, 0.5);
    let mut state = 0x2545_f491_4f6c_dd1du64;
    for p in &mut g.px {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        *p = (0.5 + a * ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5)).clamp(0.0, 1.0);
    }
    g
}

#[test]
fn blank_saturated_and_noise_images_have_no_safe_site() {
    let classic = VeinModel::builtin();
    let mut images = vec![
        Gray::filled(512, 512, 0.0),
        Gray::filled(512, 512, 1.0),
        Gray::filled(512, 512, 0.5),
        noise(512, 512, 1.0),
        noise(512, 512, 0.3),
        noise(300, 700, 1.0),
    ];
    // Saturated but for a few dark specks: no vein either.
    let mut specks = Gray::filled(512, 512, 1.0);
    for k in 0..50 {
        specks.px[(k * 9973) % (512 * 512)] = 0.0;
    }
    images.push(specks);
    for (k, g) in images.iter().enumerate() {
        for model in [Segmenter::unet(), Segmenter::Classic(&classic)] {
            let a = analyse(g, model, &SiteRules::default()).unwrap();
            assert!(a.sites.is_empty(), "image {k}, {model:?}: {:?}", a.sites);
        }
    }
}
