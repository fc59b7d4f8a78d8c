//! Joint names across rigs: which CMU ASF segment a bone of another skeleton plays.
//!
//! A bone read from BVH is named after the joint it starts at, so `LeftUpLeg` (Hahne's
//! MotionBuilder-friendly release, Mixamo, MotionBuilder) and `LeftHip` (Hahne's other release)
//! both reach from the hip to the knee: the ASF `lfemur`. Names compare without ASCII case and
//! without a namespace prefix such as `mixamorig:`.

use super::skeleton::Skeleton;

/// ASF segment, then the names other rigs give the bone that plays it.
const ALIASES: &[(&str, &[&str])] = &[
    (
        "lfemur",
        &["LeftUpLeg", "LeftHip", "LeftThigh", "L_Thigh", "LThigh"],
    ),
    (
        "rfemur",
        &["RightUpLeg", "RightHip", "RightThigh", "R_Thigh", "RThigh"],
    ),
    (
        "ltibia",
        &["LeftLeg", "LeftKnee", "LeftShin", "L_Calf", "LShin"],
    ),
    (
        "rtibia",
        &["RightLeg", "RightKnee", "RightShin", "R_Calf", "RShin"],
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
];

/// `name` without a `namespace:` prefix.
fn local_name(name: &str) -> &str {
    name.rsplit(':').next().unwrap_or(name)
}

/// The bone of `skeleton` that plays the ASF segment `segment`: the bone of that name, else the
/// first bone whose name is a known alias of it.
pub fn segment_bone(skeleton: &Skeleton, segment: &str) -> Option<usize> {
    if let Some(index) = skeleton.bone_index(segment) {
        return Some(index);
    }
    let aliases = ALIASES.iter().find(|(s, _)| *s == segment)?.1;
    skeleton.bones.iter().position(|bone| {
        let name = local_name(&bone.name);
        aliases.iter().any(|alias| alias.eq_ignore_ascii_case(name))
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
}
