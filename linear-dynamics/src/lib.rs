//! Linear time-invariant dynamics shared by the plant and the controller FMUs.
//!
//! A [`StateSpace`] is the continuous-time model `x' = A x + B u, y = C x + D u`
//! (single input, any number of states and outputs). It is discretised for a
//! communication step `h` either exactly for an input held over the step
//! ([`Discretisation::ZeroOrderHold`], via the matrix exponential of the
//! augmented matrix `[[A, B], [0, 0]] h`) or with the bilinear transform
//! ([`Discretisation::Tustin`]). [`Polynomial`] gives the transfer-function
//! arithmetic used to check closed loops against the paper's eq 9.
#![forbid(unsafe_code)]

use nalgebra::{DMatrix, DVector};

/// The largest 1-norm of the matrix (A h, with B h) whose exponential
/// [`StateSpace::discretise`] computes: about 27 squarings at most. Larger means
/// dynamics faster than 1e8 / h per second, far beyond any physical model here.
pub const MAX_EXPONENT_NORM: f64 = 1e8;

/// How a continuous-time model is turned into a discrete-time one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Discretisation {
    /// Exact for an input held constant over each step.
    ZeroOrderHold,
    /// Bilinear transform s = (2/h) (z - 1)/(z + 1).
    Tustin,
}

/// Continuous-time single-input state-space model.
#[derive(Clone, Debug, PartialEq)]
pub struct StateSpace {
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    pub c: DMatrix<f64>,
    pub d: DVector<f64>,
}

/// Discrete-time single-input model `x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k]`.
#[derive(Clone, Debug, PartialEq)]
pub struct DiscreteStateSpace {
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    pub c: DMatrix<f64>,
    pub d: DVector<f64>,
    /// The step the model was discretised for.
    pub step: f64,
}

impl StateSpace {
    /// Build and check dimensions.
    pub fn new(a: DMatrix<f64>, b: DVector<f64>, c: DMatrix<f64>, d: DVector<f64>) -> Self {
        let n = a.nrows();
        assert_eq!(a.ncols(), n, "A must be square");
        assert_eq!(b.len(), n, "B must have one entry per state");
        assert_eq!(c.ncols(), n, "C must have one column per state");
        assert_eq!(d.len(), c.nrows(), "D must have one entry per output");
        StateSpace { a, b, c, d }
    }

    pub fn states(&self) -> usize {
        self.a.nrows()
    }

    /// Discretise for step `h` (h > 0). Refused, with a message, when the step is not
    /// a positive finite number, when the model times the step is too large for its
    /// matrix exponential to be computed in bounded work ([`MAX_EXPONENT_NORM`]), or
    /// when the result is not finite.
    pub fn discretise(&self, h: f64, method: Discretisation) -> Result<DiscreteStateSpace, String> {
        if !(h > 0.0 && h.is_finite()) {
            return Err(format!(
                "the step must be a positive finite number, got {h}"
            ));
        }
        if self.a.iter().chain(self.b.iter()).any(|x| !x.is_finite()) {
            return Err("the model's matrices hold a non-finite entry".into());
        }
        let discrete = match method {
            Discretisation::ZeroOrderHold => self.zero_order_hold(h)?,
            Discretisation::Tustin => self.tustin(h)?,
        };
        if discrete
            .a
            .iter()
            .chain(discrete.b.iter())
            .any(|x| !x.is_finite())
        {
            return Err(format!(
                "the model discretised for h = {h} is not finite (the dynamics grow by more than 1e308 over one step)"
            ));
        }
        Ok(discrete)
    }

