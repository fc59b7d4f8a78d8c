//! Generation end to end on real walks: a small model of subject 07, both generators, formats and seeds.

mod common;

use gaitkeeper::features::extract_features;
use gaitkeeper::generation::metrics::{Reference, WalkFrames, contact_metrics, evaluate};
use gaitkeeper::generation::{
    GaitStyle, GenerateOptions, GenerationInput, Leg, Legs, Method, generate,
};
use gaitkeeper::mocap::bvh::{parse_bvh_str, write_bvh};
use gaitkeeper::mocap::{
    Dof, Kinematics, MotionLayout, Segment, Skeleton, parse_amc_str, segment_bone, write_amc,
};
use gaitkeeper::model::{SubjectModel, TrainConfig, TrainingWalk, train_subject};
use nalgebra::DMatrix;
use std::sync::OnceLock;

struct Trained {
    skeleton: Skeleton,
    model: SubjectModel,
    style: GaitStyle,
}

fn trained() -> &'static Trained {
    static TRAINED: OnceLock<Trained> = OnceLock::new();
    TRAINED.get_or_init(|| {
        let skeleton = common::skeleton("07");
        let motions: Vec<_> = ["01", "02", "03"]
            .iter()
            .map(|t| common::motion("07", t).1)
            .collect();
        let walks: Vec<TrainingWalk<'_>> = motions
            .iter()
            .map(|motion| TrainingWalk {
                name: "07",
                skeleton: &skeleton,
                motion,
            })
            .collect();
        let config = TrainConfig {
            restarts: 1,
            max_iter: 30,
            ..TrainConfig::default()
        };
        let model = train_subject("07", &walks, &config).unwrap();
        let raw: Vec<DMatrix<f64>> = motions
            .iter()
            .map(|m| extract_features(m, &model.layout).unwrap())
            .collect();
        let style_walks: Vec<_> = motions
            .iter()
            .zip(&raw)
            .map(|(m, x)| (&skeleton, m, x))
            .collect();
        let style = GaitStyle::learn(
            &model.hmm,
            &model.normalisation,
            &model.layout,
            &style_walks,
        )
        .unwrap();
        Trained {
            skeleton,
            model,
            style,
        }
    })
}

fn input(t: &Trained) -> GenerationInput<'_> {
    GenerationInput {
        hmm: &t.model.hmm,
        normalisation: &t.model.normalisation,
        layout: &t.model.layout,
        style: &t.style,
        skeleton: &t.skeleton,
    }
}

#[test]
fn same_seed_same_walk_different_seed_different_walk() {
    let t = trained();
    let a: Vec<Vec<f64>> = generate(input(t), &GenerateOptions::new(2, 7, Method::Default))
        .unwrap()
        .collect();
    let b: Vec<Vec<f64>> = generate(input(t), &GenerateOptions::new(2, 7, Method::Default))
        .unwrap()
        .collect();
    let c: Vec<Vec<f64>> = generate(input(t), &GenerateOptions::new(2, 8, Method::Default))
        .unwrap()
        .collect();
    assert_eq!(a, b);
    assert_ne!(a, c);
    let width = MotionLayout::for_skeleton(&t.skeleton).width();
    assert!(
        a.iter()
            .all(|f| f.len() == width && f.iter().all(|v| v.is_finite()))
    );
    // About 1 s per cycle for this subject.
    assert!((150..400).contains(&a.len()), "{} frames", a.len());
}

#[test]
fn generated_walks_write_as_amc_and_bvh_that_read_back() {
    let t = trained();
    for method in [Method::Default, Method::Paper] {
        let walk = generate(input(t), &GenerateOptions::new(2, 1, method)).unwrap();
        let motion = walk.into_motion().unwrap();
        let amc = String::from_utf8(write_amc(&motion, Vec::new()).unwrap()).unwrap();
        let back = parse_amc_str(&amc, &t.skeleton).unwrap();
        assert_eq!(back.values(), motion.values());
        let bvh = parse_bvh_str(
            &String::from_utf8(write_bvh(&t.skeleton, &motion, Vec::new()).unwrap()).unwrap(),
        )
        .unwrap();
        let kinematics = Kinematics::new(&t.skeleton, &motion.layout);
        for index in (0..motion.frames()).step_by(13) {
            let fk = kinematics
                .pose(motion.frame(index), motion.angle_unit)
                .positions;
            let pose = bvh.pose(index).unwrap();
            for (bone_index, bone) in t.skeleton.bones.iter().enumerate() {
                let joint = bvh.joint_index(&bone.name).unwrap();
                let start = bone.parent.map_or(0, |p| p + 1);
                assert!((pose.joints[joint] - fk[start]).norm() < 1e-6);
                if let Some(end) = pose.end_sites[joint] {
                    assert!((end - fk[bone_index + 1]).norm() < 1e-6);
                }
            }
        }
    }
}

