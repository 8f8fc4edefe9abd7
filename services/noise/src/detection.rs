//! Contact detection as a tactile sensor decides it: a contact is reported once the force
//! reading rises above a threshold and kept until it falls below threshold − hysteresis.

#[derive(Debug, Clone, Copy, Default)]
pub struct Detector {
    in_contact: bool,
}

impl Detector {
    pub fn update(&mut self, force_n: f64, threshold_n: f64, hysteresis_n: f64) -> bool {
        self.in_contact = if self.in_contact { force_n >= threshold_n - hysteresis_n } else { force_n > threshold_n };
        self.in_contact
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flag_follows_the_threshold_with_hysteresis() {
        let mut d = Detector::default();
        let forces = [0.0, 0.09, 0.11, 0.08, 0.06, 0.049, 0.09, 0.101, 0.2];
        let flags: Vec<bool> = forces.iter().map(|f| d.update(*f, 0.1, 0.05)).collect();
        assert_eq!(flags, [false, false, true, true, true, false, false, true, true]);
    }
}