    fn zero_order_hold(&self, h: f64) -> Result<DiscreteStateSpace, String> {
        let n = self.states();
        // exp([[A, B], [0, 0]] h) = [[Ad, Bd], [0, 1]]
        let mut augmented = DMatrix::<f64>::zeros(n + 1, n + 1);
        augmented.view_mut((0, 0), (n, n)).copy_from(&(&self.a * h));
        augmented.view_mut((0, n), (n, 1)).copy_from(&(&self.b * h));
        // scaling and squaring takes about log2(norm) squarings: bound the norm, so that
        // the work is bounded (an unbounded norm saturates the scaling exponent and
        // squares without end)
        let norm = augmented
            .column_iter()
            .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
            .fold(0.0, f64::max);
        if !(norm <= MAX_EXPONENT_NORM) {
            return Err(format!(
                "the model's dynamics times the step h = {h} have norm {norm:e}, above {MAX_EXPONENT_NORM:e}: \
                 the matrix exponential is not computed (the model is too fast, or the step too long)"
            ));
        }
        let exponential = augmented.exp();
        Ok(DiscreteStateSpace {
            a: exponential.view((0, 0), (n, n)).into_owned(),
            b: exponential.view((0, n), (n, 1)).column(0).into_owned(),
            c: self.c.clone(),
            d: self.d.clone(),
            step: h,
        })
    }

    fn tustin(&self, h: f64) -> Result<DiscreteStateSpace, String> {
        let n = self.states();
        let identity = DMatrix::<f64>::identity(n, n);
        let half = &self.a * (h / 2.0);
        let inverse = (&identity - &half).try_inverse().ok_or_else(|| {
            format!("I - A h/2 is singular for h = {h}: the model has a pole at s = 2/h")
        })?;
        // Transfer-function-equivalent bilinear form:
        // Ad = (I - Ah/2)^-1 (I + Ah/2), Bd = (I - Ah/2)^-1 B h,
        // Cd = C (I - Ah/2)^-1, Dd = D + C (I - Ah/2)^-1 B h/2.
        let a = &inverse * (&identity + &half);
        let b = &inverse * &self.b * h;
        let c = &self.c * &inverse;
        let d = &self.d + &c * &self.b * (h / 2.0);
        Ok(DiscreteStateSpace {
            a,
            b,
            c,
            d,
            step: h,
        })
    }
}

impl DiscreteStateSpace {
    pub fn states(&self) -> usize {
        self.a.nrows()
    }
}

/// Polynomial in s with real coefficients, highest power first (as printed in the paper).
#[derive(Clone, Debug, PartialEq)]
pub struct Polynomial(pub Vec<f64>);

impl Polynomial {
    pub fn new(coefficients: &[f64]) -> Self {
        Polynomial(coefficients.to_vec())
    }

