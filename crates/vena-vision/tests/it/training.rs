//! Training is reproducible, and the model's JSON is checked.

use vena_vision::eval::{draw_samples, load_dataset, train};
use vena_vision::{TrainConfig, VeinModel, VisionError};

#[test]
fn training_twice_gives_the_same_model_and_it_learns() {
    let examples = load_dataset(&crate::data()).unwrap();
    let config = TrainConfig {
        epochs: 1,
        ..TrainConfig::default()
    };
    let samples = draw_samples(&examples, &config);
    let a = train(&examples, &samples, &[0, 1], &config).unwrap();
    let b = train(
        &examples,
        &draw_samples(&examples, &config),
        &[0, 1],
        &config,
    )
    .unwrap();
    assert_eq!(a, b);
    assert_eq!(a.trained_images, 2);
    // It learns: on the third image, which it has not seen, vein pixels score higher.
    let test = &examples[2];
    let p = a.probability(&vena_vision::features::features(&test.gray));
    let mean = |vein: bool| {
        let v: Vec<f32> = (0..p.len())
            .filter(|&i| test.truth.px[i] == vein)
            .map(|i| p[i])
            .collect();
        v.iter().sum::<f32>() / v.len() as f32
    };
    assert!(
        mean(true) > mean(false) + 0.3,
        "{} {}",
        mean(true),
        mean(false)
    );
    // The JSON round-trips.
    let text = serde_json::to_string(&a).unwrap();
    assert_eq!(VeinModel::from_json(&text).unwrap(), a);
}

#[test]
fn a_model_of_the_wrong_shape_is_refused() {
    let mut m = VeinModel::builtin();
    m.w1.pop();
    let e = VeinModel::from_json(&serde_json::to_string(&m).unwrap()).unwrap_err();
    assert!(matches!(e, VisionError::Model(_)), "{e}");
    assert!(VeinModel::from_json("{}").is_err());
}
