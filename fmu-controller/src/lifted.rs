//! The lifted (trial-long) model of the controller's nominal closed loop, and the
//! model-based learning laws built on it: norm-optimal, gradient (adjoint) and
//! constrained norm-optimal ILC (its QP solved by [`crate::active_set`]).
//!
//! Over one trial of N samples from rest, the loop (lead/PD on r + U - y, the nominal
//! plant `plantModel.*`, stimulation = PD output, the saturation and SAT left out) is
//! linear in the learned offset U: y = y_r + G U, stimulation = s_r + G_s U, velocity =
//! v_r + G_v U, with G, G_v strictly lower triangular (the plant has no direct
//! feedthrough) and G_s lower triangular. The matrices are Toeplitz (the loop is time
//! invariant and starts from rest), built from one impulse response; a test checks
//! every column against its own simulation. Between trials e_{k+1} = e_k - G dU.

use crate::active_set::{ActiveBound, Budget, RowBoundedQp, Status};
use crate::lead_compensator::LeadCompensator;
use crate::parameters::{Parameters, Weights};
use fes_plant::plant::DiscretePlant;
use linear_dynamics::Discretisation;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The learning law between trials (parameter `learningLaw`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Law {
    /// eq 10's P-ILC (the paper's)
    Proportional,
    /// dU = argmin q |e_{k+1}|^2 + r |dU|^2 + s |G_s dU|^2
    NormOptimal,
    /// dU = beta G^T e_k (the adjoint of the lifted model)
    Gradient,
    /// the norm-optimal objective subject to |stimulation_{k+1}| <= maxStimulation and
    /// |velocity_{k+1}| <= the velocity limit, as predicted by the lifted model
    Constrained,
}

impl Law {
    pub fn from_index(index: i32) -> Law {
        match index {
            1 => Law::NormOptimal,
            2 => Law::Gradient,
            3 => Law::Constrained,
            _ => Law::Proportional,
        }
    }
}

/// One trial of the nominal loop, linear: the outputs for the learned offset `offset`
/// (and the reference, if `with_reference`).
pub struct LoopResponse {
    pub position: Vec<f64>,
    pub stimulation: Vec<f64>,
    pub velocity: Vec<f64>,
}

/// Simulate one trial of the controller's nominal loop (no saturation, no SAT).
pub fn simulate(
    p: &Parameters,
    samples: usize,
    offset: &[f64],
    with_reference: bool,
) -> Result<LoopResponse, String> {
    simulate_with(p, samples, offset, with_reference, None)
}

/// The loop's response to a stimulation `excitation` added after the PD (the first
/// trial's multisine), from rest, without reference or learned offset: the position,
/// the whole stimulation (PD and excitation) and the velocity it causes.
pub fn excitation_response(
    p: &Parameters,
    samples: usize,
    excitation: &[f64],
) -> Result<LoopResponse, String> {
    simulate_with(p, samples, &vec![0.0; samples], false, Some(excitation))
}

fn simulate_with(
    p: &Parameters,
    samples: usize,
    offset: &[f64],
    with_reference: bool,
    added: Option<&[f64]>,
) -> Result<LoopResponse, String> {
    let h = p.communication_step;
    let method = if p.lead_discretisation == 1 {
        Discretisation::ZeroOrderHold
    } else {
        Discretisation::Tustin
    };
    let mut lead = LeadCompensator::new(&p.gains, h, method)?;
    let plant = DiscretePlant::new(&p.plant_model.arm_robot, &p.plant_model.muscle, h)
        .map_err(|e| format!("the controller's plant model (plantModel.*): {e}"))?;
    let line = crate::reference::TaskLine {
        start: (p.start_x, p.start_y),
        end: (p.end_x, p.end_y),
        duration: p.trial_duration,
        profile: crate::reference::Profile::from_index(p.reference_profile),
    };
    let mut x = [0.0; 4];
    let mut out = LoopResponse {
        position: Vec::with_capacity(samples),
        stimulation: Vec::with_capacity(samples),
        velocity: Vec::with_capacity(samples),
    };
    for (j, u) in offset.iter().enumerate().take(samples) {
        let reference = if with_reference {
            line.along(j as f64 * h)
        } else {
            0.0
        };
        let input = reference + u - x[2];
        let s = match added {
            Some(added) => lead.output(input) + added.get(j).copied().unwrap_or(0.0),
            None => lead.output(input),
        };
        lead.advance(input);
        out.position.push(x[2]);
        out.velocity.push(x[3]);
        out.stimulation.push(s);
        x = plant.next(&x, s);
    }
    Ok(out)
}

/// G, G_s and G_v of the nominal loop over one trial.
#[derive(Clone, Debug, PartialEq)]
pub struct LiftedModel {
    pub position: DMatrix<f64>,
    pub stimulation: DMatrix<f64>,
    pub velocity: DMatrix<f64>,
}

fn toeplitz(impulse: &[f64]) -> DMatrix<f64> {
    let n = impulse.len();
    DMatrix::from_fn(n, n, |i, j| if i >= j { impulse[i - j] } else { 0.0 })
}

impl LiftedModel {
    pub fn new(p: &Parameters, samples: usize) -> Result<LiftedModel, String> {
        let mut impulse = vec![0.0; samples];
        if let Some(first) = impulse.first_mut() {
            *first = 1.0;
        }
        let r = simulate(p, samples, &impulse, false)?;
        Ok(LiftedModel {
            position: toeplitz(&r.position),
            stimulation: toeplitz(&r.stimulation),
            velocity: toeplitz(&r.velocity),
        })
    }
}

/// One trial's constrained update problem, as the constrained law, the Clarabel
/// reference and the benchmark all take it: the error e_k of trial k, its stimulation s_k
/// and velocity v_k (one value per sample), and the bounds |s_k + G_s dU| <=
/// `stimulation_limit`, |v_k + G_v dU| <= `velocity_limit` the next trial must keep.
#[derive(Clone, Copy, Debug)]
pub struct ConstrainedProblem<'a> {
    pub error: &'a [f64],
    pub stimulation: &'a [f64],
    pub velocity: &'a [f64],
    pub stimulation_limit: f64,
    pub velocity_limit: f64,
}

