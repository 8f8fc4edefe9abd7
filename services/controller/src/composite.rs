//! Composite position+force controller (paper eq. 6), one per finger:
//! `u_i = k_P^p·Δp_i + k_stiff·(k_P^f·Δf_i + k_I^f·∫Δf_i)·f̂_i`.
//!
//! `u_i` is the motion of the fingertip in this cycle; the joint targets accumulate it, and
//! the servos' stiffness turns the targets' lead into the object into contact force (indirect
//! force control). Against a competing position step the integral is what removes the force
//! error: without it both a force and a position deviation remain (paper §5), which the tests show.

use inhand_model::config::ControllerConfig;
use nalgebra::Vector3;

/// The force branch's integrator for one finger, with clamping anti-windup.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ForceIntegrator {
    pub integral_n_s: f64,
}

impl ForceIntegrator {
    /// Adds `error_n · dt_s` and clamps the sum to ±`limit`, so a contact that cannot build
    /// force (or a lost one) does not wind the integral up without bound.
    pub fn update(&mut self, error_n: f64, dt_s: f64, limit: f64) -> f64 {
        self.integral_n_s = (self.integral_n_s + error_n * dt_s).clamp(-limit, limit);
        self.integral_n_s
    }
}

/// Eq. 6's force branch for one finger: `k_stiff·(k_P^f·Δf_i + k_I^f·∫Δf_i)·f̂_i`, where
/// `force_error_n` is `f_i(planned) − f_i(measured)` and `direction` the planned unit force
/// direction `f̂_i`. `force_gain_scale` r scales k_P^f by r and k_I^f by r² (see
/// `ControllerConfig::delay_reference_s`). The controller adds `k_P^p·Δp_i` itself, so that
/// the force branch's rigid part can be removed in between.
pub fn force_branch_step(
    gains: &ControllerConfig,
    force_gain_scale: f64,
    force_error_n: f64,
    direction: &Vector3<f64>,
    integrator: &mut ForceIntegrator,
    dt_s: f64,
) -> Vector3<f64> {
    let (kp, ki, limit) = (gains.kp_force, gains.ki_force_per_s, gains.force_integral_bound_n_s());
    let correction = pi_correction(kp, ki, force_gain_scale, force_error_n, integrator, dt_s, limit);
    direction * (gains.k_stiff_m_per_n * correction)
}

/// `r·k_P·Δf + r²·k_I·∫Δf`, the integral advanced by this cycle's error first.
fn pi_correction(
    kp: f64,
    ki: f64,
    r: f64,
    force_error_n: f64,
    integrator: &mut ForceIntegrator,
    dt_s: f64,
    limit_n_s: f64,
) -> f64 {
    let integral = integrator.update(force_error_n, dt_s, limit_n_s);
    r * kp * force_error_n + r * r * ki * integral
}

/// The offset reading of eq. 6's force branch (`accumulate_targets = false`): the force the
/// servos are to push along `direction`, `F = offset_kp_force·Δf + offset_ki_force_per_s·∫Δf`
/// newtons (scaled by r and r² as [`force_branch_step`]), clamped at zero (a fingertip can
/// only push). The controller turns it into joint leads through the servos' stiffness.
pub fn offset_force(
    gains: &ControllerConfig,
    force_gain_scale: f64,
    force_error_n: f64,
    direction: &Vector3<f64>,
    integrator: &mut ForceIntegrator,
    dt_s: f64,
) -> Vector3<f64> {
    let (kp, ki, limit) = (gains.offset_kp_force, gains.offset_ki_force_per_s, gains.force_integral_bound_n_s());
    direction * pi_correction(kp, ki, force_gain_scale, force_error_n, integrator, dt_s, limit).max(0.0)
}

#[cfg(test)]
mod tests {
    //! Against a compliant contact the PI force branch drives a constant force error to zero,
    //! also while the position branch pulls the other way, where the P branch alone leaves an
    //! error; the integral stays bounded when no force can be built.
    use super::*;

    /// Eq. 6 whole for one finger, as the controller adds it.
    fn composite_step(
        gains: &ControllerConfig,
        force_gain_scale: f64,
        position_step_m: &Vector3<f64>,
        force_error_n: f64,
        direction: &Vector3<f64>,
        integrator: &mut ForceIntegrator,
        dt_s: f64,
    ) -> Vector3<f64> {
        position_step_m * gains.kp_position
            + force_branch_step(gains, force_gain_scale, force_error_n, direction, integrator, dt_s)
    }

    /// A fingertip pressed on a rigid surface through position servos of stiffness
    /// `k_contact` (N/m): each cycle the target moves by `u`, the force is the stiffness times
    /// the target's lead into the surface. `pull_m` is a position step away from the surface.
    fn settle(gains: &ControllerConfig, steps: usize, desired_n: f64, pull_m: f64) -> (f64, ForceIntegrator) {
        let k_contact = 1200.0;
        let dt = 0.001;
        let direction = Vector3::new(0.0, -1.0, 0.0);
        let mut integrator = ForceIntegrator::default();
        let mut lead = 0.0;
        let mut force = 0.0;
        for _ in 0..steps {
            let position_step = -direction * pull_m;
            let u = composite_step(gains, 1.0, &position_step, desired_n - force, &direction, &mut integrator, dt);
            lead += u.dot(&direction);
            force = (k_contact * lead).max(0.0);
        }
        (force, integrator)
    }

    #[test]
    fn the_pi_branch_drives_a_constant_force_error_to_zero() {
        let gains = ControllerConfig::default();
        let (force, _) = settle(&gains, 20_000, 1.0, 0.0);
        assert!((force - 1.0).abs() < 1e-6, "settled at {force} N");
        // Also against a position branch that keeps pulling the fingertip back.
        let (force, _) = settle(&gains, 40_000, 1.0, 2e-6);
        assert!((force - 1.0).abs() < 1e-4, "settled at {force} N");
    }

    #[test]
    fn without_the_integral_a_force_error_remains() {
        let gains = ControllerConfig { ki_force_per_s: 0.0, ..ControllerConfig::default() };
        let pull = 2e-6;
        let (force, _) = settle(&gains, 20_000, 1.0, pull);
        // P only: the force branch balances the pull: k_stiff·k_P^f·Δf = k_P^p·pull.
        let expected_error = gains.kp_position * pull / (gains.k_stiff_m_per_n * gains.kp_force);
        assert!(((1.0 - force) - expected_error).abs() < 1e-6, "{force}");
        assert!(1.0 - force > 0.001);
    }

    #[test]
    fn anti_windup_bounds_the_integral() {
        let gains = ControllerConfig::default();
        let mut integrator = ForceIntegrator::default();
        for _ in 0..1_000_000 {
            // A fingertip in the air: the force error never shrinks.
            composite_step(&gains, 1.0, &Vector3::zeros(), 1.0, &Vector3::y(), &mut integrator, 0.001);
        }
        assert_eq!(integrator.integral_n_s, gains.force_integral_limit_n_s);
    }

    #[test]
    fn the_position_branch_is_proportional() {
        let gains = ControllerConfig { kp_position: 0.5, ..ControllerConfig::default() };
        let mut integrator = ForceIntegrator::default();
        let dp = Vector3::new(0.001, -0.002, 0.0005);
        let u = composite_step(&gains, 1.0, &dp, 0.0, &Vector3::y(), &mut integrator, 0.001);
        assert!((u - dp * 0.5).norm() < 1e-15);
    }
}
