//! `POST /api/runs` with a vein image: planned as `vena run --target-image` plans it, the
//! image's hash and site recorded; a bad image refused with the CLI's message, nothing recorded.

use std::path::PathBuf;
use std::time::Duration;

use serde_json::json;

use crate::harness::{Server, Sse, cpu_heavy, get, get_bytes, post, start};

fn mkfifo(path: &std::path::Path) {
    let made = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .unwrap();
    assert!(made.success());
}

fn image() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../vena-vision/tests/data/veins/images/Image_F_21_low_2_on_144_4_R.png")
}

#[test]
fn a_trial_planned_from_a_vein_image_records_its_hash_and_site() {
    let _cores = cpu_heavy();
    let server = Server::start(None);
    let dir = tempfile::tempdir().unwrap();
    let arm = dir.path().join("arm.png");
    std::fs::copy(image(), &arm).unwrap();
    let body = json!({ "target_image": arm, "mm_per_px": 0.4, "realtime": false });
    let id = start(&server, &body.to_string());
    let (_, end) = Sse::open(&server.url(&format!("/api/runs/{id}/events")))
        .until_end(Duration::from_secs(30));
    assert_eq!(end["outcome"], "success", "{end}");
    let t = get(&server.url(&format!("/api/trials/{id}")), &[]).json();
    let ti = &t["config"]["target_image"];
    let bytes = std::fs::read(image()).unwrap();
    assert_eq!(ti["sha256"], vena_vision::image::sha256_hex(&bytes));
    assert_eq!(ti["mm_per_px"], 0.4);
    assert_eq!(ti["image"], arm.display().to_string());
    // The plan the library makes for `vena run --target-image`: the same site and pose.
    let profile = vena_sim::Profile::load("rabbit-ear").unwrap();
    let setup = profile
        .setup(&vena_sim::InsertionOverrides::default())
        .unwrap();
    let sim =
        vena_runtime::SimRun::prepare(&profile, &setup, 0, vena_rig::ClosedLoopConfig::default())
            .unwrap();
    let limits = vena_control::RigConfig::paper_robot().limits();
    let p =
        vena_runtime::plan_from_image(&image(), 0.4, &limits, &sim.target, setup.approach).unwrap();
    // As the record keeps its numbers (`vena_store::numbers`: 54.4, not 54.39999999999999).
    let planned = vena_store::echoed(&p.record).unwrap();
    for k in [
        "site_rank",
        "site",
        "stage_x_mm",
        "stage_y_mm",
        "stage_yaw_deg",
    ] {
        assert_eq!(ti[k], planned[k], "{k}: {ti}");
    }
    // Its overlay, from the same file; another file at the path is refused.
    let overlay = server.url(&format!("/api/trials/{id}/overlay.png"));
    let (status, png) = get_bytes(&overlay);
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&png));
    let picture = vena_vision::image::decode(&png).unwrap();
    let gray = vena_vision::image::load(&image()).unwrap().gray;
    assert_eq!((picture.width, picture.height), (gray.width, gray.height));
    let other = image().with_file_name("Image_f_24_low_2_on_133_2_r.png");
    std::fs::copy(other, &arm).unwrap();
    let changed = get(&overlay, &[]);
    assert_eq!(changed.status, 409, "{}", changed.body);
    assert!(changed.body.contains("has changed"), "{}", changed.body);
    // A FIFO in the image's place: refused at once, no thread left waiting for a writer.
    std::fs::remove_file(&arm).unwrap();
    mkfifo(&arm);
    let fifo = get(&overlay, &[]);
    assert_eq!(fifo.status, 404, "{}", fifo.body);
    assert!(fifo.body.contains("a FIFO"), "{}", fifo.body);
    // Without an image, no image in the record.
    let id = start(&server, r#"{"realtime":false}"#);
    Sse::open(&server.url(&format!("/api/runs/{id}/events"))).until_end(Duration::from_secs(30));
    let t = get(&server.url(&format!("/api/trials/{id}")), &[]).json();
    assert!(t["config"].get("target_image").is_none(), "{t}");
    let none = get(&server.url(&format!("/api/trials/{id}/overlay.png")), &[]);
    assert_eq!(none.status, 404, "{}", none.body);
    assert!(none.body.contains("not planned from a vein image"));
}

#[test]
fn bad_images_are_refused_with_the_clis_message_and_nothing_is_recorded() {
    let _cores = cpu_heavy();
    let server = Server::start(None);
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("notes.png");
    std::fs::write(&text, "not an image").unwrap();
    let blank = dir.path().join("blank.png");
    let g = vena_vision::Mask::empty(256, 256);
    std::fs::write(&blank, g.to_png().unwrap()).unwrap();
    let missing = dir.path().join("missing.png");
    let fifo = dir.path().join("camera.png");
    mkfifo(&fifo);
    let url = server.url("/api/runs");
    for (body, says) in [
        // Neither waited on (a FIFO's open blocks until a writer comes) nor read.
        (
            json!({ "target_image": fifo }),
            format!("{}: a FIFO, not an image file", fifo.display()),
        ),
        (
            json!({ "target_image": dir.path() }),
            "a directory, not an image file".to_owned(),
        ),
        (
            json!({ "target_image": text }),
            "not a PNG image".to_owned(),
        ),
        (
            json!({ "target_image": blank }),
            format!("no safe site in {}", blank.display()),
        ),
        (
            json!({ "target_image": missing }),
            missing.display().to_string(),
        ),
        (
            json!({ "target_image": image(), "mm_per_px": 0 }),
            "mm_per_px 0 is out of range".to_owned(),
        ),
        (
            json!({ "target_image": image(), "mm_per_px": 5 }),
            "mm_per_px 5 is out of range: must be 0.05..2 mm per px".to_owned(),
        ),
        (
            json!({ "mm_per_px": 0.4 }),
            "give target_image too".to_owned(),
        ),
    ] {
        let r = post(&url, &body.to_string(), &[]);
        assert_eq!(r.status, 400, "{body}: {}", r.body);
        let error = r.json()["error"].as_str().unwrap().to_owned();
        assert!(error.contains(&says), "{body}: {error}");
    }
    // The message is the one `vena run --target-image` prints (its `error: ...`).
    let mm = vena_runtime::image_plan::mm_per_px("mm_per_px", None).unwrap();
    let cli = vena_runtime::image_plan::target_image(&text, mm, vena_vision::Segmenter::builtin())
        .unwrap_err()
        .to_string();
    let r = post(&url, &json!({ "target_image": text }).to_string(), &[]);
    assert_eq!(r.json()["error"], cli);
    assert_eq!(
        get(&server.url("/api/trials"), &[]).json()["trials"],
        json!([])
    );
}
