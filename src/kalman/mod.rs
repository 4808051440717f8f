//! Linear and extended Kalman filters over nalgebra's static matrices, and their information form.
//!
//! A filter is a model and a value. The value is a [`State`] (mean and covariance, `Copy`); the model is a
//! [`Motion`] (how the state moves over a time step) and one [`Measurement`] per sensor (how a camera sees
//! the state). Every operation is a plain function from model and state to a new state, with no hidden
//! mutation:
//!
//! ```
//! use argus::kalman::{self, GroundCv, LinearMeasurement, State};
//! use nalgebra::{Matrix2, SMatrix, Vector2, Vector4};
//!
//! let motion = GroundCv::new([0.05, 0.05]); // white acceleration, m²/s³ per axis
//! let camera = LinearMeasurement::new(GroundCv::position_matrix(), Matrix2::identity() * 0.01);
//! let state = State::new(Vector4::new(0.0, 0.0, 1.0, 0.0), SMatrix::identity());
//! let prior = kalman::predict(&motion, &state, 0.1)?;
//! let posterior = kalman::update(&camera, &prior, &Vector2::new(0.11, 0.01))?;
//! assert!(posterior.p[(0, 0)] < prior.p[(0, 0)]);
//! # Ok::<(), kalman::KalmanError>(())
//! ```
//!
//! Reference for the equations: Y. Bar-Shalom, X. R. Li, T. Kirubarajan, *Estimation with Applications to
//! Tracking and Navigation*, Wiley 2001 ("BLK" below): §5.2 (the Kalman filter), §6.2 (continuous-time
//! kinematic models), ch. 7 (information filter; sequential processing), §10.3 (extended Kalman filter).
//!
//! Numerical care, everywhere: covariances are symmetrised after every step, S⁻¹ is never formed (Cholesky
//! solves instead), the covariance update is Joseph's form, and a covariance that is not positive definite is
//! an error ([`KalmanError`]), never a panic.
//!
//! Module map: [`motion`] (kinematic models and their process noise), [`measurement`] (linear, closure
//! and trait measurement models), [`filter`] (predict, innovation, gating, update), [`information`] (the
//! information form, combined updates, expected information), [`chi_square`] (gate thresholds).

pub mod chi_square;
pub mod filter;
pub mod information;
pub mod measurement;
pub mod motion;

use nalgebra::{Cholesky, Const, SMatrix, SVector};

pub use chi_square::{chi_square_cdf, chi_square_quantile};
pub use filter::{
    correct, innovation, innovation_of_linear, predict, update, update_sequential, Innovation, LinearPrediction,
    Observation,
};
pub use information::{
    combined_update, contribution, expected_information, information_matrix, log_det_ratio, posterior_covariance,
    Contribution, Information,
};
pub use measurement::{wrap_angle, FnMeasurement, LinearMeasurement, Linearisation, Measurement};
pub use motion::{GroundCa, GroundCv, ImageCa, ImageCv, Kinematic, Motion, RandomWalk};

/// A Gaussian estimate: mean `x` and covariance `p` of an `N`-dimensional state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State<const N: usize> {
    /// The mean.
    pub x: SVector<f64, N>,
    /// The covariance, symmetric positive definite.
    pub p: SMatrix<f64, N, N>,
}

impl<const N: usize> State<N> {
    /// An estimate from its mean and covariance; the covariance is symmetrised.
    pub fn new(x: SVector<f64, N>, p: SMatrix<f64, N, N>) -> Self {
        State { x, p: symmetrise(&p) }
    }

    /// The same estimate, or an error if its covariance is not finite and positive definite.
    pub fn checked(self) -> Result<Self, KalmanError> {
        if !self.x.iter().all(|v| v.is_finite()) {
            return Err(KalmanError::NotFinite { what: "state mean" });
        }
        cholesky(&self.p).ok_or(KalmanError::NotPositiveDefinite {
            what: "state covariance",
        })?;
        Ok(self)
    }
}

/// What can go wrong in a filter step. None of these panics: the caller decides (drop the track, skip the
/// observation) and counts it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum KalmanError {
    /// A covariance that must be positive definite is not (or is not finite).
    #[error("{what} is not positive definite")]
    NotPositiveDefinite {
        /// Which matrix: "innovation covariance", "state covariance", "measurement noise", ...
        what: &'static str,
    },
    /// A NaN or an infinity appeared.
    #[error("{what} is not finite")]
    NotFinite {
        /// Which value.
        what: &'static str,
    },
    /// The measurement function has no value at the state (behind the camera, at the sensor's position).
    #[error("the measurement function is undefined at the state")]
    MeasurementUndefined,
    /// A prediction over a negative or non-finite time step.
    #[error("time step {dt_s} s is not finite and non-negative")]
    InvalidTimeStep {
        /// The time step given, in seconds.
        dt_s: f64,
    },
    /// A chi-square quantile asked for outside its domain.
    #[error("chi-square quantile: {0}")]
    ChiSquareDomain(&'static str),
}

/// (A + Aᵀ)/2: removes the asymmetry that rounding leaves after products like F P Fᵀ.
pub fn symmetrise<const N: usize>(a: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    (a + a.transpose()) * 0.5
}

/// The Cholesky factor of a symmetric matrix (its lower triangle is read), or `None` if the matrix is not
/// finite and positive definite. nalgebra's own check lets NaN through, hence the extra tests.
pub(crate) fn cholesky<const N: usize>(a: &SMatrix<f64, N, N>) -> Option<Cholesky<f64, Const<N>>> {
    if !a.iter().all(|v| v.is_finite()) {
        return None;
    }
    let chol = Cholesky::new(*a)?;
    let l = chol.unpack_dirty();
    (0..N).all(|i| l[(i, i)].is_finite() && l[(i, i)] > 0.0).then_some(chol)
}
