//! The time to find the sites of one 512 x 512 NIR image (target: at most 100 ms on one core,
//! end to end: load, segment, site), and its parts; the classic model for comparison.
//!
//! `cargo bench -p vena-vision`; results in the README ("Puncture site from a vein image").

#![allow(clippy::unwrap_used)]

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::Criterion;
use vena_vision::{Segmenter, SiteRules, UnetModel, VeinModel, analyse, unet};

fn main() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/veins/images/Image_F_21_low_2_on_144_4_R.png"
    );
    let gray = vena_vision::image::load(Path::new(path)).unwrap().gray;
    let net = UnetModel::builtin();
    let classic = VeinModel::builtin();
    let rules = SiteRules::default();
    let prepared = unet::prepare(&gray);
    let logits = net.logits(&prepared.z).unwrap();
    let a = analyse(&gray, Segmenter::Unet(net), &rules).unwrap();
    let mut c = Criterion::default()
        .configure_from_args()
        .measurement_time(Duration::from_secs(5))
        .sample_size(20);
    c.bench_function("target_512x512_unet (load, segment, sites)", |b| {
        b.iter(|| {
            let g = vena_vision::image::load(Path::new(black_box(path)))
                .unwrap()
                .gray;
            analyse(&g, Segmenter::Unet(net), &rules).unwrap()
        })
    });
    c.bench_function("unet_prepare_512x512", |b| {
        b.iter(|| unet::prepare(black_box(&gray)))
    });
    c.bench_function("unet_network_256x256", |b| {
        b.iter(|| net.logits(black_box(&prepared.z)).unwrap())
    });
    c.bench_function("unet_upsample_512x512", |b| {
        b.iter(|| prepared.back(black_box(&logits)))
    });
    c.bench_function("mask_and_sites_512x512", |b| {
        b.iter(|| {
            let params = vena_vision::SegmentParams {
                high: net.threshold,
                low: net.threshold,
                min_component_px: vena_vision::UNET_MIN_COMPONENT_PX,
            };
            let mask = vena_vision::segment::segment(&a.probability, 512, 512, &params);
            vena_vision::site::find_sites(&mask, &a.probability, &a.arm, &rules)
        })
    });
    c.bench_function("target_512x512_classic (load, segment, sites)", |b| {
        b.iter(|| {
            let g = vena_vision::image::load(Path::new(black_box(path)))
                .unwrap()
                .gray;
            analyse(&g, Segmenter::Classic(&classic), &rules).unwrap()
        })
    });
    c.bench_function("load_png_512x512", |b| {
        b.iter(|| vena_vision::image::load(Path::new(black_box(path))).unwrap())
    });
    c.final_summary();
}