#[test]
fn our_walk_loops_and_beats_the_paper_on_skating() {
    let t = trained();
    let real: Vec<WalkFrames> = ["01", "02", "03", "04"]
        .iter()
        .map(|trial| WalkFrames::from_motion(&t.skeleton, &common::motion("07", trial).1))
        .collect();
    let reference = Reference::from_real(&t.skeleton, &real).unwrap();
    let ours = generate(input(t), &GenerateOptions::new(3, 0, Method::Default)).unwrap();
    let rate = ours.frame_rate_hz;
    let ours = WalkFrames {
        frames: ours.collect(),
        frame_rate_hz: rate,
        level_floor: false,
    };
    let paper = generate(input(t), &GenerateOptions::new(3, 0, Method::Paper)).unwrap();
    let paper = WalkFrames {
        frames: paper.collect(),
        frame_rate_hz: rate,
        level_floor: false,
    };
    let ours = evaluate(&reference, &t.skeleton, &ours, true).unwrap();
    let paper = evaluate(&reference, &t.skeleton, &paper, true).unwrap();
    let seam = ours.seam.unwrap();
    assert!(
        seam.pose_jump_ratio < 2.0 && seam.velocity_jump_ratio < 2.0,
        "{seam:?}"
    );
    assert!(ours.contact.skate_fraction < paper.contact.skate_fraction);
    assert!(ours.contact.slide_cm_per_m < paper.contact.slide_cm_per_m);
    assert!(ours.cycles >= 2);
}

#[test]
fn a_sliding_foot_has_its_known_skate_and_slide() {
    // Rest pose, root gliding along x at 1 m/s: both feet are down and slide at 1 m/s.
    let skeleton = common::skeleton("07");
    let layout = MotionLayout::for_skeleton(&skeleton);
    let kinematics = Kinematics::new(&skeleton, &layout);
    let legs = Legs::find(&skeleton).unwrap();
    let fps = 120.0;
    let metres = skeleton.units.metres_per_unit();
    let frames: Vec<Vec<f64>> = (0..60)
        .map(|i| {
            let mut f = vec![0.0; layout.width()];
            f[0] = (i as f64 / fps) / metres;
            f
        })
        .collect();
    let positions: Vec<_> = frames
        .iter()
        .map(|f| {
            kinematics
                .pose(f, gaitkeeper::mocap::AngleUnit::Degrees)
                .positions
        })
        .collect();
    let ground = positions[0][legs.left.toe_joint]
        .y
        .min(positions[0][legs.left.ball_joint].y);
    let m = contact_metrics(&positions, &legs, ground, fps);
    assert_eq!(m.contact_frames, 120);
    assert!((m.skate_fraction - 1.0).abs() < 1e-12);
    // Both feet slide 1 m for every metre walked: 200 cm/m summed over the feet.
    assert!(
        (m.slide_cm_per_m - 200.0).abs() < 1e-6,
        "{}",
        m.slide_cm_per_m
    );
    assert!((m.double_support_share - 1.0).abs() < 1e-12);
    // Standing still: no skating, no slide.
    let still: Vec<_> = (0..60).map(|_| positions[0].clone()).collect();
    let m = contact_metrics(&still, &legs, ground, fps);
    assert_eq!(m.skate_fraction, 0.0);
    assert_eq!(m.slide_cm_per_m, 0.0);
}

/// Median absolute frame-to-frame change of `channel` (degrees).
fn median_step(frames: &[Vec<f64>], channel: usize) -> f64 {
    let mut steps: Vec<f64> = frames
        .windows(2)
        .map(|w| (w[1][channel] - w[0][channel]).abs())
        .collect();
    steps.sort_by(f64::total_cmp);
    steps[steps.len() / 2]
}

