//! Generated vs real on what a viewer sees ([`super::MotionMetrics`], skating, penetration, the
//! two-sample test), each side as a spread over its walks, and the acceptance bounds.

use super::WalkMetrics;
use super::motion::rom_spread;
use crate::mocap::{MotionLayout, Segment, Skeleton};
use serde::{Deserialize, Serialize};

/// A generated measure may reach this multiple of the real walks' largest value.
pub const SPEED_BOUND: f64 = 1.2;
/// Skating may reach this multiple of the real walks' mean.
pub const SKATE_BOUND: f64 = 1.5;
/// Range of motion must stay within this many real standard deviations.
pub const ROM_BOUND_SD: f64 = 2.0;
/// The two-sample nearest-neighbour accuracy aimed at.
pub const TWO_SAMPLE_AIM: f64 = 0.65;
/// Smallest standard deviation of a per-cycle range of motion (°), for joints that barely move.
pub const ROM_SD_FLOOR_DEG: f64 = 1.0;

/// Smallest, median and largest of a measure over walks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Smallest.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (NaN when empty).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Spread {
        let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Spread {
                min: f64::NAN,
                median: f64::NAN,
                max: f64::NAN,
            };
        }
        v.sort_by(f64::total_cmp);
        Spread {
            min: v[0],
            median: v[v.len() / 2],
            max: v[v.len() - 1],
        }
    }
}

/// One measure, real and generated.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    /// Over the real walks.
    pub real: Spread,
    /// Over the generated walks.
    pub generated: Spread,
}

impl Paired {
    fn of(
        real: &[WalkMetrics],
        generated: &[WalkMetrics],
        f: impl Fn(&WalkMetrics) -> f64,
    ) -> Self {
        Paired {
            real: Spread::of(real.iter().map(&f)),
            generated: Spread::of(generated.iter().map(&f)),
        }
    }

    /// Whether the generated largest value is at most `bound` times the real largest.
    pub fn max_within(&self, bound: f64) -> bool {
        self.generated.max <= bound * self.real.max
    }
}

/// The joint-angle dof whose generated range of motion is furthest from the real cycles.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RomOutlier {
    /// Bone and dof, e.g. `rfemur rx`.
    pub dof: String,
    /// Generated mean per-cycle range (°).
    pub generated_deg: f64,
    /// Real mean per-cycle range (°) and its standard deviation over real cycles.
    pub real_deg: (f64, f64),
    /// `(generated − real) / sd`.
    pub z: f64,
}

/// Everything generated vs real on the viewer's measures, for one subject.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ViewerComparison {
    /// Per watched joint: 99th percentile speed (m/s).
    pub joint_p99_m_s: Vec<(String, Paired)>,
    /// Per watched joint: peak speed (m/s).
    pub joint_peak_m_s: Vec<(String, Paired)>,
    /// Root horizontal speed: mean, min, max, coefficient of variation.
    pub root_mean_m_s: Paired,
    /// Slowest root speed.
    pub root_min_m_s: Paired,
    /// Fastest root speed.
    pub root_max_m_s: Paired,
    /// Root speed coefficient of variation.
    pub root_cv: Paired,
    /// Largest per-frame joint displacement (m).
    pub max_step_m: Paired,
    /// Largest ratio over joint angles of generated to real peak angular speed, and its dof.
    pub angular_peak_ratio: (String, f64),
    /// Largest ratio over joint angles of generated to real 99th percentile angular speed.
    pub angular_p99_ratio: (String, f64),
    /// Contact skating fraction (height < 5 cm, 5-frame speed > 0.5 m/s).
    pub skate_fraction: Paired,
    /// Deepest penetration below the real ground (m).
    pub penetration_max_m: Paired,
    /// Mean height of the lowest foot point (m).
    pub floating_mean_m: Paired,
    /// Dofs whose walk-mean range of motion is beyond [`ROM_BOUND_SD`]: the most over the real
    /// walks (each against all real cycles) and over the generated walks.
    pub rom_dofs_outside: (usize, usize),
    /// The generated dof furthest from the real cycles.
    pub rom_worst: RomOutlier,
    /// Nearest-neighbour two-sample accuracy (0.5 = indistinguishable).
    pub two_sample_accuracy: Option<f64>,
}

/// One acceptance check and whether it holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// What is checked.
    pub name: String,
    /// Whether it holds.
    pub met: bool,
}

fn dof_name(skeleton: &Skeleton, layout: &MotionLayout, channel: usize) -> String {
    for s in &layout.segments {
        if channel >= s.offset && channel < s.offset + s.dofs.len() {
            let segment = match s.segment {
                Segment::Root => "root".to_string(),
                Segment::Bone(b) => skeleton.bones.get(b).map_or("?".into(), |b| b.name.clone()),
            };
            return format!("{segment} {}", s.dofs[channel - s.offset]);
        }
    }
    format!("channel {channel}")
}

fn walk_mean_rom(walk: &WalkMetrics) -> Option<Vec<f64>> {
    let cycles = &walk.motion.cycle_rom_deg;
    let width = cycles.first()?.len();
    Some(
        (0..width)
            .map(|c| cycles.iter().map(|r| r[c]).sum::<f64>() / cycles.len() as f64)
            .collect(),
    )
}