/// The stimulation's bounds per sample for [`ModelBasedLaw::constrained_change_within`].
#[derive(Clone, Copy, Debug)]
pub struct StimulationBounds<'a> {
    pub low: &'a [f64],
    pub high: &'a [f64],
}

/// A model-based law, ready between trials: its matrices are built once.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelBasedLaw {
    pub law: Law,
    pub model: LiftedModel,
    /// norm-optimal: dU = K e
    gain: DMatrix<f64>,
    /// the Hessian of the norm-optimal objective (constrained law)
    hessian: DMatrix<f64>,
    /// the constrained law's QP, factored once
    qp: Option<RowBoundedQp>,
    weights: Weights,
}

/// Clarabel's solution of a constrained update: as it returns it, and polished on its
/// active set (`None` when the polished solution fails its checks).
#[cfg(any(test, feature = "reference-solver"))]
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSolution {
    pub raw: DVector<f64>,
    pub polished: Option<DVector<f64>>,
}

/// How a constrained update went.
#[derive(Clone, Debug, PartialEq)]
pub struct QpOutcome {
    pub status: Status,
    /// the solver's steps (one bound added or dropped each) and multiply-adds
    pub steps: u32,
    pub work: u64,
    /// the active bounds of the solution (the next update's warm start)
    pub active: Vec<ActiveBound>,
}

impl QpOutcome {
    pub fn solved(&self) -> bool {
        self.status == Status::Solved
    }
}

/// The work one constrained update may spend, in multiply-adds: 2 million, about 0.75 ms
/// on this project's machine (`fes-ilc bench`, item 11; the Table 4b run's updates take
/// at most 127,646). A system can add a wall-clock deadline (`updateDeadline`; the rig
/// sets 5 % of h), so that a slower machine cannot overrun either; an update that
/// reaches either is left for the next trial (the offset unchanged, logged). The work
/// budget alone keeps results the same on every machine (qemu's emulated ARM included).
pub const CONSTRAINED_WORK_BUDGET: u64 = 2_000_000;