#[test]
fn hands_wobble_as_captured_and_smooth_leaves_only_that_out() {
    let t = trained();
    let walk = |smooth: bool| -> Vec<Vec<f64>> {
        let options = GenerateOptions {
            smooth,
            ..GenerateOptions::new(4, 3, Method::Default)
        };
        generate(input(t), &options).unwrap().collect()
    };
    let (captured, smooth) = (walk(false), walk(true));
    let layout = MotionLayout::for_skeleton(&t.skeleton);
    // Legs, spine, neck, head and root are the same: the jitter is drawn for them too, at zero,
    // so every other random step stays where it was; a wobbling leg would skate its planted foot
    // and a wobbling spine shake the head.
    let legs = Legs::find(&t.skeleton).unwrap();
    let trunk = [
        "lowerback",
        "upperback",
        "thorax",
        "lowerneck",
        "upperneck",
        "head",
    ];
    let still_bones: Vec<usize> = legs
        .both()
        .iter()
        .flat_map(Leg::bones)
        .chain(trunk.map(|bone| segment_bone(&t.skeleton, bone).unwrap()))
        .collect();
    let still: Vec<usize> = layout
        .segments
        .iter()
        .filter(|s| match s.segment {
            Segment::Root => true,
            Segment::Bone(b) => still_bones.contains(&b),
        })
        .flat_map(|s| s.offset..s.offset + s.dofs.len())
        .collect();
    assert_eq!(captured.len(), smooth.len());
    for (a, b) in captured.iter().zip(&smooth) {
        assert!(still.iter().all(|&c| a[c] == b[c]));
    }
    // The hands wobble from frame to frame about as much as in the training walks.
    let real = common::motion("07", "01").1;
    let real_frames: Vec<Vec<f64>> = real.iter_frames().map(<[f64]>::to_vec).collect();
    for bone in ["rhand", "lthumb"] {
        let b = segment_bone(&t.skeleton, bone).unwrap();
        let ours = layout.channel(Segment::Bone(b), Dof::Rx).unwrap();
        let theirs = real.layout.channel(Segment::Bone(b), Dof::Rx).unwrap();
        let (real_step, captured_step, smooth_step) = (
            median_step(&real_frames, theirs),
            median_step(&captured, ours),
            median_step(&smooth, ours),
        );
        assert!(
            (0.5 * real_step..2.0 * real_step).contains(&captured_step),
            "{bone}: {captured_step}° per frame against {real_step}° real"
        );
        assert!(
            smooth_step < 0.5 * real_step,
            "{bone} smooth: {smooth_step}° per frame against {real_step}° real"
        );
    }
}

/// Range of one channel over a walk, and its largest change from one frame to the next.
fn sweep_and_largest_step(frames: &[Vec<f64>], channel: usize) -> (f64, f64) {
    let values: Vec<f64> = frames.iter().map(|f| f[channel]).collect();
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let step = values
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max);
    (hi - lo, step)
}

#[test]
fn a_capture_glitch_does_not_twist_every_generated_thumb() {
    // 39's right thumb twist flips by about 180° in one frame, and back later, in four of its
    // seven walks (39_02, a training walk, among them) and sweeps 10-23° in the other three. Fitted
    // into the mean cycle, the flips twisted every generated thumb through over 100° a cycle.
    let model = common::train("39", &["01", "02", "03"], &TrainConfig::default());
    let skeleton = common::skeleton("39");
    let layout = MotionLayout::for_skeleton(&skeleton);
    let thumb = segment_bone(&skeleton, "rthumb").unwrap();
    let channel = layout.channel(Segment::Bone(thumb), Dof::Rz).unwrap();
    let clean_real: Vec<f64> = ["01", "02", "03", "04", "05", "06", "07"]
        .iter()
        .map(|t| {
            let motion = common::motion("39", t).1;
            let frames: Vec<Vec<f64>> = motion.iter_frames().map(<[f64]>::to_vec).collect();
            sweep_and_largest_step(&frames, channel)
        })
        .filter(|(_, step)| *step < 20.0)
        .map(|(sweep, _)| sweep)
        .collect();
    assert_eq!(clean_real.len(), 3, "{clean_real:?}");
    let widest = clean_real.iter().copied().fold(0.0, f64::max);
    let input = model.generation_input(&skeleton).unwrap();
    for seed in 0..3 {
        let frames: Vec<Vec<f64>> =
            generate(input, &GenerateOptions::new(4, seed, Method::Default))
                .unwrap()
                .collect();
        let (ours, _) = sweep_and_largest_step(&frames, channel);
        assert!(
            ours <= widest,
            "seed {seed}: rthumb rz sweeps {ours:.0}° against at most {widest:.0}° in the real \
             walks without a flip"
        );
    }
}