impl ViewerComparison {
    /// Compares `generated` with `real` (metrics of one subject's walks) and records the
    /// two-sample accuracy measured separately.
    pub fn new(
        skeleton: &Skeleton,
        real: &[WalkMetrics],
        generated: &[WalkMetrics],
        two_sample_accuracy: Option<f64>,
    ) -> ViewerComparison {
        let layout = MotionLayout::for_skeleton(skeleton);
        let joints: Vec<String> = real
            .first()
            .map(|w| {
                w.motion
                    .joint_speeds
                    .iter()
                    .map(|j| j.joint.clone())
                    .collect()
            })
            .unwrap_or_default();
        let per_joint = |f: fn(&super::JointSpeed) -> f64| -> Vec<(String, Paired)> {
            joints
                .iter()
                .enumerate()
                .map(|(k, name)| {
                    let pick = |w: &WalkMetrics| w.motion.joint_speeds.get(k).map_or(f64::NAN, f);
                    (name.clone(), Paired::of(real, generated, pick))
                })
                .collect()
        };
        let angular_ratio = |f: fn(&super::AngularSpeed) -> f64| -> (String, f64) {
            let Some(first) = real.first() else {
                return (String::new(), f64::NAN);
            };
            let mut worst = (String::new(), 0.0);
            for (k, a) in first.motion.angular_speeds.iter().enumerate() {
                let side = |walks: &[WalkMetrics]| {
                    walks
                        .iter()
                        .filter_map(|w| w.motion.angular_speeds.get(k).map(f))
                        .fold(0.0, f64::max)
                };
                let ratio = side(generated) / side(real).max(1.0);
                if ratio > worst.1 {
                    worst = (dof_name(skeleton, &layout, a.channel), ratio);
                }
            }
            worst
        };
        let real_cycles: Vec<Vec<f64>> = real
            .iter()
            .flat_map(|w| w.motion.cycle_rom_deg.iter().cloned())
            .collect();
        let spread = rom_spread(&real_cycles, ROM_SD_FLOOR_DEG);
        let channels: Vec<usize> = real
            .first()
            .map(|w| w.motion.angular_speeds.iter().map(|a| a.channel).collect())
            .unwrap_or_default();
        let z_of = |rom: &[f64]| -> Vec<f64> {
            rom.iter()
                .zip(&spread)
                .map(|(v, (m, sd))| (v - m) / sd)
                .collect()
        };
        let outside = |walks: &[WalkMetrics]| {
            walks
                .iter()
                .filter_map(walk_mean_rom)
                .map(|rom| z_of(&rom).iter().filter(|z| z.abs() > ROM_BOUND_SD).count())
                .max()
                .unwrap_or(0)
        };
        let mut rom_worst = RomOutlier::default();
        for rom in generated.iter().filter_map(walk_mean_rom) {
            for (k, z) in z_of(&rom).into_iter().enumerate() {
                if z.abs() > rom_worst.z.abs() {
                    rom_worst = RomOutlier {
                        dof: channels
                            .get(k)
                            .map_or(String::new(), |&c| dof_name(skeleton, &layout, c)),
                        generated_deg: rom[k],
                        real_deg: spread[k],
                        z,
                    };
                }
            }
        }
        ViewerComparison {
            joint_p99_m_s: per_joint(|j| j.p99_m_s),
            joint_peak_m_s: per_joint(|j| j.peak_m_s),
            root_mean_m_s: Paired::of(real, generated, |w| w.motion.root_speed.mean_m_s),
            root_min_m_s: Paired::of(real, generated, |w| w.motion.root_speed.min_m_s),
            root_max_m_s: Paired::of(real, generated, |w| w.motion.root_speed.max_m_s),
            root_cv: Paired::of(real, generated, |w| w.motion.root_speed.cv),
            max_step_m: Paired::of(real, generated, |w| w.motion.max_step_m),
            angular_peak_ratio: angular_ratio(|a| a.peak_deg_s),
            angular_p99_ratio: angular_ratio(|a| a.p99_deg_s),
            skate_fraction: Paired::of(real, generated, |w| w.contact.skate_fraction),
            penetration_max_m: Paired::of(real, generated, |w| w.contact.penetration_max_m),
            floating_mean_m: Paired::of(real, generated, |w| w.contact.floating_mean_m),
            rom_dofs_outside: (outside(real), outside(generated)),
            rom_worst,
            two_sample_accuracy,
        }
    }

    /// The acceptance checks: toe speeds, root speed and per-frame displacement within
    /// [`SPEED_BOUND`] of the real maximum; skating within [`SKATE_BOUND`] of the real mean;
    /// penetration no deeper than real; every dof's range of motion within [`ROM_BOUND_SD`];
    /// two-sample accuracy at most [`TWO_SAMPLE_AIM`].
    pub fn checks(&self) -> Vec<Check> {
        let toes = |list: &[(String, Paired)]| {
            list.iter()
                .filter(|(j, _)| j.ends_with("toe"))
                .all(|(_, p)| p.max_within(SPEED_BOUND))
        };
        let real_skate = self.skate_fraction.real.median.max(1e-9);
        let checks = [
            ("toe peak speed ≤ 1.2x real", toes(&self.joint_peak_m_s)),
            ("toe p99 speed ≤ 1.2x real", toes(&self.joint_p99_m_s)),
            (
                "root speed max ≤ 1.2x real",
                self.root_max_m_s.max_within(SPEED_BOUND),
            ),
            (
                "per-frame step ≤ 1.2x real",
                self.max_step_m.max_within(SPEED_BOUND),
            ),
            (
                "skating ≤ 1.5x real",
                self.skate_fraction.generated.median <= SKATE_BOUND * real_skate,
            ),
            (
                "penetration ≤ real",
                self.penetration_max_m.generated.max <= self.penetration_max_m.real.max,
            ),
            ("ROM within 2 SD", self.rom_dofs_outside.1 == 0),
            (
                "two-sample ≤ 0.65",
                self.two_sample_accuracy
                    .is_some_and(|a| a <= TWO_SAMPLE_AIM),
            ),
        ];
        checks
            .into_iter()
            .map(|(name, met)| Check {
                name: name.into(),
                met,
            })
            .collect()
    }
}
