//! How close each joint came to its limits: per joint, the share of cycles it spent within
//! [`NEAR_LIMIT_RAD`] of a limit and the smallest margin it had. A joint at its limit takes a
//! degree of freedom out of the hand without the controller's kinematics being told, so these
//! are the figures that say whether an episode had room to move.

use inhand_frames::JOINTS;
use inhand_model::hand::JOINT_NAMES;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A joint this close to a limit (rad) counts as at it.
pub const NEAR_LIMIT_RAD: f64 = 0.02;

/// One joint's figures, as `summary.json` names them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointMargin {
    /// The share of the recorded cycles the joint spent within [`NEAR_LIMIT_RAD`] of a limit.
    pub share_within_0_02_rad: f64,
    /// The smallest distance to either limit over the episode (rad; negative: past it).
    pub min_margin_rad: f64,
}

/// Every joint's figures, by joint name (`THJ5` … `RFJ1`).
pub type JointMargins = BTreeMap<String, JointMargin>;

/// The joint a run came closest to a limit with: the largest share near a limit, then the
/// smallest margin. None for an empty table.
pub fn worst_joint(margins: &JointMargins) -> Option<(&str, JointMargin)> {
    margins
        .iter()
        .max_by(|(_, a), (_, b)| {
            a.share_within_0_02_rad
                .total_cmp(&b.share_within_0_02_rad)
                .then(b.min_margin_rad.total_cmp(&a.min_margin_rad))
        })
        .map(|(name, m)| (name.as_str(), *m))
}

/// Accumulates the margins of one episode's measured joint angles.
#[derive(Debug, Clone)]
pub struct MarginTally {
    limits: [(f64, f64); JOINTS],
    near: [u64; JOINTS],
    min: [f64; JOINTS],
    cycles: u64,
}

impl MarginTally {
    /// A tally against `limits` (lower, upper) in frame order.
    pub fn new(limits: [(f64, f64); JOINTS]) -> Self {
        Self { limits, near: [0; JOINTS], min: [f64::INFINITY; JOINTS], cycles: 0 }
    }

    /// Each joint's distance to its nearer limit at `angles` (negative past it).
    fn margins(&self, angles: &[f64; JOINTS]) -> [f64; JOINTS] {
        std::array::from_fn(|j| {
            let (lo, hi) = self.limits[j];
            (angles[j] - lo).min(hi - angles[j])
        })
    }

    /// Adds one cycle's measured angles and returns their margins; a non-finite angle (a
    /// corrupt frame) is not counted (None).
    pub fn add(&mut self, angles: &[f64; JOINTS]) -> Option<[f64; JOINTS]> {
        if !angles.iter().all(|a| a.is_finite()) {
            return None;
        }
        self.cycles += 1;
        let margins = self.margins(angles);
        for (j, &margin) in margins.iter().enumerate() {
            self.near[j] += u64::from(margin < NEAR_LIMIT_RAD);
            self.min[j] = self.min[j].min(margin);
        }
        Some(margins)
    }

    /// The figures so far (empty before the first cycle).
    pub fn margins_by_joint(&self) -> JointMargins {
        if self.cycles == 0 {
            return JointMargins::new();
        }
        (0..JOINTS)
            .map(|j| {
                let margin = JointMargin {
                    share_within_0_02_rad: self.near[j] as f64 / self.cycles as f64,
                    min_margin_rad: self.min[j],
                };
                (JOINT_NAMES[j].to_string(), margin)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> [(f64, f64); JOINTS] {
        [(0.0, 1.0); JOINTS]
    }

    #[test]
    fn the_share_counts_cycles_near_either_limit_and_the_minimum_goes_negative_past_one() {
        let mut tally = MarginTally::new(limits());
        let mut angles = [0.5; JOINTS];
        tally.add(&angles);
        angles[1] = 0.01; // within 0.02 of the lower limit
        tally.add(&angles);
        angles[1] = 0.995; // near the upper
        tally.add(&angles);
        angles[1] = -0.004; // past the lower
        tally.add(&angles);
        let margins = tally.margins_by_joint();
        let thj4 = margins["THJ4"];
        assert_eq!(thj4.share_within_0_02_rad, 0.75);
        assert!((thj4.min_margin_rad + 0.004).abs() < 1e-12);
        assert_eq!(margins["THJ5"], JointMargin { share_within_0_02_rad: 0.0, min_margin_rad: 0.5 });
        assert_eq!(worst_joint(&margins).map(|(n, _)| n), Some("THJ4"));
    }

    #[test]
    fn a_corrupt_cycle_is_not_counted_and_an_empty_tally_has_no_figures() {
        let mut tally = MarginTally::new(limits());
        assert!(tally.margins_by_joint().is_empty());
        let mut angles = [0.5; JOINTS];
        angles[0] = f64::NAN;
        tally.add(&angles);
        assert!(tally.margins_by_joint().is_empty());
    }

    #[test]
    fn ties_in_share_go_to_the_smaller_margin() {
        let mut tally = MarginTally::new(limits());
        let mut angles = [0.5; JOINTS];
        angles[3] = 0.3;
        angles[7] = 0.2;
        tally.add(&angles);
        assert_eq!(worst_joint(&tally.margins_by_joint()).map(|(n, _)| n), Some("FFJ2"));
    }
}
