//! Identification rates from score tables: ranks, CMC, reciprocal rank, confusion, DIR at FAR.

use serde::{Deserialize, Serialize};

/// One probe's scores against every enrolled subject (higher = more alike).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProbeScores {
    /// The probe's name (e.g. a trial `07_04`).
    pub probe: String,
    /// Its true subject; `None` or a subject not in the gallery makes it a non-mated probe.
    pub truth: Option<String>,
    /// `(subject, score)` for every gallery subject.
    pub scores: Vec<(String, f64)>,
}

impl ProbeScores {
    /// The best-scoring subject and its score (first listed wins a tie).
    pub fn top(&self) -> Option<(&str, f64)> {
        self.scores.iter().fold(
            None,
            |best: Option<(&str, f64)>, (subject, score)| match best {
                Some((_, s)) if s >= *score => best,
                _ => Some((subject.as_str(), *score)),
            },
        )
    }

    /// Whether the true subject is enrolled in this gallery.
    pub fn is_mated(&self) -> bool {
        self.truth
            .as_ref()
            .is_some_and(|truth| self.scores.iter().any(|(s, _)| s == truth))
    }

    /// 1-based rank of the true subject, counting ties against it; `None` for non-mated probes.
    pub fn rank(&self) -> Option<usize> {
        let truth = self.truth.as_ref()?;
        let own = self.scores.iter().find(|(s, _)| s == truth)?.1;
        let ahead = self
            .scores
            .iter()
            .filter(|(s, score)| s != truth && (*score >= own || score.is_nan()))
            .count();
        Some(ahead + 1)
    }
}

/// Closed-set identification summary over mated probes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosedSet {
    /// Mated probes counted.
    pub probes: usize,
    /// Probes whose true subject ranked first.
    pub rank1: usize,
    /// `cmc[k]` = share of probes ranked within `k + 1`.
    pub cmc: Vec<f64>,
    /// Mean of 1 / rank.
    pub mean_reciprocal_rank: f64,
}

/// Ranks every mated probe.
pub fn closed_set(probes: &[ProbeScores]) -> ClosedSet {
    let ranks: Vec<usize> = probes.iter().filter_map(ProbeScores::rank).collect();
    let gallery = probes.iter().map(|p| p.scores.len()).max().unwrap_or(0);
    let count = ranks.len();
    let share = |k: usize| {
        if count == 0 {
            0.0
        } else {
            ranks.iter().filter(|&&r| r <= k).count() as f64 / count as f64
        }
    };
    ClosedSet {
        probes: count,
        rank1: ranks.iter().filter(|&&r| r == 1).count(),
        cmc: (1..=gallery).map(share).collect(),
        mean_reciprocal_rank: if count == 0 {
            0.0
        } else {
            ranks.iter().map(|&r| 1.0 / r as f64).sum::<f64>() / count as f64
        },
    }
}

/// Rows = true subjects, columns = predicted subjects then `unknown`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Confusion {
    /// Row labels.
    pub truths: Vec<String>,
    /// Column labels (the last is `unknown`).
    pub predictions: Vec<String>,
    /// Counts.
    pub counts: Vec<Vec<usize>>,
}

/// Tallies each probe's top subject, or `unknown` when its top score is below `threshold`.
pub fn confusion(probes: &[ProbeScores], subjects: &[String], threshold: Option<f64>) -> Confusion {
    let mut truths: Vec<String> = subjects.to_vec();
    for probe in probes {
        let truth = probe.truth.clone().unwrap_or_else(|| "none".into());
        if !truths.contains(&truth) {
            truths.push(truth);
        }
    }
    let mut predictions = subjects.to_vec();
    predictions.push("unknown".into());
    let mut counts = vec![vec![0; predictions.len()]; truths.len()];
    for probe in probes {
        let truth = probe.truth.clone().unwrap_or_else(|| "none".into());
        let row = truths.iter().position(|t| *t == truth).unwrap_or(0);
        let column = match probe.top() {
            Some((subject, score)) if threshold.is_none_or(|t| score >= t) => predictions
                .iter()
                .position(|p| p == subject)
                .unwrap_or(predictions.len() - 1),
            _ => predictions.len() - 1,
        };
        counts[row][column] += 1;
    }
    Confusion {
        truths,
        predictions,
        counts,
    }
}

/// Open-set detection and identification at one threshold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OpenSetPoint {
    /// The threshold on the top score.
    pub threshold: f64,
    /// Mated probes whose true subject is first and at or above the threshold.
    pub dir: f64,
    /// Non-mated probes whose top score is at or above the threshold (FPIR).
    pub far: f64,
}

/// Open-set results: counts and the DIR/FAR trade-off over every distinct threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpenSet {
    /// Mated probes.
    pub mated: usize,
    /// Non-mated probes.
    pub non_mated: usize,
    /// One point per candidate threshold, ascending.
    pub curve: Vec<OpenSetPoint>,
}

