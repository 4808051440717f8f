//! The Kalman filter's steps: prediction, innovation (with Mahalanobis gating and the measurement
//! likelihood), the Joseph-form update, and sequential updates from several sensors.

use std::f64::consts::TAU;

use nalgebra::{Cholesky, Const, SMatrix, SVector};

use super::{cholesky, symmetrise, KalmanError, Measurement, Motion, State};

/// The prediction step over `dt_s` seconds (BLK §5.2.3): x⁻ = F x, P⁻ = F P Fᵀ + Q, with F = F(dt) and
/// Q = Q(dt) from the motion model, P⁻ symmetrised.
pub fn predict<const N: usize>(motion: &impl Motion<N>, state: &State<N>, dt_s: f64) -> Result<State<N>, KalmanError> {
    if !(dt_s.is_finite() && dt_s >= 0.0) {
        return Err(KalmanError::InvalidTimeStep { dt_s });
    }
    let f = motion.transition(dt_s);
    let p = f * state.p * f.transpose() + motion.process_noise(dt_s);
    Ok(State {
        x: f * state.x,
        p: symmetrise(&p),
    })
}

/// A measurement compared with its prediction: ν = z − h(x), S = H P Hᵀ + R, and S's Cholesky factor,
/// from which the gain, the Mahalanobis distance and the likelihood follow without ever forming S⁻¹.
#[derive(Clone, Copy, Debug)]
pub struct Innovation<const N: usize, const M: usize> {
    /// The predicted measurement h(x).
    pub z_hat: SVector<f64, M>,
    /// The innovation (residual) ν = z − h(x), through [`Measurement::residual`].
    pub nu: SVector<f64, M>,
    /// The Jacobian H at the state the innovation was computed from.
    pub h: SMatrix<f64, M, N>,
    /// The measurement noise R.
    pub r: SMatrix<f64, M, M>,
    /// The innovation covariance S = H P Hᵀ + R (symmetrised).
    pub s: SMatrix<f64, M, M>,
    s_chol: Cholesky<f64, Const<M>>,
}

impl<const N: usize, const M: usize> Innovation<N, M> {
    /// The squared Mahalanobis distance d² = νᵀ S⁻¹ ν, as ‖L⁻¹ν‖² with S = L Lᵀ. Under the model it is
    /// chi-square distributed with M degrees of freedom.
    pub fn mahalanobis_squared(&self) -> f64 {
        let w = self
            .s_chol
            .l_dirty()
            .solve_lower_triangular(&self.nu)
            .expect("a Cholesky factor has a positive diagonal");
        w.norm_squared()
    }

    /// The Mahalanobis distance d = √(νᵀ S⁻¹ ν) (filterpy's `mahalanobis`).
    pub fn mahalanobis(&self) -> f64 {
        self.mahalanobis_squared().sqrt()
    }

    /// The validation gate (ellipsoidal gate of Bar-Shalom's PDAF): the measurement is accepted when
    /// d² ≤ `threshold`, typically [`super::chi_square_quantile`]`(M, p_gate)`. On the threshold it is
    /// accepted.
    pub fn within_gate(&self, threshold: f64) -> bool {
        self.mahalanobis_squared() <= threshold
    }

    /// ln|S|, from the Cholesky factor (2 Σ ln L_ii).
    pub fn ln_det_s(&self) -> f64 {
        2.0 * self.s_chol.l_dirty().diagonal().iter().map(|v| v.ln()).sum::<f64>()
    }

    /// The measurement log-likelihood ln N(ν; 0, S) = −½ (d² + ln|S| + M ln 2π), the density of the
    /// measurement given the predicted state (the filter's likelihood function; filterpy's `log_likelihood`).
    pub fn log_likelihood(&self) -> f64 {
        -0.5 * (self.mahalanobis_squared() + self.ln_det_s() + M as f64 * TAU.ln())
    }