    pub fn multiply(&self, other: &Polynomial) -> Polynomial {
        let mut out = vec![0.0; self.0.len() + other.0.len() - 1];
        for (i, a) in self.0.iter().enumerate() {
            for (j, b) in other.0.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        Polynomial(out)
    }

    pub fn add(&self, other: &Polynomial) -> Polynomial {
        let n = self.0.len().max(other.0.len());
        let pad = |p: &Polynomial| {
            let mut v = vec![0.0; n - p.0.len()];
            v.extend_from_slice(&p.0);
            v
        };
        let (a, b) = (pad(self), pad(other));
        Polynomial(a.iter().zip(&b).map(|(x, y)| x + y).collect())
    }

    /// Drop leading zero coefficients.
    pub fn trimmed(&self) -> Polynomial {
        let first = self
            .0
            .iter()
            .position(|c| *c != 0.0)
            .unwrap_or(self.0.len() - 1);
        Polynomial(self.0[first..].to_vec())
    }
}

/// Closed loop of a forward path `numerator/denominator` with unity negative feedback:
/// `N / (D + N)`.
pub fn unity_feedback(
    numerator: &Polynomial,
    denominator: &Polynomial,
) -> (Polynomial, Polynomial) {
    (numerator.trimmed(), denominator.add(numerator).trimmed())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_order(tau: f64) -> StateSpace {
        // y' = (-y + u)/tau
        StateSpace::new(
            DMatrix::from_element(1, 1, -1.0 / tau),
            DVector::from_element(1, 1.0 / tau),
            DMatrix::from_element(1, 1, 1.0),
            DVector::from_element(1, 0.0),
        )
    }

    #[test]
    fn zero_order_hold_of_first_order_lag_is_exact() {
        let tau = 0.7;
        let h = 0.05;
        let d = first_order(tau)
            .discretise(h, Discretisation::ZeroOrderHold)
            .unwrap();
        let expected = (-h / tau).exp();
        assert!((d.a[(0, 0)] - expected).abs() < 1e-15);
        assert!((d.b[0] - (1.0 - expected)).abs() < 1e-15);
    }

    #[test]
    fn tustin_of_first_order_lag_matches_bilinear_formula() {
        // H(z) for 1/(tau s + 1) with s = 2/h (z-1)/(z+1): pole (2 tau - h)/(2 tau + h),
        // DC gain 1, and the direct term h/(2 tau + h).
        let tau = 0.7;
        let h = 0.05;
        let d = first_order(tau)
            .discretise(h, Discretisation::Tustin)
            .unwrap();
        let pole = (2.0 * tau - h) / (2.0 * tau + h);
        assert!((d.a[(0, 0)] - pole).abs() < 1e-15);
        assert!((d.d[0] - h / (2.0 * tau + h)).abs() < 1e-15);
        let dc_gain = d.c[(0, 0)] * d.b[0] / (1.0 - d.a[(0, 0)]) + d.d[0];
        assert!((dc_gain - 1.0).abs() < 1e-14);
    }

    #[test]
    fn double_integrator_zero_order_hold() {
        // x1' = x2, x2' = u: Ad = [[1, h], [0, 1]], Bd = [h^2/2, h]
        let ss = StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
            DVector::from_row_slice(&[0.0, 1.0]),
            DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            DVector::from_element(1, 0.0),
        );
        let h = 0.3;
        let d = ss.discretise(h, Discretisation::ZeroOrderHold).unwrap();
        assert!((d.a[(0, 1)] - h).abs() < 1e-15);
        assert!((d.b[0] - h * h / 2.0).abs() < 1e-15);
        assert!((d.b[1] - h).abs() < 1e-15);
    }

    #[test]
    fn polynomial_arithmetic() {
        let p = Polynomial::new(&[1.0, 2.0]);
        let q = Polynomial::new(&[1.0, -2.0]);
        assert_eq!(p.multiply(&q), Polynomial::new(&[1.0, 0.0, -4.0]));
        assert_eq!(
            p.add(&Polynomial::new(&[3.0])),
            Polynomial::new(&[1.0, 5.0])
        );
    }
}

#[cfg(test)]
mod bounded_work {
    use super::*;

    fn second_order(damping: f64) -> StateSpace {
        StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, -damping]),
            DVector::from_row_slice(&[0.0, 1.0]),
            DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            DVector::from_element(1, 0.0),
        )
    }

    #[test]
    fn huge_dynamics_are_refused_quickly_with_a_message() {
        for damping in [1e40, 1e90, 1e300] {
            let e = second_order(damping)
                .discretise(0.05, Discretisation::ZeroOrderHold)
                .unwrap_err();
            assert!(e.contains("norm") && e.contains("not computed"), "{e}");
        }
        let e = second_order(1.0)
            .discretise(f64::NAN, Discretisation::ZeroOrderHold)
            .unwrap_err();
        assert!(e.contains("positive finite"), "{e}");
        let e = second_order(f64::INFINITY)
            .discretise(0.05, Discretisation::Tustin)
            .unwrap_err();
        assert!(e.contains("non-finite"), "{e}");
    }

    #[test]
    fn fast_but_bounded_dynamics_are_still_exact() {
        // norm just below the bound: the exponential of a stable fast pole decays to 0
        let d = second_order(1e9)
            .discretise(0.05, Discretisation::ZeroOrderHold)
            .unwrap();
        assert!(d.a.iter().all(|x| x.is_finite()));
        assert!((d.a[(1, 1)]).abs() < 1e-300);
    }
}
