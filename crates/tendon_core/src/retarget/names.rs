//! What a joint is, read from its name under the common conventions: a prefix
//! (`mixamorig:`, `Armature|`, `b_`, `DEF-`, `J_Bip_`), a side marker (`Left`, `L`, `_l`,
//! `.L`), case and separators, a number, and the usual synonyms (`UpLeg`, `thigh`,
//! `upperleg`; `calf`, `shin`; `clavicle`, `shoulder`; ...).

/// Which side of the body a joint is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    /// The middle (spine, neck, head) or unknown.
    Center,
    /// The character's left.
    Left,
    /// The character's right.
    Right,
}

/// The body part a name says, as precisely as it says it. The `*Joint` parts are a
/// limb named only by a number (`leg_joint_R_2`): which joint of the limb it is comes
/// from its place in the chain (see [`BoneMap::new`](super::BoneMap::new)).
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Part {
    /// A joint above the hips that carries the whole character (`root`).
    Root,
    /// The pelvis: where the legs and the spine meet.
    Hips,
    /// A spine joint between the hips and the chest.
    Spine,
    /// The top of the spine, where the arms and the neck meet.
    Chest,
    /// A torso joint named by number only.
    TorsoJoint,
    /// The neck.
    Neck,
    /// The head.
    Head,
    /// The clavicle.
    Shoulder,
    /// The upper arm.
    UpperArm,
    /// The forearm.
    LowerArm,
    /// The hand.
    Hand,
    /// An arm joint named by number only.
    ArmJoint,
    /// A bone from the pelvis out to a hip socket (the Scotty3D human's `hip_l`).
    PelvisSide,
    /// The thigh.
    UpperLeg,
    /// The shin.
    LowerLeg,
    /// The foot.
    Foot,
    /// The toes.
    Toe,
    /// A leg joint named by number only.
    LegJoint,
    /// A finger: 0 thumb, 1 index, 2 middle, 3 ring, 4 little; 5 all of them.
    Finger(u8),
    /// A tail joint.
    Tail,
    /// Anything else: its name's words, lower case, run together.
    Other(String),
}

/// Which chain of the body a part belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Region {
    /// Hips, spine and chest.
    Spine,
    /// Neck and head.
    Neck,
    /// Clavicle to hand.
    Arm,
    /// Thigh to toes.
    Leg,
    /// One finger (0 thumb ... 4 little, 5 all).
    Finger(u8),
    /// A tail.
    Tail,
    /// No chain.
    None,
}

impl Part {
    /// The chain this part belongs to.
    pub fn region(&self) -> Region {
        match self {
            Part::Hips | Part::Spine | Part::Chest | Part::TorsoJoint => Region::Spine,
            Part::Neck | Part::Head => Region::Neck,
            Part::Shoulder | Part::UpperArm | Part::LowerArm | Part::Hand | Part::ArmJoint => {
                Region::Arm
            }
            Part::UpperLeg | Part::LowerLeg | Part::Foot | Part::Toe | Part::LegJoint => {
                Region::Leg
            }
            Part::Finger(k) => Region::Finger(*k),
            Part::Tail => Region::Tail,
            Part::Root | Part::PelvisSide | Part::Other(_) => Region::None,
        }
    }

    /// Whether the name says which joint of its chain this is (not just a number).
    pub fn is_specific(&self) -> bool {
        !matches!(
            self,
            Part::TorsoJoint | Part::ArmJoint | Part::LegJoint | Part::Other(_)
        )
    }
}

/// A joint's name, read.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct JointName {
    /// Its side.
    pub side: Side,
    /// Its part.
    pub part: Part,
    /// The first number in the name (`Spine1`, `spine_02`, `leg_joint_R_3`), if any.
    pub index: Option<u32>,
    /// The name without its prefix, lower case, letters and digits only: two names that
    /// agree here name the same joint whatever else they say.
    pub plain: String,
}

/// Words that say nothing about the joint (prefixes of exporters and conventions).
const NOISE: [&str; 14] = [
    "b",
    "bip",
    "bip01",
    "def",
    "org",
    "mch",
    "mixamorig",
    "j",
    "jnt",
    "joint",
    "bone",
    "bn",
    "skeleton",
    "armature",
];

impl JointName {
    /// Reads `name`.
    pub fn parse(name: &str) -> Self {
        // A namespace or an armature's name before ':' or '|'.
        let name = name.rsplit([':', '|']).next().unwrap_or(name);
        let tokens = tokens(name);
        let plain: String = tokens.concat();
        let mut side = Side::Center;
        let mut index = None;
        let mut words = Vec::new();
        for t in &tokens {
            if t.chars().all(|c| c.is_ascii_digit()) {
                if index.is_none() {
                    index = t.parse().ok();
                }
            } else if t == "l" || t == "left" {
                side = Side::Left;
            } else if t == "r" || t == "right" {
                side = Side::Right;
            } else if !NOISE.contains(&t.as_str()) {
                words.push(t.as_str());
            }
        }
        let word = words.concat();
        let part = part_of(&word, side);
        Self {
            side,
            part,
            index,
            plain,
        }
    }
}

