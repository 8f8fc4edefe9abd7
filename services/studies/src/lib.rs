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
