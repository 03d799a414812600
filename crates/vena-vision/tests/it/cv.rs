//! The cross-validation: the README's table is the recorded output of `vena target-eval
//! --json` (`data/cv.json`); where the dataset is beside the repository (`../shared/veins`),
//! the built-in U-Net fold models score every image as recorded; the models are those of the
//! manifest and within the size budget.

use std::path::PathBuf;

use serde_json::Value;
use vena_vision::eval::{fold_of, load_dataset, pairs, score};
use vena_vision::{Segmenter, SiteRules, UnetModel};

fn cv() -> Vec<Value> {
    let text = std::fs::read_to_string(crate::data_dir().join("cv.json")).unwrap();
    serde_json::from_str::<Value>(&text)
        .unwrap()
        .as_array()
        .unwrap()
        .clone()
}

fn report<'a>(all: &'a [Value], model: &str) -> &'a Value {
    all.iter().find(|r| r["model"] == model).unwrap()
}

/// The README's rows of the cross-validation's table, as they must read (the classic
/// model's column "not recorded" when the recorded run has no classic report).
fn rows(unet: &Value, classic: Option<&Value>) -> Vec<String> {
    let n = unet["images"].as_array().unwrap().len();
    let pct = |k: u64| format!("{k} of {n} ({:.0}%)", 100.0 * k as f64 / n as f64);
    let cells = |r: &Value| -> Vec<String> {
        let f = |k: &str| r[k].as_f64().unwrap();
        let u = |k: &str| r[k].as_u64().unwrap();
        vec![
            format!("{:.3} ({:.3})", f("mean_dice"), f("pooled_dice")),
            format!("{:.3} ({:.3})", f("mean_iou"), f("pooled_iou")),
            format!("{:.3}", f("mean_cl_dice")),
            pct(u("site_near_vein")),
            pct(u("site_on_vein")),
            format!("{} of {n}", n as u64 - u("with_site")),
        ]
    };
    let a = cells(unet);
    let b = classic.map_or_else(|| vec!["not recorded".to_owned(); 6], cells);
    let labels = [
        (
            "Dice, mean over images (pooled over pixels)",
            "at least 0.65",
        ),
        ("IoU, mean over images (pooled)", ""),
        ("clDice, mean over images", ""),
        ("best site within 5 px of a vein", ""),
        (
            "... and along it (within 15 deg of the mask's centreline): a correct site",
            "at least 90%",
        ),
        ("no safe site", ""),
    ];
    labels
        .iter()
        .zip(a.iter().zip(&b))
        .map(|((label, target), (a, b))| format!("| {label} | {a} | {b} | {target} |"))
        .collect()
}

