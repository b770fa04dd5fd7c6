//! The one naming scheme of model parameters, used by the CLI, the CSV columns and the ROS
//! topics alike:
//!
//! | name | meaning (URDF) |
//! |---|---|
//! | `<link>/mass` | `<inertial><mass value>` |
//! | `<link>/com_x`, `com_y`, `com_z` | `<inertial><origin xyz>` (centre of mass in the link frame) |
//! | `<link>/ixx`, `ixy`, `ixz`, `iyy`, `iyz`, `izz` | `<inertial><inertia>` (about the centre of mass, `<inertial>` axes) |
//! | `<joint>/origin_x`, `origin_y`, `origin_z` | `<joint><origin xyz>` |
//! | `<joint>/origin_roll`, `origin_pitch`, `origin_yaw` | `<joint><origin rpy>` |
//! | `<joint>/viscous`, `coulomb` | `<joint><dynamics damping friction>` |
//! | `<joint>/armature`, `offset` | `<loop:drive joint armature offset>` |
//!
//! Perturbing `mass` keeps the centre of mass and the inertia about it; perturbing `com_*`
//! moves the centre of mass and keeps the inertia about it.

use std::fmt;

use super::urdf::{DRIVE_KINDS, Description, JointType};

pub(crate) const INERTIAL_KINDS: [&str; 10] = [
    "mass", "com_x", "com_y", "com_z", "ixx", "ixy", "ixz", "iyy", "iyz", "izz",
];
pub(crate) const ORIGIN_KINDS: [&str; 6] = [
    "origin_x",
    "origin_y",
    "origin_z",
    "origin_roll",
    "origin_pitch",
    "origin_yaw",
];

/// A parameter name that does not name a parameter of the robot.
#[derive(Clone, Debug, PartialEq)]
pub enum ParameterError {
    /// Not `<owner>/<kind>`.
    Form {
        name: String,
    },
    NoLink {
        name: String,
        link: String,
    },
    /// The link has no `<inertial>`, so it has no inertial parameters.
    NoInertial {
        name: String,
        link: String,
    },
    NoJoint {
        name: String,
        joint: String,
    },
    /// A drive term of a fixed joint.
    FixedJoint {
        name: String,
        joint: String,
    },
    UnknownKind {
        name: String,
        kind: String,
    },
    ListedTwice {
        name: String,
    },
}

impl fmt::Display for ParameterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParameterError::Form { name } => write!(
                f,
                "parameter '{name}' is not of the form <link>/<kind> or <joint>/<kind>"
            ),
            ParameterError::NoLink { name, link } => {
                write!(f, "parameter '{name}': no link named '{link}'")
            }
            ParameterError::NoInertial { name, link } => {
                write!(f, "parameter '{name}': link '{link}' has no <inertial>")
            }
            ParameterError::NoJoint { name, joint } => {
                write!(f, "parameter '{name}': no joint named '{joint}'")
            }
            ParameterError::FixedJoint { name, joint } => write!(
                f,
                "parameter '{name}': joint '{joint}' is fixed, and only a moving joint has drive terms"
            ),
            ParameterError::UnknownKind { name, kind } => write!(
                f,
                "parameter '{name}': unknown kind '{kind}' (inertial: {}; geometric: {}; drive: {})",
                INERTIAL_KINDS.join(", "),
                ORIGIN_KINDS.join(", "),
                DRIVE_KINDS.join(", ")
            ),
            ParameterError::ListedTwice { name } => {
                write!(f, "parameter '{name}' is listed twice")
            }
        }
    }
}

impl std::error::Error for ParameterError {}

/// A parameter of the description (named `<link>/<kind>` or `<joint>/<kind>`): a link and one of
/// its ten inertial numbers, a joint and one of its six origin numbers, or a moving joint and
/// one of its four drive terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ParamId {
    Inertial { link: usize, kind: usize },
    Origin { joint: usize, kind: usize },
    Drive { joint: usize, kind: usize },
}

impl ParamId {
    pub fn is_inertial(&self) -> bool {
        matches!(self, ParamId::Inertial { .. })
    }

    /// Every parameter of the description: the inertial ones of each link that has an
    /// `<inertial>` (masses first, in link order), the origins of every joint, then the drive
    /// terms the file states.
    pub fn all(d: &Description) -> Vec<ParamId> {
        let links: Vec<usize> = (0..d.links.len())
            .filter(|&l| d.links[l].inertial.is_some())
            .collect();
        let mut out: Vec<ParamId> = links
            .iter()
            .map(|&link| ParamId::Inertial { link, kind: 0 })
            .collect();
        for &link in &links {
            out.extend((1..INERTIAL_KINDS.len()).map(|kind| ParamId::Inertial { link, kind }));
        }
        for joint in 0..d.joints.len() {
            out.extend((0..ORIGIN_KINDS.len()).map(|kind| ParamId::Origin { joint, kind }));
        }
        for (joint, j) in d.joints.iter().enumerate() {
            out.extend(
                (0..DRIVE_KINDS.len())
                    .filter(|&kind| j.drive.stated[kind])
                    .map(|kind| ParamId::Drive { joint, kind }),
            );
        }
        out
    }