impl ModelBasedLaw {
    pub fn new(law: Law, p: &Parameters, samples: usize, weights: Weights) -> Result<Self, String> {
        for (name, value) in [
            ("errorWeight", weights.error),
            ("changeWeight", weights.change),
            ("stimulationChangeWeight", weights.stimulation_change),
            ("gradientStep", weights.gradient_step),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(format!(
                    "parameter {name} must be a finite number >= 0, got {value}"
                ));
            }
        }
        let model = LiftedModel::new(p, samples)?;
        let g = &model.position;
        let gs = &model.stimulation;
        let n = samples;
        let hessian = weights.error * g.transpose() * g
            + weights.change * DMatrix::identity(n, n)
            + weights.stimulation_change * gs.transpose() * gs;
        let singular = || {
            "the norm-optimal law needs changeWeight > 0 (or a lifted model of full rank): its Hessian is singular"
                .to_string()
        };
        let gain = match law {
            Law::NormOptimal | Law::Constrained => {
                let cholesky = hessian.clone().cholesky().ok_or_else(singular)?;
                cholesky.solve(&(weights.error * g.transpose()))
            }
            _ => DMatrix::zeros(0, 0),
        };
        // the constrained law's QP: H factored once, the bounded rows [G_s; G_v]
        let qp = if law == Law::Constrained {
            let mut rows = DMatrix::zeros(2 * n, n);
            rows.rows_mut(0, n).copy_from(&model.stimulation);
            rows.rows_mut(n, n).copy_from(&model.velocity);
            Some(RowBoundedQp::new(&hessian, rows).map_err(|_| singular())?)
        } else {
            None
        };
        Ok(ModelBasedLaw {
            law,
            model,
            gain,
            hessian,
            qp,
            weights,
        })
    }

    /// K of the norm-optimal law (dU = K e); empty for the gradient law.
    pub fn gain_matrix(&self) -> &DMatrix<f64> {
        &self.gain
    }

    /// The unconstrained change of the learned offset for the error of trial k.
    pub fn change(&self, error: &[f64]) -> DVector<f64> {
        let e = DVector::from_column_slice(error);
        match self.law {
            Law::Gradient => self.weights.gradient_step * self.model.position.tr_mul(&e),
            _ => &self.gain * e,
        }
    }

    /// The QP's linear term for the error of trial k: -(q G' e).
    fn linear_term(&self, error: &[f64]) -> DVector<f64> {
        -(self.weights.error
            * self
                .model
                .position
                .tr_mul(&DVector::from_column_slice(error)))
    }

    /// The constrained change: min 1/2 dU' H dU - (q G' e)' dU subject to
    /// |s_k + G_s dU| <= stimulation_limit and |v_k + G_v dU| <= velocity_limit, solved by
    /// the dual active-set method of [`crate::active_set`] on H factored once,
    /// warm-started from `warm` (the previous update's active bounds). When the problem
    /// is infeasible (trial k itself broke a bound the model cannot undo), or the solver
    /// runs out of its `budget`, the change is 0.
    pub fn constrained_change(
        &self,
        problem: &ConstrainedProblem,
        warm: &[ActiveBound],
        budget: Budget,
    ) -> (DVector<f64>, QpOutcome) {
        self.constrained_change_within(problem, None, warm, budget)
    }

    /// [`constrained_change`](Self::constrained_change) with the stimulation's bounds
    /// given per sample, low_i <= s_k(i) + (G_s dU)(i) <= high_i, in place of
    /// +-stimulation_limit where `bounds` is given (the whole muscle behind the
    /// linearisation: the torque demand it can give at each sample, from none to full
    /// stimulation). A sample of trial k outside its bounds widens them to itself, so
    /// that no change stays feasible.
    pub fn constrained_change_within(
        &self,
        problem: &ConstrainedProblem,
        bounds: Option<StimulationBounds>,
        warm: &[ActiveBound],
        budget: Budget,
    ) -> (DVector<f64>, QpOutcome) {
        let ConstrainedProblem {
            error,
            stimulation,
            velocity,
            stimulation_limit,
            velocity_limit,
        } = *problem;
        let n = error.len();
        let Some(qp) = &self.qp else {
            let outcome = QpOutcome {
                status: Status::Infeasible,
                steps: 0,
                work: 0,
                active: Vec::new(),
            };
            return (DVector::zeros(n), outcome);
        };
        let (mut lower, mut upper) = (Vec::with_capacity(2 * n), Vec::with_capacity(2 * n));
        match bounds {
            Some(StimulationBounds { low, high }) if low.len() == n && high.len() == n => {
                for ((value, low), high) in stimulation.iter().zip(low).zip(high) {
                    let (low, high) = (low.max(-stimulation_limit), high.min(stimulation_limit));
                    lower.push(low.min(*value) - value);
                    upper.push(high.max(*value) - value);
                }
            }
            _ => {
                for value in stimulation {
                    lower.push(-stimulation_limit - value);
                    upper.push(stimulation_limit - value);
                }
            }
        }
        for value in velocity {
            lower.push(-velocity_limit - value);
            upper.push(velocity_limit - value);
        }
        let solution = qp.solve(&self.linear_term(error), &lower, &upper, warm, budget);
        let outcome = QpOutcome {
            status: solution.status,
            steps: solution.steps,
            work: solution.work,
            active: solution.active,
        };
        if outcome.solved() && solution.x.iter().all(|x| x.is_finite()) {
            (solution.x, outcome)
        } else {
            (DVector::zeros(n), outcome)
        }
    }

    /// The objective 1/2 dU' H dU + c' dU of a change, for comparing solutions.
    pub fn constrained_objective(&self, error: &[f64], change: &DVector<f64>) -> f64 {
        0.5 * change.dot(&(&self.hessian * change)) + self.linear_term(error).dot(change)
    }

    /// The same constrained change solved from scratch by Clarabel's interior-point
    /// method (and polished on its active set): the reference the tests and the
    /// benchmark compare the active-set solver with.
    #[cfg(any(test, feature = "reference-solver"))]
    pub fn reference_constrained_change(
        &self,
        problem: &ConstrainedProblem,
    ) -> Option<ReferenceSolution> {
        self.clarabel_change(problem, true)
    }

    /// Clarabel with its default settings and no polishing: what the constrained law
    /// solved inside the FMU before the active-set solver (for `fes-ilc bench`).
    #[cfg(any(test, feature = "reference-solver"))]
    pub fn clarabel_change_as_before(&self, problem: &ConstrainedProblem) -> Option<DVector<f64>> {
        self.clarabel_change(problem, false).map(|r| r.raw)
    }

    #[cfg(any(test, feature = "reference-solver"))]
    fn clarabel_change(
        &self,
        problem: &ConstrainedProblem,
        reference: bool,
    ) -> Option<ReferenceSolution> {
        let ConstrainedProblem {
            error,
            stimulation,
            velocity,
            stimulation_limit,
            velocity_limit,
        } = *problem;
        use clarabel::algebra::CscMatrix;
        use clarabel::solver::{
            DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
        };
        let n = error.len();
        let linear = self.linear_term(error);
        let upper = |m: &DMatrix<f64>| {
            let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
            for j in 0..m.ncols() {
                for i in 0..=j.min(m.nrows() - 1) {
                    let v = m[(i, j)];
                    if v != 0.0 {
                        rowval.push(i);
                        nzval.push(v);
                    }
                }
                colptr.push(rowval.len());
            }
            CscMatrix::new(m.nrows(), m.ncols(), colptr, rowval, nzval)
        };
        // A = [G_s; -G_s; G_v; -G_v], b = [M - s; M + s; V - v; V + v]
        let blocks = [
            (&self.model.stimulation, 1.0),
            (&self.model.stimulation, -1.0),
            (&self.model.velocity, 1.0),
            (&self.model.velocity, -1.0),
        ];
        let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
        for j in 0..n {
            for (k, (m, sign)) in blocks.iter().enumerate() {
                for i in 0..n {
                    let v = m[(i, j)];
                    if v != 0.0 {
                        rowval.push(k * n + i);
                        nzval.push(sign * v);
                    }
                }
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(4 * n, n, colptr, rowval, nzval);
        let mut b = Vec::with_capacity(4 * n);
        b.extend(stimulation.iter().map(|s| stimulation_limit - s));
        b.extend(stimulation.iter().map(|s| stimulation_limit + s));
        b.extend(velocity.iter().map(|v| velocity_limit - v));
        b.extend(velocity.iter().map(|v| velocity_limit + v));
        // tolerances tightened from Clarabel's defaults (1e-8), which leave the solution
        // up to 1e-2 relative off on these problems (H's smallest eigenvalues are
        // changeWeight = 1e-5)
        let tolerance = if reference { 1e-11 } else { 1e-8 };
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(tolerance)
            .tol_gap_rel(tolerance)
            .tol_feas(tolerance)
            .max_iter(if reference { 400 } else { 200 })
            .build()
            .ok()?;
        let cones = [SupportedConeT::NonnegativeConeT(4 * n)];
        let p = upper(&self.hessian);
        let mut solver =
            DefaultSolver::new(&p, linear.as_slice(), &a, &b, &cones, settings).ok()?;
        solver.solve();
        let solved = matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        );
        if !(solved && solver.solution.x.iter().all(|x| x.is_finite())) {
            return None;
        }
        let raw = DVector::from_vec(solver.solution.x.clone());
        if !reference {
            return Some(ReferenceSolution {
                raw,
                polished: None,
            });
        }
        // polished on Clarabel's active set (as OSQP polishes): the equality-constrained
        // QP of the bounds Clarabel finds tight, solved exactly by LU of its KKT matrix.
        // The interior point's own accuracy leaves the solution uncertain by up to about
        // 2.5e-4 relative along H's flattest directions (eigenvalues near changeWeight);
        // the polished one is exact to rounding once its active set is right: every
        // bound kept, every multiplier >= 0
        let dense = DMatrix::from_fn(4 * n, n, |i, j| {
            let (m, sign) = blocks[i / n];
            sign * m[(i % n, j)]
        });
        let slack = DVector::from_column_slice(&b) - &dense * &raw;
        let scale = |i: usize| {
            if i < 2 * n {
                stimulation_limit
            } else {
                velocity_limit
            }
        };
        // a bound is active where its multiplier exceeds its slack (complementarity);
        // where the set so found leaves a bound broken, or a multiplier negative, the
        // set is corrected one bound at a time (a primal active-set refinement on the
        // full KKT matrix, at most 4 N corrections)
        let dual = &solver.solution.z;
        let mut tight: Vec<usize> = (0..4 * n)
            .filter(|&i| dual[i] > slack[i].max(0.0))
            .collect();
        let mut polished = None;
        for _ in 0..4 * n {
            let q = tight.len();
            let mut kkt = DMatrix::zeros(n + q, n + q);
            kkt.view_mut((0, 0), (n, n)).copy_from(&self.hessian);
            let mut rhs = DVector::zeros(n + q);
            rhs.rows_mut(0, n).copy_from(&(-&linear));
            for (k, &i) in tight.iter().enumerate() {
                for j in 0..n {
                    kkt[(n + k, j)] = dense[(i, j)];
                    kkt[(j, n + k)] = dense[(i, j)];
                }
                rhs[n + k] = b[i];
            }
            let Some(solution) = kkt.lu().solve(&rhs) else {
                break;
            };
            let x = solution.rows(0, n).into_owned();
            let lowest = (0..q).min_by(|&k, &l| solution[n + k].total_cmp(&solution[n + l]));
            if let Some(k) = lowest.filter(|&k| solution[n + k] < -1e-12) {
                tight.remove(k);
                continue;
            }
            let residual = DVector::from_column_slice(&b) - &dense * &x;
            let broken = (0..4 * n)
                .filter(|i| !tight.contains(i))
                .map(|i| (i, -residual[i] / scale(i)))
                .filter(|(_, v)| *v > 1e-10)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            match broken {
                Some((i, _)) => tight.push(i),
                None => {
                    polished = x.iter().all(|v| v.is_finite()).then_some(x);
                    break;
                }
            }
        }
        Some(ReferenceSolution { raw, polished })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parameters() -> Parameters {
        Parameters::default()
    }

    const N: usize = 201;

    #[test]
    fn every_column_of_the_lifted_model_is_its_impulse_response() {
        let p = parameters();
        let m = LiftedModel::new(&p, N).unwrap();
        for j in [0, 1, 7, 100, 199, 200] {
            let mut impulse = vec![0.0; N];
            impulse[j] = 1.0;
            let r = simulate(&p, N, &impulse, false).unwrap();
            for i in 0..N {
                assert!(
                    (m.position[(i, j)] - r.position[i]).abs() <= 1e-12,
                    "G[{i},{j}]"
                );
                assert!(
                    (m.stimulation[(i, j)] - r.stimulation[i]).abs() <= 1e-12,
                    "G_s[{i},{j}]"
                );
                assert!(
                    (m.velocity[(i, j)] - r.velocity[i]).abs() <= 1e-12,
                    "G_v[{i},{j}]"
                );
            }
        }
        // the plant has no direct feedthrough: y_i depends on U_j for j < i only
        for i in 0..N {
            assert_eq!(m.position[(i, i)], 0.0);
        }
        // superposition: the loop with the reference and an offset is the sum
        let offset: Vec<f64> = (0..N).map(|i| (i as f64 * 0.1).sin() * 1e-3).collect();
        let both = simulate(&p, N, &offset, true).unwrap();
        let reference = simulate(&p, N, &vec![0.0; N], true).unwrap();
        let predicted =
            DVector::from_vec(reference.position) + &m.position * DVector::from_vec(offset);
        for i in 0..N {
            assert!((both.position[i] - predicted[i]).abs() <= 1e-12);
        }
    }

    #[test]
    fn the_norm_optimal_update_is_the_closed_form_minimiser() {
        let p = parameters();
        let w = Weights::default();
        let law = ModelBasedLaw::new(Law::NormOptimal, &p, N, w).unwrap();
        let e: Vec<f64> = (0..N).map(|i| 1e-3 * (i as f64 / 20.0).cos()).collect();
        let du = law.change(&e);
        // the gradient of q|e - G dU|^2 + r|dU|^2 + s|G_s dU|^2 vanishes at dU
        let g = &law.model.position;
        let gs = &law.model.stimulation;
        let ev = DVector::from_vec(e);
        let gradient = -w.error * g.transpose() * (&ev - g * &du)
            + w.change * &du
            + w.stimulation_change * gs.transpose() * (gs * &du);
        assert!(
            gradient.amax() <= 1e-12 * (1.0 + du.amax()),
            "{}",
            gradient.amax()
        );
        // and it lowers the objective against any nearby change
        let j = |d: &DVector<f64>| {
            w.error * (&ev - g * d).norm_squared()
                + w.change * d.norm_squared()
                + w.stimulation_change * (gs * d).norm_squared()
        };
        let mut other = du.clone();
        other[50] += 1e-4;
        assert!(j(&du) < j(&other));
    }

    #[test]
    fn the_constrained_update_keeps_the_bounds_and_equals_the_unconstrained_when_none_is_active() {
        let p = parameters();
        let law = ModelBasedLaw::new(Law::Constrained, &p, N, Weights::default()).unwrap();
        let e: Vec<f64> = (0..N).map(|i| 2e-3 * (i as f64 / 30.0).sin()).collect();
        let (s0, v0) = (vec![0.0; N], vec![0.0; N]);
        // loose bounds: the unconstrained solution
        let (du, outcome) = law.constrained_change(
            &ConstrainedProblem {
                error: &e,
                stimulation: &s0,
                velocity: &v0,
                stimulation_limit: 1e6,
                velocity_limit: 1e6,
            },
            &[],
            Budget::work(u64::MAX),
        );
        assert!(outcome.solved());
        let free = law.change(&e);
        assert!(
            (&du - &free).amax() <= 1e-6 * free.amax(),
            "{}",
            (&du - &free).amax()
        );
        // bounds at half of what the free change asks for: active, and never violated
        // by more than the solver's tolerance
        let (limit_s, limit_v) = (
            0.5 * (&law.model.stimulation * &free).amax(),
            0.5 * (&law.model.velocity * &free).amax(),
        );
        let (du, outcome) = law.constrained_change(
            &ConstrainedProblem {
                error: &e,
                stimulation: &s0,
                velocity: &v0,
                stimulation_limit: limit_s,
                velocity_limit: limit_v,
            },
            &[],
            Budget::work(u64::MAX),
        );
        assert!(outcome.solved());
        let s = &law.model.stimulation * &du;
        let v = &law.model.velocity * &du;
        assert!(s.amax() <= limit_s * (1.0 + 1e-6), "{}", s.amax());
        assert!(v.amax() <= limit_v * (1.0 + 1e-6), "{}", v.amax());
        assert!(
            free.iter()
                .zip(du.iter())
                .any(|(a, b)| (a - b).abs() > 1e-6),
            "a bound was active"
        );
    }

    /// Bounds given per sample, low = c - L and high = c + L about a centre c that moves
    /// from sample to sample, are the symmetric bound L on the stimulation s - c: the
    /// change equals that problem's, solved by Clarabel from scratch (independent of
    /// the active-set solver) within 1e-9 relative, and keeps every sample's bounds.
    #[test]
    fn per_sample_bounds_are_the_symmetric_bound_about_their_centre() {
        let p = parameters();
        let law = ModelBasedLaw::new(Law::Constrained, &p, N, Weights::default()).unwrap();
        let e: Vec<f64> = (0..N).map(|i| 2e-3 * (i as f64 / 30.0).sin()).collect();
        let s: Vec<f64> = (0..N).map(|i| 0.05 * (i as f64 / 17.0).cos()).collect();
        let v0 = vec![0.0; N];
        let free = law.change(&e);
        let reach = (&law.model.stimulation * &free).amax();
        let limit = 0.4 * reach;
        // centres within limit of s, so that no change is feasible
        let centre: Vec<f64> = s
            .iter()
            .enumerate()
            .map(|(i, x)| x + 0.5 * limit * (i as f64 / 11.0).sin())
            .collect();
        let low: Vec<f64> = centre.iter().map(|c| c - limit).collect();
        let high: Vec<f64> = centre.iter().map(|c| c + limit).collect();
        let problem = ConstrainedProblem {
            error: &e,
            stimulation: &s,
            velocity: &v0,
            stimulation_limit: 1e6,
            velocity_limit: 1e6,
        };
        let (du, outcome) = law.constrained_change_within(
            &problem,
            Some(StimulationBounds {
                low: &low,
                high: &high,
            }),
            &[],
            Budget::work(u64::MAX),
        );
        assert!(outcome.solved());
        assert!(!outcome.active.is_empty(), "no bound was active");
        let shifted: Vec<f64> = s.iter().zip(&centre).map(|(x, c)| x - c).collect();
        let symmetric = ConstrainedProblem {
            stimulation: &shifted,
            stimulation_limit: limit,
            ..problem
        };
        let reference = law.reference_constrained_change(&symmetric).unwrap();
        let reference = reference.polished.unwrap_or(reference.raw);
        let difference = (&du - &reference).amax();
        assert!(
            difference <= 1e-9 * reference.amax(),
            "{difference:e} against {:e}",
            reference.amax()
        );
        let next = DVector::from_column_slice(&s) + &law.model.stimulation * &du;
        for i in 0..N {
            assert!(
                next[i] >= low[i] - 1e-9 * limit && next[i] <= high[i] + 1e-9 * limit,
                "sample {i}: {} outside [{}, {}]",
                next[i],
                low[i],
                high[i]
            );
        }
        // no bounds given: the symmetric problem's change, bit for bit
        let (plain, _) = law.constrained_change(&problem, &[], Budget::work(u64::MAX));
        let (none, _) = law.constrained_change_within(&problem, None, &[], Budget::work(u64::MAX));
        assert_eq!(plain, none);
    }
}