impl OpenSet {
    /// Evaluates DIR and FAR at every top score.
    pub fn from_probes(probes: &[ProbeScores]) -> OpenSet {
        let mated: Vec<&ProbeScores> = probes.iter().filter(|p| p.is_mated()).collect();
        let non_mated: Vec<&ProbeScores> = probes.iter().filter(|p| !p.is_mated()).collect();
        let mut thresholds: Vec<f64> = probes
            .iter()
            .filter_map(|p| p.top())
            .map(|(_, s)| s)
            .collect();
        thresholds.push(f64::INFINITY);
        thresholds.sort_by(f64::total_cmp);
        thresholds.dedup();
        let curve = thresholds
            .into_iter()
            .map(|threshold| open_set_point(&mated, &non_mated, threshold))
            .collect();
        OpenSet {
            mated: mated.len(),
            non_mated: non_mated.len(),
            curve,
        }
    }

    /// The best DIR among thresholds whose FAR is at most `far`.
    pub fn dir_at_far(&self, far: f64) -> f64 {
        self.curve
            .iter()
            .filter(|p| p.far <= far)
            .map(|p| p.dir)
            .fold(0.0, f64::max)
    }
}

/// DIR and FAR at one threshold.
pub fn open_set_point(
    mated: &[&ProbeScores],
    non_mated: &[&ProbeScores],
    threshold: f64,
) -> OpenSetPoint {
    let share = |count: usize, total: usize| {
        if total == 0 {
            0.0
        } else {
            count as f64 / total as f64
        }
    };
    let detected = mated
        .iter()
        .filter(|p| p.rank() == Some(1) && p.top().is_some_and(|(_, s)| s >= threshold))
        .count();
    let alarms = non_mated
        .iter()
        .filter(|p| p.top().is_some_and(|(_, s)| s >= threshold))
        .count();
    OpenSetPoint {
        threshold,
        dir: share(detected, mated.len()),
        far: share(alarms, non_mated.len()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn probe(truth: Option<&str>, scores: &[(&str, f64)]) -> ProbeScores {
        ProbeScores {
            probe: "p".into(),
            truth: truth.map(Into::into),
            scores: scores.iter().map(|(s, v)| (s.to_string(), *v)).collect(),
        }
    }

    #[test]
    fn ranks_count_ties_against_the_truth() {
        assert_eq!(probe(Some("a"), &[("a", 3.0), ("b", 1.0)]).rank(), Some(1));
        assert_eq!(
            probe(Some("a"), &[("a", 1.0), ("b", 3.0), ("c", 2.0)]).rank(),
            Some(3)
        );
        assert_eq!(probe(Some("a"), &[("a", 1.0), ("b", 1.0)]).rank(), Some(2));
        assert_eq!(probe(Some("z"), &[("a", 1.0)]).rank(), None);
    }

    #[test]
    fn cmc_and_mrr_by_hand() {
        let probes = vec![
            probe(Some("a"), &[("a", 3.0), ("b", 1.0), ("c", 0.0)]),
            probe(Some("b"), &[("a", 3.0), ("b", 2.0), ("c", 0.0)]),
            probe(Some("c"), &[("a", 3.0), ("b", 2.0), ("c", 1.0)]),
            probe(None, &[("a", 3.0), ("b", 2.0), ("c", 1.0)]),
        ];
        let result = closed_set(&probes);
        assert_eq!(result.probes, 3);
        assert_eq!(result.rank1, 1);
        assert_eq!(result.cmc, vec![1.0 / 3.0, 2.0 / 3.0, 1.0]);
        assert!((result.mean_reciprocal_rank - (1.0 + 0.5 + 1.0 / 3.0) / 3.0).abs() < 1e-12);
    }

    #[test]
    fn open_set_dir_and_far() {
        let probes = vec![
            probe(Some("a"), &[("a", 5.0), ("b", 1.0)]),
            probe(Some("b"), &[("a", 1.0), ("b", 2.0)]),
            probe(Some("x"), &[("a", 3.0), ("b", 0.0)]),
        ];
        let open = OpenSet::from_probes(&probes);
        assert_eq!((open.mated, open.non_mated), (2, 1));
        // Threshold 3: probe a detected (5 >= 3), probe b not (2 < 3); impostor top 3 alarms.
        let at3 = open.curve.iter().find(|p| p.threshold == 3.0).unwrap();
        assert_eq!((at3.dir, at3.far), (0.5, 1.0));
        // FAR 0 is reached above 3: only probe a (5) remains detected.
        assert_eq!(open.dir_at_far(0.0), 0.5);
        assert_eq!(open.dir_at_far(1.0), 1.0);
    }

    #[test]
    fn confusion_with_unknown_column() {
        let subjects = vec!["a".to_string(), "b".to_string()];
        let probes = vec![
            probe(Some("a"), &[("a", 5.0), ("b", 1.0)]),
            probe(Some("b"), &[("a", 3.0), ("b", 2.0)]),
            probe(Some("x"), &[("a", 0.5), ("b", 0.0)]),
        ];
        let c = confusion(&probes, &subjects, Some(1.0));
        assert_eq!(c.predictions, vec!["a", "b", "unknown"]);
        assert_eq!(c.counts, vec![vec![1, 0, 0], vec![1, 0, 0], vec![0, 0, 1]]);
    }
}