#[test]
fn the_readme_table_is_the_recorded_cross_validation() {
    let all = cv();
    let readme =
        std::fs::read_to_string(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../README.md"))
            .unwrap();
    let classic = all.iter().find(|r| r["model"] == "classic");
    let want = rows(report(&all, "unet"), classic);
    for row in &want {
        assert!(
            readme.lines().any(|l| l == row),
            "README.md lacks the row\n{row}\n(all rows:\n{})",
            want.join("\n")
        );
    }
    // The recorded report's means are those of its images (nothing typed in by hand).
    for r in &all {
        let images = r["images"].as_array().unwrap();
        assert_eq!(images.len(), 75);
        let mean = images
            .iter()
            .map(|i| i["dice"].as_f64().unwrap())
            .sum::<f64>()
            / 75.0;
        assert!((mean - r["mean_dice"].as_f64().unwrap()).abs() < 1e-9);
        let on = images.iter().filter(|i| i["site_on_vein"] == true).count() as u64;
        assert_eq!(on, r["site_on_vein"].as_u64().unwrap());
        // Each image is in its fixed fold.
        for (i, im) in images.iter().enumerate() {
            assert_eq!(
                im["fold"].as_u64().unwrap() as usize,
                fold_of(i, 75),
                "{im}"
            );
        }
    }
}

#[test]
fn the_fold_models_never_saw_their_test_images_and_fit_the_budget() {
    let manifest: Value = serde_json::from_str(vena_vision::unet::MANIFEST).unwrap();
    let names: Vec<String> = cv()[0]["images"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["name"].as_str().unwrap().to_owned())
        .collect();
    let mut bytes = 0;
    for key in ["0", "1", "2", "3", "4", "all"] {
        let m = &manifest[key];
        let file = crate::data_dir()
            .join("unet")
            .join(m["file"].as_str().unwrap());
        let data = std::fs::read(&file).unwrap();
        bytes += data.len();
        assert_eq!(
            vena_vision::image::sha256_hex(&data),
            m["sha256"].as_str().unwrap(),
            "{}",
            file.display()
        );
        let trained: Vec<&str> = m["trained_on"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        for (i, name) in names.iter().enumerate() {
            let test = key != "all" && fold_of(i, names.len()).to_string() == key;
            assert_eq!(trained.contains(&name.as_str()), !test, "{key}: {name}");
        }
    }
    assert!(bytes <= 10 << 20, "{bytes} bytes of weights");
    // The shipped model is the manifest's.
    assert_eq!(
        UnetModel::builtin().sha256,
        manifest["all"]["sha256"].as_str().unwrap()
    );
}

#[test]
fn the_u_net_cross_validation_is_reproduced_where_the_dataset_is() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/veins");
    if pairs(&dir).is_err() {
        println!(
            "skipped: the dataset is not at {} (CI has it beside its clone)",
            dir.display()
        );
        return;
    }
    let examples = load_dataset(&dir).unwrap();
    let all = cv();
    let recorded = report(&all, "unet")["images"].as_array().unwrap();
    let n = examples.len();
    for (i, e) in examples.iter().enumerate() {
        let fold = fold_of(i, n);
        let s = score(
            e,
            fold,
            Segmenter::Unet(UnetModel::fold(fold)),
            &SiteRules::default(),
        )
        .unwrap();
        crate::same_score(&serde_json::to_value(&s).unwrap(), &recorded[i]);
    }
}

/// Writes `data/cv.json`: what `vena target-eval DIR --json` prints (the same library calls,
/// both models), for when the dataset is at `../shared/veins`. By hand only:
/// `cargo test -p vena-vision --test it record_the_cross_validation -- --ignored`.
#[test]
#[ignore = "writes data/cv.json from ../shared/veins; run by hand"]
fn record_the_cross_validation() {
    record(&[
        vena_vision::eval::CvModel::Unet,
        vena_vision::eval::CvModel::Classic(vena_vision::TrainConfig::default()),
    ]);
}

/// As [`record_the_cross_validation`], the U-Net only (`vena target-eval DIR --model unet
/// --json`); the classic model's report already in `data/cv.json`, if any, is kept.
#[test]
#[ignore = "writes data/cv.json from ../shared/veins; run by hand"]
fn record_the_unet_cross_validation() {
    record(&[vena_vision::eval::CvModel::Unet]);
}

/// As [`record_the_cross_validation`], the classic model only (`vena target-eval DIR --model
/// classic --json`); the U-Net's report already in `data/cv.json`, if any, is kept.
#[test]
#[ignore = "writes data/cv.json from ../shared/veins; run by hand"]
fn record_the_classic_cross_validation() {
    record(&[vena_vision::eval::CvModel::Classic(
        vena_vision::TrainConfig::default(),
    )]);
}

/// Scores `models` and writes their reports into `data/cv.json`, replacing those of the same
/// model's name and keeping the others (the U-Net's first).
fn record(models: &[vena_vision::eval::CvModel]) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/veins");
    let examples = load_dataset(&dir).unwrap();
    let rules = SiteRules::default();
    let mut reports: Vec<Value> = models
        .iter()
        .copied()
        .map(|m| {
            let r = vena_vision::eval::cross_validate(&examples, m, &rules, |f| {
                eprintln!("{m:?} fold {f}")
            })
            .unwrap();
            serde_json::to_value(r).unwrap()
        })
        .collect();
    let path = crate::data_dir().join("cv.json");
    if path.exists() {
        for old in cv() {
            if !reports.iter().any(|r| r["model"] == old["model"]) {
                reports.push(old);
            }
        }
    }
    reports.sort_by_key(|r| r["model"] != "unet");
    let mut text = serde_json::to_string_pretty(&reports).unwrap();
    text.push('\n');
    std::fs::write(path, text).unwrap();
}
