//! The robot's URDF (`rigs/paper-robot.urdf`) parses, is one chain from the base to the needle
//! tip through the five stage joints and the feed, and has the rig configuration's limits.

use vena_control::RigConfig;

const URDF: &str = include_str!("../../../../rigs/paper-robot.urdf");

struct Joint {
    name: String,
    kind: String,
    parent: String,
    child: String,
    limit: Option<[f64; 3]>,
}

fn joints(doc: &roxmltree::Document) -> Vec<Joint> {
    let attr = |n: roxmltree::Node, tag: &str, a: &str| -> String {
        n.children()
            .find(|c| c.has_tag_name(tag))
            .and_then(|c| c.attribute(a))
            .unwrap_or_else(|| panic!("{tag} {a}"))
            .to_owned()
    };
    doc.root_element()
        .children()
        .filter(|n| n.has_tag_name("joint"))
        .map(|n| Joint {
            name: n.attribute("name").unwrap().to_owned(),
            kind: n.attribute("type").unwrap().to_owned(),
            parent: attr(n, "parent", "link"),
            child: attr(n, "child", "link"),
            limit: n.children().find(|c| c.has_tag_name("limit")).map(|l| {
                ["lower", "upper", "velocity"].map(|a| l.attribute(a).unwrap().parse().unwrap())
            }),
        })
        .collect()
}

#[test]
fn the_urdf_is_the_rigs_chain_with_its_limits() {
    let doc = roxmltree::Document::parse(URDF).unwrap();
    assert_eq!(doc.root_element().attribute("name"), Some("paper-robot"));
    let links: Vec<&str> = doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("link"))
        .filter_map(|n| n.attribute("name"))
        .collect();
    let joints = joints(&doc);
    // One chain: base_link, then each moving joint's child is the next one's parent.
    let moving: Vec<&Joint> = joints.iter().filter(|j| j.kind != "fixed").collect();
    let names: Vec<&str> = moving.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "stage_x",
            "stage_y",
            "stage_z",
            "stage_yaw",
            "stage_pitch",
            "feed"
        ]
    );
    assert_eq!(moving[0].parent, "base_link");
    for pair in moving.windows(2) {
        assert_eq!(
            pair[0].child, pair[1].parent,
            "{} -> {}",
            pair[0].name, pair[1].name
        );
    }
    let kinds: Vec<&str> = moving.iter().map(|j| j.kind.as_str()).collect();
    assert_eq!(
        kinds,
        [
            "prismatic",
            "prismatic",
            "prismatic",
            "revolute",
            "revolute",
            "prismatic"
        ]
    );
    // The sensor frame and the needle tip hang off the feed.
    for frame in ["ft_sensor", "needle_tip"] {
        let j = joints.iter().find(|j| j.child == frame).unwrap();
        assert_eq!(
            (j.kind.as_str(), j.parent.as_str()),
            ("fixed", "feed_carriage")
        );
    }
    // Every link is in the chain, once.
    let mut children: Vec<&str> = joints.iter().map(|j| j.child.as_str()).collect();
    children.push("base_link");
    children.sort_unstable();
    let mut all = links.clone();
    all.sort_unstable();
    assert_eq!(children, all);
    // The limits are the rig's (the URDF has 6 decimals of rad).
    let rig = RigConfig::paper_robot();
    let axes = rig.stage_axes();
    let feed = rig.axis();
    let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
    for (j, a) in moving.iter().zip(&axes) {
        let [lower, upper, velocity] = j.limit.unwrap();
        assert!(
            close(lower, a.range[0]) && close(upper, a.range[1]),
            "{}",
            j.name
        );
        assert!(close(velocity, a.max_speed), "{}", j.name);
    }
    let [lower, upper, velocity] = moving[5].limit.unwrap();
    assert!(close(lower, 0.0) && close(upper, feed.stroke) && close(velocity, feed.max_speed));
}

/// The pose of `link` in the root frame: the transforms along the chain, composed.
fn pose_of(tf: &[vena_control::urdf::FrameTransform], link: &str) -> ([f64; 3], [f64; 4]) {
    use vena_control::urdf::{quat_mul, rotate};
    let Some(edge) = tf.iter().find(|t| t.child == link) else {
        return ([0.0; 3], [0.0, 0.0, 0.0, 1.0]);
    };
    let (t, q) = pose_of(tf, &edge.parent);
    let moved = rotate(q, edge.translation);
    (
        std::array::from_fn(|i| t[i] + moved[i]),
        quat_mul(q, edge.rotation),
    )
}

/// The URDF's kinematics put the needle where DESIGN's frames say: the stages translate it,
/// the feed moves the tip along u = (cos p cos y, cos p sin y, -sin p), and the sensor's z
/// is along the needle.
#[test]
fn the_chain_points_the_needle_along_the_pose() {
    use vena_control::urdf::{Urdf, rotate};
    let urdf = Urdf::parse(URDF).unwrap();
    assert_eq!(urdf.root(), Some("base_link"));
    let (yaw, pitch) = (20f64.to_radians(), 15f64.to_radians());
    let at = |x: f64, feed: f64| {
        urdf.transforms(|name| match name {
            "stage_x" => x,
            "stage_y" => 0.04,
            "stage_z" => 0.02,
            "stage_yaw" => yaw,
            "stage_pitch" => pitch,
            "feed" => feed,
            other => panic!("{other}"),
        })
    };
    let u = [
        pitch.cos() * yaw.cos(),
        pitch.cos() * yaw.sin(),
        -pitch.sin(),
    ];
    let (tip0, _) = pose_of(&at(0.03, 0.0), "needle_tip");
    let (tip1, _) = pose_of(&at(0.03, 0.005), "needle_tip");
    for i in 0..3 {
        assert!(
            (tip1[i] - tip0[i] - 0.005 * u[i]).abs() < 1e-12,
            "{i}: {tip0:?} {tip1:?}"
        );
    }
    let (shifted, _) = pose_of(&at(0.04, 0.0), "needle_tip");
    let moved = [
        shifted[0] - tip0[0],
        shifted[1] - tip0[1],
        shifted[2] - tip0[2],
    ];
    assert!((moved[0] - 0.01).abs() < 1e-12 && moved[1].abs() < 1e-12 && moved[2].abs() < 1e-12);
    let (_, sensor) = pose_of(&at(0.03, 0.0), "ft_sensor");
    let z = rotate(sensor, [0.0, 0.0, 1.0]);
    for i in 0..3 {
        assert!((z[i] - u[i]).abs() < 1e-6, "{z:?} {u:?}");
    }
}

#[test]
fn a_bad_urdf_is_an_error_naming_its_line() {
    use vena_control::urdf::{Urdf, UrdfError};
    assert!(matches!(Urdf::parse("<robot"), Err(UrdfError::Xml(_))));
    let e = Urdf::parse(
        "<robot name=\"r\">\n<joint name=\"j\" type=\"planar\">\n<parent link=\"a\"/><child link=\"b\"/></joint></robot>",
    )
    .unwrap_err();
    assert!(
        e.to_string().starts_with("URDF line 2: joint \"j\": type"),
        "{e}"
    );
    let e = Urdf::parse(
        "<robot name=\"r\"><joint name=\"j\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/>\n<origin xyz=\"0 nan\"/></joint></robot>",
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("line 2") && e.to_string().contains("three numbers"),
        "{e}"
    );
    // The built-in one is the repository's file.
    assert_eq!(Urdf::paper_robot().unwrap(), Urdf::parse(URDF).unwrap());
}