    /// The optimal (Kalman) gain K = P Hᵀ S⁻¹ for the covariance `p` the innovation was computed from,
    /// as the solution of S Kᵀ = H P (S is symmetric).
    pub fn gain(&self, p: &SMatrix<f64, N, N>) -> SMatrix<f64, N, M> {
        self.s_chol.solve(&(self.h * p)).transpose()
    }
}

/// The innovation of measurement `z` against `state` (BLK §5.2.3): the model is linearised at `state.x`
/// (for a nonlinear model this is the EKF's first-order linearisation, BLK §10.3). Errors if the model is
/// undefined there, or if S is not positive definite (R not a covariance, P broken).
pub fn innovation<const N: usize, const M: usize>(
    measurement: &impl Measurement<N, M>,
    state: &State<N>,
    z: &SVector<f64, M>,
) -> Result<Innovation<N, M>, KalmanError> {
    let lin = measurement
        .linearise(&state.x)
        .ok_or(KalmanError::MeasurementUndefined)?;
    if !z.iter().all(|v| v.is_finite()) {
        return Err(KalmanError::NotFinite { what: "measurement" });
    }
    if !(lin.z_hat.iter().chain(lin.h.iter()).all(|v| v.is_finite())) {
        return Err(KalmanError::NotFinite {
            what: "measurement function or Jacobian",
        });
    }
    let s = symmetrise(&(lin.h * state.p * lin.h.transpose() + lin.r));
    let s_chol = cholesky(&s).ok_or(KalmanError::NotPositiveDefinite {
        what: "innovation covariance",
    })?;
    Ok(Innovation {
        z_hat: lin.z_hat,
        nu: measurement.residual(z, &lin.z_hat),
        h: lin.h,
        r: lin.r,
        s,
        s_chol,
    })
}

/// What the innovations of a linear measurement model H against one state share, whatever the measured
/// value and its noise: the predicted measurement H x and H P Hᵀ. A tracker that compares one prediction
/// with many detections computes it once ([`innovation_of_linear`]).
#[derive(Clone, Copy, Debug)]
pub struct LinearPrediction<const N: usize, const M: usize> {
    pub z_hat: SVector<f64, M>,
    pub h: SMatrix<f64, M, N>,
    /// H P Hᵀ (not symmetrised).
    pub hph: SMatrix<f64, M, M>,
    /// Whether H x and H are finite (an innovation needs both).
    finite: bool,
}

impl<const N: usize, const M: usize> LinearPrediction<N, M> {
    pub fn new(h: &SMatrix<f64, M, N>, state: &State<N>) -> Self {
        let z_hat = h * state.x;
        LinearPrediction {
            z_hat,
            h: *h,
            hph: h * state.p * h.transpose(),
            finite: z_hat.iter().chain(h.iter()).all(|v| v.is_finite()),
        }
    }
}

/// The innovation of `z` with noise `r` against the state of `prediction`: the same value, bit for bit, as
/// [`innovation`] of `LinearMeasurement::new(prediction.h, r)` against that state, without computing
/// H x and H P Hᵀ again.
pub fn innovation_of_linear<const N: usize, const M: usize>(
    prediction: &LinearPrediction<N, M>,
    r: &SMatrix<f64, M, M>,
    z: &SVector<f64, M>,
) -> Result<Innovation<N, M>, KalmanError> {
    if !z.iter().all(|v| v.is_finite()) {
        return Err(KalmanError::NotFinite { what: "measurement" });
    }
    if !prediction.finite {
        return Err(KalmanError::NotFinite {
            what: "measurement function or Jacobian",
        });
    }
    let s = symmetrise(&(prediction.hph + r));
    let s_chol = cholesky(&s).ok_or(KalmanError::NotPositiveDefinite {
        what: "innovation covariance",
    })?;
    Ok(Innovation {
        z_hat: prediction.z_hat,
        nu: z - prediction.z_hat,
        h: prediction.h,
        r: *r,
        s,
        s_chol,
    })
}

