//! Properties of the BVH reader: any motion the writer emits reads back as a rig that poses the
//! same joints (on the CMU ASF skeleton and on a BVH-read rig), and no mutation of a real BVH file,
//! nor any byte soup, makes the reader panic or name a line outside its input.

mod common;

use gaitkeeper::mocap::bvh::{BvhCapture, parse_bvh, write_bvh};
use gaitkeeper::mocap::{AngleUnit, Kinematics, Motion, MotionLayout, ReadOptions, Skeleton};
use proptest::prelude::*;
use std::sync::OnceLock;

fn asf_skeleton() -> &'static Skeleton {
    static SKELETON: OnceLock<Skeleton> = OnceLock::new();
    SKELETON.get_or_init(|| common::skeleton("07"))
}

fn bvh_rig() -> &'static BvhCapture {
    static RIG: OnceLock<BvhCapture> = OnceLock::new();
    RIG.get_or_init(|| common::bvh_capture("07", "01"))
}

/// The first 30 frame lines of 07_01.bvh and its header, as bytes.
fn real_bvh_head() -> &'static [u8] {
    static HEAD: OnceLock<Vec<u8>> = OnceLock::new();
    HEAD.get_or_init(|| {
        let file = std::fs::File::open(common::bvh_path("07", "01")).unwrap();
        let mut text = String::new();
        std::io::Read::read_to_string(
            &mut gaitkeeper::mocap::maybe_decompress(std::io::BufReader::new(file)).unwrap(),
            &mut text,
        )
        .unwrap();
        let lines: Vec<&str> = text.lines().take(187 + 30).collect();
        lines
            .join("\n")
            .replace("Frames: 317", "Frames: 30")
            .into_bytes()
    })
}

/// Writes `values` as BVH, reads the file back and returns the largest joint distance (m)
/// between the original and the re-read rig over all frames.
fn round_trip_error(skeleton: &Skeleton, values: Vec<f64>, rate: f64) -> Result<f64, String> {
    let layout = MotionLayout::for_skeleton(skeleton);
    let mut motion = Motion::from_values(layout, AngleUnit::Degrees, 1, values).unwrap();
    motion.frame_rate_hz = rate;
    let bytes = write_bvh(skeleton, &motion, Vec::new()).map_err(|e| e.to_string())?;
    let capture = parse_bvh(bytes.as_slice(), &ReadOptions::default())
        .map_err(|e| e.to_string())?
        .to_capture();
    if capture.motion.frames() != motion.frames() {
        return Err(format!("{} frames read back", capture.motion.frames()));
    }
    if (capture.motion.frame_rate_hz - rate).abs() > 1e-9 * rate {
        return Err(format!("frame rate {}", capture.motion.frame_rate_hz));
    }
    let original = Kinematics::new(skeleton, &motion.layout);
    let read = Kinematics::new(&capture.skeleton, &capture.motion.layout);
    let mut worst: f64 = 0.0;
    for index in 0..motion.frames() {
        let a = original.pose(motion.frame(index), motion.angle_unit);
        let b = read.pose(capture.motion.frame(index), capture.motion.angle_unit);
        for (bone_index, bone) in skeleton.bones.iter().enumerate() {
            let at = read
                .joint_names()
                .iter()
                .position(|n| n == &bone.name)
                .ok_or(format!("no joint {}", bone.name))?;
            worst = worst.max((a.positions[bone_index + 1] - b.positions[at]).norm());
        }
        worst = worst.max((a.positions[0] - b.positions[0]).norm());
    }
    Ok(worst)
}

/// Frames of random angles (±179°) and root positions for a layout of `width` values.
fn frames(width: usize) -> impl Strategy<Value = Vec<f64>> {
    (2usize..5).prop_flat_map(move |n| {
        prop::collection::vec(-179.0f64..179.0, n * width).prop_map(move |mut values| {
            for frame in values.chunks_mut(width) {
                // Root translation in file units: a few units around the origin.
                for v in &mut frame[..3] {
                    *v /= 20.0;
                }
            }
            values
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn written_asf_motions_read_back_to_the_same_pose(
        values in frames(MotionLayout::for_skeleton(asf_skeleton()).width()),
        rate in prop::sample::select(vec![30.0, 60.0, 100.0, 120.0, 240.0]),
    ) {
        let worst = round_trip_error(asf_skeleton(), values, rate).map_err(TestCaseError::fail)?;
        prop_assert!(worst < 1e-6, "largest difference {} m", worst);
    }

    #[test]
    fn written_bvh_rig_motions_read_back_to_the_same_pose(
        values in frames(bvh_rig().motion.layout.width()),
    ) {
        let worst = round_trip_error(&bvh_rig().skeleton, values, 120.0)
            .map_err(TestCaseError::fail)?;
        prop_assert!(worst < 1e-6, "largest difference {} m", worst);
    }

    #[test]
    fn mutated_real_bvh_never_panics(
        at in 0usize..100_000,
        byte in any::<u8>(),
        cut in prop::option::of(0usize..100_000),
    ) {
        let mut bytes = real_bvh_head().to_vec();
        let at = at % bytes.len();
        bytes[at] = byte;
        if let Some(cut) = cut {
            bytes.truncate(cut % bytes.len());
        }
        let lines = bytes.split(|&b| b == b'\n').count();
        for lenient in [false, true] {
            let options = ReadOptions::default().drop_incomplete_last_frame(lenient);
            match parse_bvh(bytes.as_slice(), &options) {
                Ok(bvh) => {
                    let capture = bvh.to_capture();
                    prop_assert!(capture.motion.values().iter().all(|v| v.is_finite()));
                }
                Err(error) => prop_assert!(error.line <= lines, "{:?}", error),
            }
        }
    }

    #[test]
    fn byte_soup_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..2000)) {
        let lines = bytes.split(|&b| b == b'\n').count();
        if let Err(error) = parse_bvh(bytes.as_slice(), &ReadOptions::default()) {
            prop_assert!(error.line <= lines, "{:?}", error);
        }
    }
}
