//! The robot's URDF as a kinematic tree (`rigs/paper-robot.urdf` is the built-in one): each
//! joint's parent and child links, its origin (`xyz` in m, `rpy` in rad) and its axis, and the
//! transform of each joint's child in its parent for given joint values, the edges of `/tf`
//! (vena-ros2) and of the MCAP's `foxglove.FrameTransforms` (vena-mcap). Only what a view
//! needs: fixed, prismatic and revolute joints (a `continuous` one turns as a revolute one);
//! links' geometry is the viewer's to read from the URDF itself.
//!
//! A joint's transform is URDF's: the origin's translation and rotation (roll about x, then
//! pitch about y, then yaw about z, all about the parent's fixed axes), then the joint's motion
//! along (prismatic, m) or about (revolute, rad) its unit axis.

/// The paper's robot (`rigs/paper-robot.urdf`).
pub const PAPER_ROBOT_URDF: &str = include_str!("../../../rigs/paper-robot.urdf");

/// The URDF's stage joints, in the order of [`vena_hal::STAGE_AXES`]: x, y, z (prismatic, m),
/// yaw, pitch (revolute, rad). A ROS 2 stage controller's joints by default.
pub const STAGE_JOINTS: [&str; 5] = ["stage_x", "stage_y", "stage_z", "stage_yaw", "stage_pitch"];

/// The URDF's feed joint (prismatic, m along the needle).
pub const FEED_JOINT: &str = "feed";

/// What a joint does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rigid.
    Fixed,
    /// Slides along its axis, by its value in m.
    Prismatic,
    /// Turns about its axis, by its value in rad.
    Revolute,
}

/// One joint of the URDF.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfJoint {
    /// Its name (a stage controller's joint name).
    pub name: String,
    /// What it does.
    pub kind: JointKind,
    /// The parent link.
    pub parent: String,
    /// The child link.
    pub child: String,
    /// The child's origin in the parent at value 0, in m (default 0).
    pub xyz: [f64; 3],
    /// The child's roll, pitch, yaw in the parent at value 0, in rad (default 0).
    pub rpy: [f64; 3],
    /// The unit axis of the motion, in the child's origin frame (default x).
    pub axis: [f64; 3],
}

/// A child frame's pose in its parent: what `/tf` and `foxglove.FrameTransforms` carry.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTransform {
    /// The parent frame (link).
    pub parent: String,
    /// The child frame (link).
    pub child: String,
    /// The child's origin in the parent, in m.
    pub translation: [f64; 3],
    /// The child's rotation in the parent, a unit quaternion (x, y, z, w).
    pub rotation: [f64; 4],
}

/// What is wrong with a URDF.
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    /// Not XML.
    #[error("the URDF is not XML: {0}")]
    Xml(String),
    /// XML, but not a URDF vena reads.
    #[error("URDF line {line}: {why}")]
    Invalid {
        /// The line, from 1.
        line: u32,
        /// What is wrong.
        why: String,
    },
}

/// A URDF's joints.
#[derive(Clone, Debug, PartialEq)]
pub struct Urdf {
    /// The robot's name.
    pub name: String,
    /// Its joints, in the file's order.
    pub joints: Vec<UrdfJoint>,
}

impl Urdf {
    /// The paper's robot, the built-in URDF.
    ///
    /// # Errors
    /// Never for the file in the repository (a test parses it); [`UrdfError`] otherwise.
    pub fn paper_robot() -> Result<Self, UrdfError> {
        Self::parse(PAPER_ROBOT_URDF)
    }