/// The update step from an innovation computed on this same `state`: x⁺ = x + K ν, and the covariance in
/// Joseph's form P⁺ = (I − K H) P (I − K H)ᵀ + K R Kᵀ (R. S. Bucy & P. D. Joseph 1968; BLK §5.2.3), which
/// stays symmetric positive semi-definite under rounding, unlike the short form (I − K H) P; symmetrised.
pub fn correct<const N: usize, const M: usize>(state: &State<N>, innovation: &Innovation<N, M>) -> State<N> {
    let k = innovation.gain(&state.p);
    let i_kh = SMatrix::<f64, N, N>::identity() - k * innovation.h;
    let p = i_kh * state.p * i_kh.transpose() + k * innovation.r * k.transpose();
    State {
        x: state.x + k * innovation.nu,
        p: symmetrise(&p),
    }
}

/// One measurement update (innovation then Joseph-form correction). For a nonlinear model, the EKF update.
pub fn update<const N: usize, const M: usize>(
    measurement: &impl Measurement<N, M>,
    state: &State<N>,
    z: &SVector<f64, M>,
) -> Result<State<N>, KalmanError> {
    Ok(correct(state, &innovation(measurement, state, z)?))
}

/// One sensor's measurement at a time step: its model and its value.
#[derive(Clone, Copy)]
pub struct Observation<'a, const N: usize, const M: usize> {
    /// The sensor's measurement model.
    pub measurement: &'a dyn Measurement<N, M>,
    /// The measured value.
    pub z: SVector<f64, M>,
}

/// Sequential updates from several sensors at one time (BLK ch. 7, sequential processing of measurements
/// with independent noises): each observation is applied in turn, in the order given, and a nonlinear
/// model is linearised at the estimate the previous observations left. For linear models the result
/// equals [`super::combined_update`] of the same observations; for nonlinear ones it is usually closer to
/// the truth, since later linearisations use better estimates. Sensors with measurements of different
/// sizes chain [`update`] calls the same way.
pub fn update_sequential<const N: usize, const M: usize>(
    state: &State<N>,
    observations: &[Observation<'_, N, M>],
) -> Result<State<N>, KalmanError> {
    observations
        .iter()
        .try_fold(*state, |s, o| update(&o.measurement, &s, &o.z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kalman::LinearMeasurement;
    use rand::{Rng, SeedableRng};

    /// Guards the tracker's shortcut: an innovation from a shared prediction has the bits of the plain one.
    #[test]
    fn innovation_of_a_shared_linear_prediction_has_the_same_bits() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..2_000 {
            let a = SMatrix::<f64, 8, 8>::from_fn(|_, _| rng.random_range(-20.0..20.0));
            let state = State::new(
                SVector::<f64, 8>::from_fn(|_, _| rng.random_range(-500.0..500.0)),
                a * a.transpose() + SMatrix::<f64, 8, 8>::identity(),
            );
            let h = SMatrix::<f64, 4, 8>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let prediction = LinearPrediction::new(&h, &state);
            for _ in 0..3 {
                let r = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::<f64, 4>::from_fn(|_, _| {
                    rng.random_range(0.5..50.0)
                }));
                let z = SVector::<f64, 4>::from_fn(|_, _| rng.random_range(-500.0..500.0));
                let plain = innovation(&LinearMeasurement::new(h, r), &state, &z).unwrap();
                let shared = innovation_of_linear(&prediction, &r, &z).unwrap();
                assert_eq!(plain.s, shared.s);
                assert_eq!(plain.nu, shared.nu);
                assert_eq!(plain.z_hat, shared.z_hat);
                assert_eq!(
                    plain.mahalanobis_squared().to_bits(),
                    shared.mahalanobis_squared().to_bits()
                );
                assert_eq!(correct(&state, &plain), correct(&state, &shared));
            }
        }
        let bad = State::new(SVector::<f64, 8>::repeat(f64::NAN), SMatrix::<f64, 8, 8>::identity());
        let r = SMatrix::<f64, 4, 4>::identity();
        let z = SVector::<f64, 4>::zeros();
        assert!(innovation_of_linear(&LinearPrediction::new(&SMatrix::<f64, 4, 8>::identity(), &bad), &r, &z).is_err());
    }
}
