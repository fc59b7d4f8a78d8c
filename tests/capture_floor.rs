//! The floor of a capture, fitted from the feet: subject 07's session climbs along the walk, the
//! others are level, and levelling 07's walks lets the metrics find the stances late in each walk.

mod common;

use gaitkeeper::generation::metrics::{Reference, WalkFrames, walk_poses};
use gaitkeeper::generation::{FloorTilt, Legs};
use gaitkeeper::mocap::{Kinematics, MotionLayout};

fn walks(subject: &str, trials: &[&str]) -> Vec<WalkFrames> {
    let skeleton = common::skeleton(subject);
    trials
        .iter()
        .map(|t| WalkFrames::from_motion(&skeleton, &common::motion(subject, t).1))
        .collect()
}

fn rises(subject: &str, trials: &[&str]) -> Vec<f64> {
    let skeleton = common::skeleton(subject);
    let legs = Legs::find(&skeleton).unwrap();
    let kinematics = Kinematics::new(&skeleton, &MotionLayout::for_skeleton(&skeleton));
    walks(subject, trials)
        .iter()
        .map(|walk| {
            let flat = WalkFrames {
                level_floor: false,
                ..walk.clone()
            };
            FloorTilt::fit(&walk_poses(&kinematics, &legs, &flat), &legs).rise()
        })
        .collect()
}

const SEVEN: [&str; 7] = ["01", "02", "03", "04", "05", "06", "07"];

#[test]
fn subject_07_climbs_and_subject_35_walks_on_the_level() {
    for rise in rises("07", &SEVEN) {
        assert!((0.01..0.03).contains(&rise), "07 rises {rise} m/m");
    }
    for rise in rises("35", &["01", "02", "05", "07", "08", "09", "10"]) {
        assert!(rise.abs() < 0.008, "35 rises {rise} m/m");
    }
}

#[test]
fn levelled_walks_show_the_stances_a_flat_ground_misses() {
    let skeleton = common::skeleton("07");
    let levelled = walks("07", &SEVEN);
    let flat: Vec<WalkFrames> = levelled
        .iter()
        .map(|w| WalkFrames {
            level_floor: false,
            ..w.clone()
        })
        .collect();
    let cycles = |walks: &[WalkFrames]| Reference::from_real(&skeleton, walks).unwrap().cycles;
    // On a flat ground the late stances of 07_01 and 07_02 sit above the contact height.
    assert!(cycles(&flat) < SEVEN.len(), "{}", cycles(&flat));
    assert!(cycles(&levelled) >= 10, "{}", cycles(&levelled));
}

#[test]
fn a_walk_on_the_spot_is_level() {
    let skeleton = common::skeleton("07");
    let legs = Legs::find(&skeleton).unwrap();
    let kinematics = Kinematics::new(&skeleton, &MotionLayout::for_skeleton(&skeleton));
    let walk = &walks("07", &["01"])[0];
    let still = WalkFrames {
        frames: vec![walk.frames[0].clone(); 200],
        ..walk.clone()
    };
    let poses = walk_poses(&kinematics, &legs, &still);
    assert_eq!(FloorTilt::fit(&poses, &legs), FloorTilt::LEVEL);
}
