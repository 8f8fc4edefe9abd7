//! The studies: the paper's experiments and inhand's own, each a batch of launched episodes
//! with its statistics and figures — the sweeps (`sweep`), the ablation and its factorial
//! (`ablate`), the report (`report`), the engines' cross-validation (`crossval`), the object
//! benchmark (`objects`), shards and their merge (`shard`), the settings every study shares
//! (`settings`), the paper's figures and rate formula (`paper`, `rate`), and the replay of a
//! recorded episode (`replay`).

pub mod ablate;
pub mod crossval;
pub mod objects;
pub mod paper;
pub mod rate;
pub mod replay;
pub mod report;
pub mod settings;
pub mod shard;
pub mod sweep;

/// A run's worst joint as the study tables print it: its name, the share of cycles it spent
/// within 0.02 rad of a limit and its smallest margin ("-" without margins).
pub fn worst_joint_text(margins: &inhand_recorder::JointMargins) -> String {
    match inhand_recorder::worst_joint(margins) {
        Some((name, m)) => format!("{name} {:.0} %, {:.3} rad", m.share_within_0_02_rad * 100.0, m.min_margin_rad),
        None => "-".to_string(),
    }
}
