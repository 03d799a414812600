//! The time to find the sites of one 512 x 512 NIR image (target: at most 100 ms on one core),
//! and its parts: the features, the model's probability, the mask and sites.
//!
//! `cargo bench -p vena-vision`; results in the README ("Puncture site from a vein image").

#![allow(clippy::unwrap_used)]

use std::hint::black_box;
use std::time::Duration;

use criterion::Criterion;
use vena_vision::{SiteRules, VeinModel, analyse, features::features};

fn main() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/veins/images/Image_F_21_low_2_on_144_4_R.png"
    );
    let gray = vena_vision::image::load(std::path::Path::new(path))
        .unwrap()
        .gray;
    let model = VeinModel::builtin();
    let rules = SiteRules::default();
    let f = features(&gray);
    let prob = model.probability(&f);
    let mut c = Criterion::default()
        .configure_from_args()
        .measurement_time(Duration::from_secs(5))
        .sample_size(20);
    c.bench_function("target_512x512 (load excluded)", |b| {
        b.iter(|| analyse(black_box(&gray), &model, &rules))
    });
    c.bench_function("features_512x512", |b| {
        b.iter(|| features(black_box(&gray)))
    });
    c.bench_function("probability_512x512", |b| {
        b.iter(|| model.probability(black_box(&f)))
    });
    c.bench_function("mask_and_sites_512x512", |b| {
        b.iter(|| {
            let mask = vena_vision::segment::segment(&prob, 512, 512, &model.segmentation);
            let arm = vena_vision::segment::arm_mask(&f.brightness);
            vena_vision::site::find_sites(&mask, &prob, &arm, &rules)
        })
    });
    c.bench_function("load_png_512x512", |b| {
        b.iter(|| vena_vision::image::load(std::path::Path::new(black_box(path))).unwrap())
    });
    c.final_summary();
}