/// The name cut into lower-case words: at separators, at a lower-to-upper case change,
/// and between letters and digits (`LeftUpLeg01` is `left`, `up`, `leg`, `01`).
fn tokens(name: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut current = String::new();
    let mut last: Option<char> = None;
    for c in name.chars() {
        if !c.is_ascii_alphanumeric() {
            if !current.is_empty() {
                out.push(std::mem::take(&mut current));
            }
            last = None;
            continue;
        }
        if let Some(p) = last {
            let case_break = p.is_ascii_lowercase() && c.is_ascii_uppercase();
            let digit_break = p.is_ascii_digit() != c.is_ascii_digit();
            if (case_break || digit_break) && !current.is_empty() {
                out.push(std::mem::take(&mut current));
            }
        }
        current.push(c.to_ascii_lowercase());
        last = Some(c);
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

/// The part a name's words (run together) say, with its side.
fn part_of(word: &str, side: Side) -> Part {
    const FINGERS: [(&str, u8); 7] = [
        ("thumb", 0),
        ("index", 1),
        ("middle", 2),
        ("ring", 3),
        ("pinky", 4),
        ("little", 4),
        ("finger", 5),
    ];
    if let Some(&(_, k)) = FINGERS.iter().find(|(f, _)| word.contains(f)) {
        return Part::Finger(k);
    }
    match word {
        "root" => Part::Root,
        "hips" | "pelvis" => Part::Hips,
        "hip" if side == Side::Center => Part::Hips,
        "hip" => Part::PelvisSide,
        "spine" | "abdomen" | "belly" | "waist" => Part::Spine,
        "chest" | "upperchest" | "thorax" | "ribcage" => Part::Chest,
        "torso" => Part::TorsoJoint,
        "head" => Part::Head,
        "clavicle" | "shoulder" | "collar" | "collarbone" => Part::Shoulder,
        "upperarm" | "uparm" | "humerus" => Part::UpperArm,
        "forearm" | "lowerarm" | "elbow" | "radius" => Part::LowerArm,
        "hand" | "wrist" | "palm" => Part::Hand,
        "arm" => Part::ArmJoint,
        "upleg" | "thigh" | "upperleg" | "femur" => Part::UpperLeg,
        "shin" | "calf" | "lowerleg" | "knee" | "crus" | "tibia" => Part::LowerLeg,
        "foot" | "ankle" => Part::Foot,
        "toe" | "toes" | "toebase" | "ball" => Part::Toe,
        "leg" => Part::LegJoint,
        "tail" => Part::Tail,
        _ if word.starts_with("spine") => Part::Spine,
        _ if word.starts_with("neck") => Part::Neck,
        _ if word.starts_with("head") => Part::Head,
        _ if word.starts_with("tail") => Part::Tail,
        _ => Part::Other(word.to_owned()),
    }
}

/// The specific parts of a chain named by numbers only, by how many joints it has:
/// `None` where there is no usual reading.
pub(super) fn numbered_chain(region: Region, count: usize) -> Option<Vec<Part>> {
    use Part::*;
    let parts = match (region, count) {
        (Region::Arm, 3) => vec![UpperArm, LowerArm, Hand],
        (Region::Arm, 4) => vec![Shoulder, UpperArm, LowerArm, Hand],
        (Region::Leg, 3) => vec![UpperLeg, LowerLeg, Foot],
        (Region::Leg, 4) => vec![UpperLeg, LowerLeg, Foot, Toe],
        (Region::Spine, n) if n >= 2 => {
            let mut p = vec![Hips];
            p.extend(std::iter::repeat_n(Spine, n - 2));
            p.push(Chest);
            p
        }
        _ => return None,
    };
    Some(parts)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(name: &str) -> (Side, Part, Option<u32>) {
        let n = JointName::parse(name);
        (n.side, n.part, n.index)
    }

    #[test]
    fn conventions_read_alike() {
        use Part::*;
        use Side::*;
        for (name, want) in [
            ("mixamorig:LeftUpLeg", (Left, UpperLeg, None)),
            ("thigh_l", (Left, UpperLeg, None)),
            ("thigh.L", (Left, UpperLeg, None)),
            ("J_Bip_L_UpperLeg", (Left, UpperLeg, None)),
            ("RightLeg", (Right, LegJoint, None)),
            ("calf_r", (Right, LowerLeg, None)),
            ("shin_r", (Right, LowerLeg, None)),
            ("mixamorig:Spine1", (Center, Spine, Some(1))),
            ("spine_01", (Center, Spine, Some(1))),
            ("Armature|Hips", (Center, Hips, None)),
            ("pelvis", (Center, Hips, None)),
            ("hip_l", (Left, PelvisSide, None)),
            ("clavicle_l", (Left, Shoulder, None)),
            ("LeftShoulder", (Left, Shoulder, None)),
            ("upper_arm_l", (Left, UpperArm, None)),
            ("mixamorig:LeftForeArm", (Left, LowerArm, None)),
            ("lowerarm_r", (Right, LowerArm, None)),
            ("LeftHandIndex2", (Left, Finger(1), Some(2))),
            ("leg_joint_R_3", (Right, LegJoint, Some(3))),
            ("Skeleton_arm_joint_L__4_", (Left, ArmJoint, Some(4))),
            ("Skeleton_torso_joint_1", (Center, TorsoJoint, Some(1))),
            ("b_LeftFoot01_017", (Left, Foot, Some(1))),
            ("b_Hip_01", (Center, Hips, Some(1))),
            ("ToeBase_L", (Left, Toe, None)),
            ("neck_01", (Center, Neck, Some(1))),
            ("Head", (Center, Head, None)),
        ] {
            assert_eq!(read(name), want, "{name}");
        }
        assert_eq!(
            JointName::parse("mixamorig:LeftArm").plain,
            JointName::parse("Left_Arm").plain
        );
    }
}
