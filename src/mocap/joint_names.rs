//! Joint names across rigs: which CMU ASF segment a bone of another skeleton plays.
//!
//! A bone read from BVH is named after the joint it starts at, so `LeftUpLeg` (Hahne's
//! MotionBuilder-friendly release, Mixamo, MotionBuilder) and `LeftHip` (Hahne's other release)
//! both reach from the hip to the knee: the ASF `lfemur`. Names compare without ASCII case and
//! without a namespace prefix such as `mixamorig:`. Aliases are tried in the order listed, so a
//! name that plays two parts in two rigs (`LeftShoulder`: the collar bone of MotionBuilder and
//! Mixamo, the upper arm of Hahne's `LeftCollar` release) is taken for the second part only when
//! the rig has no bone of the first.

use super::skeleton::Skeleton;

/// ASF segment, then the names other rigs give the bone that plays it, most specific first.
const ALIASES: &[(&str, &[&str])] = &[
    (
        "lfemur",
        &[
            "LeftUpLeg",
            "LeftHip",
            "LeftThigh",
            "L_Thigh",
            "LThigh",
            "LeftUpperLeg",
        ],
    ),
    (
        "rfemur",
        &[
            "RightUpLeg",
            "RightHip",
            "RightThigh",
            "R_Thigh",
            "RThigh",
            "RightUpperLeg",
        ],
    ),
    (
        "ltibia",
        &[
            "LeftLeg",
            "LeftKnee",
            "LeftShin",
            "L_Calf",
            "LShin",
            "LeftLowerLeg",
        ],
    ),
    (
        "rtibia",
        &[
            "RightLeg",
            "RightKnee",
            "RightShin",
            "R_Calf",
            "RShin",
            "RightLowerLeg",
        ],
    ),
    ("lfoot", &["LeftFoot", "LeftAnkle", "L_Foot", "LFoot"]),
    ("rfoot", &["RightFoot", "RightAnkle", "R_Foot", "RFoot"]),
    (
        "ltoes",
        &["LeftToeBase", "LeftToe", "LeftToes", "L_Toe0", "LToe"],
    ),
    (
        "rtoes",
        &["RightToeBase", "RightToe", "RightToes", "R_Toe0", "RToe"],
    ),
    ("lowerback", &["LowerBack", "Spine", "Abdomen", "Chest"]),
    ("lowerneck", &["Neck", "LowerNeck", "Neck1"]),
    ("head", &["Head"]),
    (
        "lclavicle",
        &["LeftCollar", "LeftClavicle", "L_Clavicle", "LeftShoulder"],
    ),
    (
        "rclavicle",
        &[
            "RightCollar",
            "RightClavicle",
            "R_Clavicle",
            "RightShoulder",
        ],
    ),
    (
        "lhumerus",
        &[
            "LeftArm",
            "LeftUpArm",
            "LeftUpperArm",
            "L_UpperArm",
            "LeftShoulder",
        ],
    ),
    (
        "rhumerus",
        &[
            "RightArm",
            "RightUpArm",
            "RightUpperArm",
            "R_UpperArm",
            "RightShoulder",
        ],
    ),
    (
        "lradius",
        &[
            "LeftForeArm",
            "LeftElbow",
            "LeftLowArm",
            "LeftLowerArm",
            "L_Forearm",
        ],
    ),
    (
        "rradius",
        &[
            "RightForeArm",
            "RightElbow",
            "RightLowArm",
            "RightLowerArm",
            "R_Forearm",
        ],
    ),
    ("lhand", &["LeftHand", "LeftWrist", "L_Hand"]),
    ("rhand", &["RightHand", "RightWrist", "R_Hand"]),
];

/// `name` without a `namespace:` prefix.
fn local_name(name: &str) -> &str {
    name.rsplit(':').next().unwrap_or(name)
}

/// The names other rigs give the bone that plays ASF `segment` (empty for unknown segments).
pub fn segment_aliases(segment: &str) -> &'static [&'static str] {
    ALIASES
        .iter()
        .find(|(s, _)| *s == segment)
        .map_or(&[], |(_, aliases)| aliases)
}

/// The bone of `skeleton` that plays the ASF segment `segment`: the bone of that name, else the
/// bone named by the first of its aliases the skeleton has.
pub fn segment_bone(skeleton: &Skeleton, segment: &str) -> Option<usize> {
    if let Some(index) = skeleton.bone_index(segment) {
        return Some(index);
    }
    segment_aliases(segment).iter().find_map(|alias| {
        skeleton
            .bones
            .iter()
            .position(|bone| alias.eq_ignore_ascii_case(local_name(&bone.name)))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn namespaces_and_case_do_not_matter() {
        assert_eq!(local_name("mixamorig:LeftUpLeg"), "LeftUpLeg");
        assert_eq!(local_name("LeftUpLeg"), "LeftUpLeg");
    }

    #[test]
    fn an_ambiguous_name_yields_to_the_specific_one() {
        let humerus = segment_aliases("lhumerus");
        let arm = humerus.iter().position(|a| *a == "LeftArm");
        let shoulder = humerus.iter().position(|a| *a == "LeftShoulder");
        assert!(arm < shoulder);
        assert!(segment_aliases("nothing").is_empty());
    }
}
