//! Readings delivered late: what is sent in cycle k was measured in cycle k − L (the first
//! reading stands in for the cycles before it).

use std::collections::VecDeque;

#[derive(Debug, Clone)]
pub struct Delay<T> {
    cycles: usize,
    queue: VecDeque<T>,
}

impl<T: Copy> Delay<T> {
    pub fn new(cycles: usize) -> Self {
        Self { cycles, queue: VecDeque::with_capacity(cycles + 1) }
    }

    /// Takes this cycle's reading, gives the one of `cycles` cycles ago.
    pub fn push(&mut self, reading: T) -> T {
        if self.cycles == 0 {
            return reading;
        }
        if self.queue.is_empty() {
            self.queue.extend(std::iter::repeat_n(reading, self.cycles));
        }
        self.queue.push_back(reading);
        self.queue.pop_front().expect("the queue holds `cycles` + 1 readings")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_delay_is_exact() {
        let mut d = Delay::new(3);
        let out: Vec<u32> = (10..20).map(|k| d.push(k)).collect();
        assert_eq!(out, [10, 10, 10, 10, 11, 12, 13, 14, 15, 16]);
        let mut none = Delay::new(0);
        assert_eq!(none.push(5), 5);
    }
}
