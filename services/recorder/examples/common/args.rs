//! The log examples' arguments: `LOG [FROM] [TO] [EVERY]` (steps; defaults 0, the end, 10).

/// The log read from the first argument and the range of steps to print.
pub struct LogRange {
    pub log: inhand_recorder::LogContents,
    pub from: usize,
    pub to: usize,
    pub every: usize,
}

impl LogRange {
    pub fn from_args() -> Self {
        let args: Vec<String> = std::env::args().collect();
        let log = inhand_recorder::read_log(std::path::Path::new(&args[1])).unwrap();
        let arg = |k: usize, default: usize| args.get(k).map_or(default, |a| a.parse().unwrap());
        Self { log, from: arg(2, 0), to: arg(3, usize::MAX), every: arg(4, 10) }
    }

    /// Whether step `k` is one to print.
    pub fn shows(&self, k: usize) -> bool {
        k >= self.from && k < self.to && k.is_multiple_of(self.every)
    }
}