    /// `<link>/mass` of every link with a nonzero mass: the default sensitivity set.
    pub fn masses(d: &Description) -> Vec<ParamId> {
        (0..d.links.len())
            .filter(|&l| d.links[l].inertial.as_ref().is_some_and(|i| i.mass > 0.0))
            .map(|link| ParamId::Inertial { link, kind: 0 })
            .collect()
    }

    pub fn parse(d: &Description, name: &str) -> Result<ParamId, ParameterError> {
        let (owner, kind) = name.rsplit_once('/').ok_or_else(|| ParameterError::Form {
            name: name.to_string(),
        })?;
        if let Some(k) = INERTIAL_KINDS.iter().position(|&s| s == kind) {
            let link = d.link(owner).ok_or_else(|| ParameterError::NoLink {
                name: name.to_string(),
                link: owner.to_string(),
            })?;
            if d.links[link].inertial.is_none() {
                return Err(ParameterError::NoInertial {
                    name: name.to_string(),
                    link: owner.to_string(),
                });
            }
            return Ok(ParamId::Inertial { link, kind: k });
        }
        if let Some(k) = ORIGIN_KINDS.iter().position(|&s| s == kind) {
            let joint = d.joint(owner).ok_or_else(|| ParameterError::NoJoint {
                name: name.to_string(),
                joint: owner.to_string(),
            })?;
            return Ok(ParamId::Origin { joint, kind: k });
        }
        if let Some(k) = DRIVE_KINDS.iter().position(|&s| s == kind) {
            let joint = d.joint(owner).ok_or_else(|| ParameterError::NoJoint {
                name: name.to_string(),
                joint: owner.to_string(),
            })?;
            if d.joints[joint].kind == JointType::Fixed {
                return Err(ParameterError::FixedJoint {
                    name: name.to_string(),
                    joint: owner.to_string(),
                });
            }
            return Ok(ParamId::Drive { joint, kind: k });
        }
        Err(ParameterError::UnknownKind {
            name: name.to_string(),
            kind: kind.to_string(),
        })
    }

    pub fn parse_list<N: AsRef<str>>(
        d: &Description,
        names: &[N],
    ) -> Result<Vec<ParamId>, ParameterError> {
        let mut out = Vec::new();
        for n in names {
            let p = ParamId::parse(d, n.as_ref())?;
            if out.contains(&p) {
                return Err(ParameterError::ListedTwice {
                    name: n.as_ref().to_string(),
                });
            }
            out.push(p);
        }
        Ok(out)
    }

    pub fn name(&self, d: &Description) -> String {
        Named(self, d).to_string()
    }

    /// The parameter's value in the description.
    pub fn value(&self, d: &Description) -> f64 {
        match *self {
            ParamId::Inertial { link, kind } => {
                let i = d.links[link]
                    .inertial
                    .as_ref()
                    .expect("parsed: link has <inertial>");
                match kind {
                    0 => i.mass,
                    1..=3 => i.xyz[kind - 1],
                    _ => i.inertia[kind - 4],
                }
            }
            ParamId::Origin { joint, kind } => {
                let j = &d.joints[joint];
                if kind < 3 {
                    j.xyz[kind]
                } else {
                    j.rpy[kind - 3]
                }
            }
            ParamId::Drive { joint, kind } => d.joints[joint].drive.values[kind],
        }
    }

    /// A copy of the description with this parameter set to `v` (for finite differences and
    /// `--params-override`).
    pub fn with_value(&self, d: &Description, v: f64) -> Description {
        let mut d = d.clone();
        match *self {
            ParamId::Inertial { link, kind } => {
                let i = d.links[link]
                    .inertial
                    .as_mut()
                    .expect("parsed: link has <inertial>");
                match kind {
                    0 => i.mass = v,
                    1..=3 => i.xyz[kind - 1] = v,
                    _ => i.inertia[kind - 4] = v,
                }
            }
            ParamId::Origin { joint, kind } => {
                let j = &mut d.joints[joint];
                if kind < 3 {
                    j.xyz[kind] = v
                } else {
                    j.rpy[kind - 3] = v
                }
            }
            ParamId::Drive { joint, kind } => {
                let drive = &mut d.joints[joint].drive;
                drive.values[kind] = v;
                drive.stated[kind] = true;
            }
        }
        d
    }
}

struct Named<'a>(&'a ParamId, &'a Description);

impl fmt::Display for Named<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self.0 {
            ParamId::Inertial { link, kind } => {
                write!(f, "{}/{}", self.1.links[link].name, INERTIAL_KINDS[kind])
            }
            ParamId::Origin { joint, kind } => {
                write!(f, "{}/{}", self.1.joints[joint].name, ORIGIN_KINDS[kind])
            }
            ParamId::Drive { joint, kind } => {
                write!(f, "{}/{}", self.1.joints[joint].name, DRIVE_KINDS[kind])
            }
        }
    }
}
