//! A sensor stream as a driver delivers it: sampled at its own rate, each sample arriving
//! its latency late, the last arrival held between arrivals.
//!
//! The rules, for a control cycle of `dt`: a stream at rate `r` takes a sample in cycle 0 and
//! in the first cycle at or after each later instant `n / r` (a rate at or above the cycle's,
//! or 0, samples every cycle). A sample taken in cycle `k` arrives in cycle
//! `k + ⌈latency / dt⌉`: a latency that is not a whole number of cycles is rounded up, since a
//! reading is never there before it is ready. Until the first sample arrives the stream has
//! nothing to give.

use std::collections::VecDeque;

/// Tolerance on the cycle arithmetic, so that 40 ms / 1 ms is 40 cycles, not 41.
const EPS: f64 = 1e-9;

#[derive(Debug, Clone)]
pub struct SampledStream<T> {
    /// Cycles per sample (1.0 for every cycle).
    period_cycles: f64,
    latency_cycles: u64,
    /// Samples taken, not yet arrived: (arrival cycle, sample time, value).
    in_flight: VecDeque<(u64, u64, T)>,
    /// The last sample that arrived, with its time.
    held: Option<(u64, T)>,
}

impl<T: Copy> SampledStream<T> {
    pub fn new(rate_hz: f64, latency_s: f64, dt_s: f64) -> Self {
        let period_cycles = if rate_hz <= 0.0 || rate_hz * dt_s >= 1.0 { 1.0 } else { 1.0 / (rate_hz * dt_s) };
        let latency_cycles = (latency_s / dt_s - EPS).ceil().max(0.0) as u64;
        Self { period_cycles, latency_cycles, in_flight: VecDeque::new(), held: None }
    }

    /// Whether cycle `k` takes a sample.
    pub fn samples_at(&self, k: u64) -> bool {
        if self.period_cycles == 1.0 || k == 0 {
            return true;
        }
        let index = |c: u64| ((c as f64) / self.period_cycles + EPS).floor();
        index(k) > index(k - 1)
    }

    /// Cycle `k`'s sample, taken at `time_ns`.
    pub fn push(&mut self, k: u64, time_ns: u64, value: T) {
        self.in_flight.push_back((k + self.latency_cycles, time_ns, value));
    }

    /// What the stream delivers in cycle `k`: the newest sample arrived by then and its time.
    pub fn deliver(&mut self, k: u64) -> Option<(u64, T)> {
        while let Some(&(arrival, time, value)) = self.in_flight.front() {
            if arrival > k {
                break;
            }
            self.held = Some((time, value));
            self.in_flight.pop_front();
        }
        self.held
    }

    /// What the stream delivers in cycle `k` and whether it has arrived: until the first
    /// sample arrives, the first one taken stands in (`false`). Cycle 0 must have pushed one.
    pub fn deliver_or_first(&mut self, k: u64) -> ((u64, T), bool) {
        match self.deliver(k) {
            Some(arrived) => (arrived, true),
            None => {
                let &(_, time, value) = self.in_flight.front().expect("cycle 0 takes a sample");
                ((time, value), false)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The stream's output, cycle by cycle, for the input `k` taken at time `k`.
    fn delivered(rate_hz: f64, latency_s: f64, cycles: u64) -> Vec<Option<u64>> {
        let mut stream = SampledStream::new(rate_hz, latency_s, 0.001);
        (0..cycles)
            .map(|k| {
                if stream.samples_at(k) {
                    stream.push(k, k, k);
                }
                stream.deliver(k).map(|(time, value)| {
                    assert_eq!(time, value, "a sample keeps its own time stamp");
                    value
                })
            })
            .collect()
    }

    #[test]
    fn every_cycle_without_latency_passes_through() {
        assert_eq!(delivered(0.0, 0.0, 5), [Some(0), Some(1), Some(2), Some(3), Some(4)]);
        assert_eq!(delivered(2000.0, 0.0, 3), [Some(0), Some(1), Some(2)]);
    }

    #[test]
    fn a_whole_latency_delays_every_sample_by_its_cycles() {
        let out = delivered(0.0, 0.003, 10);
        assert_eq!(out[..3], [None, None, None]);
        for k in 3..10 {
            assert_eq!(out[k as usize], Some(k - 3));
        }
    }

    #[test]
    fn a_rate_holds_each_sample_until_the_next() {
        // 100 Hz at 1 ms: samples in cycles 0, 10, 20 …, each held for ten cycles.
        let out = delivered(100.0, 0.0, 35);
        for k in 0..35u64 {
            assert_eq!(out[k as usize], Some(k / 10 * 10), "cycle {k}");
        }
    }

    #[test]
    fn a_rate_that_is_not_a_whole_number_of_cycles_samples_at_the_first_cycle_after_each_instant() {
        // 30 Hz: instants 0, 33.3, 66.7, 100 ms → cycles 0, 34, 67, 100.
        let stream: SampledStream<u64> = SampledStream::new(30.0, 0.0, 0.001);
        let taken: Vec<u64> = (0..120).filter(|&k| stream.samples_at(k)).collect();
        assert_eq!(taken, [0, 34, 67, 100]);
    }

    #[test]
    fn a_fractional_latency_is_rounded_up_and_combines_with_the_rate() {
        // 2.5 ms → 3 cycles; at 100 Hz the sample of cycle 10 arrives in cycle 13.
        let out = delivered(100.0, 0.0025, 30);
        assert_eq!(out[..3], [None, None, None]);
        assert_eq!(out[3..13], [Some(0); 10]);
        assert_eq!(out[13..23], [Some(10); 10]);
        // 40 ms is 40 cycles exactly, not 41.
        let out = delivered(0.0, 0.04, 45);
        assert_eq!((out[39], out[40]), (None, Some(0)));
    }
}