    /// Reads a URDF's joints.
    ///
    /// # Errors
    /// [`UrdfError`]: not XML, not a `<robot>`, a joint without its name, type, parent or
    /// child, a type other than fixed, prismatic, revolute or continuous, an `xyz`, `rpy` or
    /// `axis` that is not three finite numbers, a zero axis, or a link that is the child of
    /// two joints.
    pub fn parse(text: &str) -> Result<Self, UrdfError> {
        let doc = roxmltree::Document::parse(text).map_err(|e| UrdfError::Xml(e.to_string()))?;
        let root = doc.root_element();
        let invalid = |node: roxmltree::Node, why: String| UrdfError::Invalid {
            line: doc.text_pos_at(node.range().start).row,
            why,
        };
        if !root.has_tag_name("robot") {
            return Err(invalid(root, "the root element is not <robot>".into()));
        }
        let mut joints: Vec<UrdfJoint> = Vec::new();
        for node in root.children().filter(|n| n.has_tag_name("joint")) {
            let name = node
                .attribute("name")
                .ok_or_else(|| invalid(node, "a <joint> without a name".into()))?
                .to_owned();
            let kind = match node.attribute("type") {
                Some("fixed") => JointKind::Fixed,
                Some("prismatic") => JointKind::Prismatic,
                Some("revolute" | "continuous") => JointKind::Revolute,
                other => {
                    return Err(invalid(
                        node,
                        format!(
                            "joint {name:?}: type {other:?} (vena reads fixed, prismatic, \
                             revolute and continuous)"
                        ),
                    ));
                }
            };
            let child_of = |tag: &str| node.children().find(|c| c.has_tag_name(tag));
            let link = |tag: &str| -> Result<String, UrdfError> {
                child_of(tag)
                    .and_then(|c| c.attribute("link"))
                    .map(str::to_owned)
                    .ok_or_else(|| invalid(node, format!("joint {name:?}: no <{tag} link=...>")))
            };
            let triple =
                |tag: &str, attr: &str, default: [f64; 3]| -> Result<[f64; 3], UrdfError> {
                    let Some(element) = child_of(tag) else {
                        return Ok(default);
                    };
                    let Some(text) = element.attribute(attr) else {
                        return Ok(default);
                    };
                    let values: Vec<f64> = text
                        .split_whitespace()
                        .map(str::parse)
                        .collect::<Result<_, _>>()
                        .unwrap_or_default();
                    match values[..] {
                        [a, b, c] if values.iter().all(|v| v.is_finite()) => Ok([a, b, c]),
                        _ => Err(invalid(
                            element,
                            format!("joint {name:?}: {tag} {attr}={text:?} is not three numbers"),
                        )),
                    }
                };
            let axis = triple("axis", "xyz", [1.0, 0.0, 0.0])?;
            let norm = axis.iter().map(|a| a * a).sum::<f64>().sqrt();
            if norm == 0.0 {
                return Err(invalid(node, format!("joint {name:?}: its axis is 0 0 0")));
            }
            let joint = UrdfJoint {
                kind,
                parent: link("parent")?,
                child: link("child")?,
                xyz: triple("origin", "xyz", [0.0; 3])?,
                rpy: triple("origin", "rpy", [0.0; 3])?,
                axis: axis.map(|a| a / norm),
                name,
            };
            if let Some(other) = joints.iter().find(|j| j.child == joint.child) {
                return Err(invalid(
                    node,
                    format!(
                        "link {:?} is the child of two joints ({:?} and {:?})",
                        joint.child, other.name, joint.name
                    ),
                ));
            }
            joints.push(joint);
        }
        Ok(Self {
            name: root.attribute("name").unwrap_or_default().to_owned(),
            joints,
        })
    }

    /// The joints that move (not fixed), in the file's order.
    pub fn moving_joints(&self) -> impl Iterator<Item = &UrdfJoint> {
        self.joints.iter().filter(|j| j.kind != JointKind::Fixed)
    }

    /// The root link: the parent of a joint that is no joint's child (`base_link`).
    pub fn root(&self) -> Option<&str> {
        self.joints
            .iter()
            .map(|j| j.parent.as_str())
            .find(|p| !self.joints.iter().any(|j| j.child == *p))
    }

    /// Each joint's child in its parent, the joints at `value(name)` (m or rad; a fixed
    /// joint's value is not asked).
    pub fn transforms(&self, value: impl Fn(&str) -> f64) -> Vec<FrameTransform> {
        self.joints
            .iter()
            .map(|j| {
                let origin = quat_from_rpy(j.rpy);
                let q = match j.kind {
                    JointKind::Fixed => 0.0,
                    _ => value(&j.name),
                };
                let (translation, rotation) = match j.kind {
                    JointKind::Fixed => (j.xyz, origin),
                    JointKind::Prismatic => {
                        let along = rotate(origin, j.axis.map(|a| a * q));
                        (std::array::from_fn(|i| j.xyz[i] + along[i]), origin)
                    }
                    JointKind::Revolute => (j.xyz, quat_mul(origin, quat_about(j.axis, q))),
                };
                FrameTransform {
                    parent: j.parent.clone(),
                    child: j.child.clone(),
                    translation,
                    rotation,
                }
            })
            .collect()
    }
}

/// The quaternion (x, y, z, w) of URDF's `rpy`: roll about x, pitch about y, yaw about z, on
/// fixed axes (R = Rz(yaw) Ry(pitch) Rx(roll)).
pub fn quat_from_rpy([roll, pitch, yaw]: [f64; 3]) -> [f64; 4] {
    let (sr, cr) = (roll * 0.5).sin_cos();
    let (sp, cp) = (pitch * 0.5).sin_cos();
    let (sy, cy) = (yaw * 0.5).sin_cos();
    [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]
}

/// The rotation by `angle` (rad) about the unit `axis`.
fn quat_about(axis: [f64; 3], angle: f64) -> [f64; 4] {
    let (s, c) = (angle * 0.5).sin_cos();
    [axis[0] * s, axis[1] * s, axis[2] * s, c]
}

/// The product `a b`: `b`'s rotation, then `a`'s.
pub fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

/// `v` rotated by the unit quaternion `q`.
pub fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [x, y, z, _] = quat_mul(
        quat_mul(q, [v[0], v[1], v[2], 0.0]),
        [-q[0], -q[1], -q[2], q[3]],
    );
    [x, y, z]
}
