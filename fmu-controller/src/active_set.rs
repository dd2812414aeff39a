//! A dense dual active-set QP solver (Goldfarb and Idnani, 1983, in its range-space
//! form) for the constrained learning law:
//!
//! ```text
//! minimise 1/2 x' H x + c' x   subject to   lower_i <= d_i' x <= upper_i,  i = 1..m
//! ```
//!
//! with H symmetric positive definite and fixed, and the rows d_i fixed, while c and the
//! bounds change from one problem to the next (from trial to trial). Everything that
//! depends on H and the rows only is computed once, in [`RowBoundedQp::new`]: the
//! Cholesky factor of H, U = H^-1 D' and S = D H^-1 D' (m x m). A solve then works in
//! the row space only: the unconstrained minimiser x0 = -H^-1 c costs two triangular
//! solves, y = D x is kept up to date through the columns of S, and each step of the
//! method costs O(m q + q^2) for q active constraints (the Cholesky factor of the
//! active block of S is extended by one column when a constraint is added and
//! re-triangularised by Givens rotations when one is dropped). The primal solution is
//! rebuilt once at the end, x = x0 + U_W lambda_W.
//!
//! Why a dual method: it starts from the unconstrained minimiser (the norm-optimal
//! update, which is most often already feasible or nearly so) and adds the most violated
//! bound at a time, so it ends after as many additions as the solution has active
//! bounds; it needs no feasible starting point (an interior-point method needs many
//! factorisations of a changing KKT matrix instead), and it finds infeasibility as a
//! violated bound that no step can reduce. It is warm-started from the previous
//! problem's active set: those bounds are made active at once (the ones whose
//! multipliers come out negative are dropped), which is a valid dual-feasible start.
//!
//! The method ends after a bounded number of steps ([`Budget`]); when the budget runs
//! out the problem is reported as [`Status::BudgetExceeded`] and no solution is given.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// One active bound: the row, and which of its two bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ActiveBound {
    pub row: usize,
    pub upper: bool,
}

impl ActiveBound {
    /// The sign of the constraint's normal in the ">=" form GI works with: the lower
    /// bound is d' x >= lower (+d), the upper bound -d' x >= -upper (-d).
    fn sign(self) -> f64 {
        if self.upper { -1.0 } else { 1.0 }
    }
}

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    Solved,
    /// a bound is violated and no step can reduce the violation
    Infeasible,
    /// the step budget ran out first
    BudgetExceeded,
}

/// What a solve may spend: `work` multiply-adds (counted, so that where the budget
/// ends does not depend on the machine), and optionally a wall-clock deadline (so that
/// a slow machine cannot overrun either). A step with q active bounds costs about
/// m (q + 3) + q^2 multiply-adds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Budget {
    pub work: u64,
    pub deadline: Option<std::time::Instant>,
}

impl Budget {
    /// `work` multiply-adds, no deadline.
    pub fn work(work: u64) -> Budget {
        Budget {
            work,
            deadline: None,
        }
    }
}

/// What a solve returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    pub status: Status,
    /// the minimiser (zeros unless solved)
    pub x: DVector<f64>,
    /// the active bounds at the solution, for the next problem's warm start
    pub active: Vec<ActiveBound>,
    /// the multipliers of `active`
    pub multipliers: Vec<f64>,
    /// the steps taken (additions and drops, the warm start's included)
    pub steps: u32,
    /// the multiply-adds spent, as [`Budget::work`] counts them
    pub work: u64,
}

/// The fixed part of the problem, factored once.
#[derive(Clone, Debug, PartialEq)]
pub struct RowBoundedQp {
    /// the lower Cholesky factor of H
    factor: DMatrix<f64>,
    rows: DMatrix<f64>,
    /// U = H^-1 D' (n x m)
    inverse_rows: DMatrix<f64>,
    /// S = D H^-1 D' (m x m)
    coupling: DMatrix<f64>,
}

/// The upper Cholesky factor R of the active block of S (S_WW = R' R), by columns:
/// column j holds R[0..=j, j].
#[derive(Default)]
struct ActiveFactor {
    columns: Vec<Vec<f64>>,
}

impl ActiveFactor {
    /// w = R'^-1 b (forward substitution)
    fn forward(&self, b: &[f64], w: &mut Vec<f64>) {
        w.clear();
        for (j, column) in self.columns.iter().enumerate() {
            let mut v = b[j];
            for (i, wi) in w.iter().enumerate() {
                v -= column[i] * wi;
            }
            w.push(v / column[j]);
        }
    }

    /// r = R^-1 w (back substitution), in place
    fn backward(&self, w: &mut [f64]) {
        let q = self.columns.len();
        for i in (0..q).rev() {
            let mut v = w[i];
            for j in i + 1..q {
                v -= self.columns[j][i] * w[j];
            }
            w[i] = v / self.columns[i][i];
        }
    }

    fn push(&mut self, mut w: Vec<f64>, diagonal: f64) {
        w.push(diagonal);
        self.columns.push(w);
    }

    /// Remove column k and re-triangularise with Givens rotations.
    fn remove(&mut self, k: usize) {
        self.columns.remove(k);
        let q = self.columns.len();
        for j in k..q {
            // column j has entries 0..=j+1; zero its entry j+1 against entry j
            let (a, b) = (self.columns[j][j], self.columns[j][j + 1]);
            let radius = a.hypot(b);
            let (c, s) = if radius == 0.0 {
                (1.0, 0.0)
            } else {
                (a / radius, b / radius)
            };
            for column in &mut self.columns[j..] {
                let (x, y) = (column[j], column[j + 1]);
                column[j] = c * x + s * y;
                column[j + 1] = -s * x + c * y;
            }
            self.columns[j].truncate(j + 1);
            // keep the diagonal positive
            if self.columns[j][j] < 0.0 {
                for column in &mut self.columns[j..] {
                    column[j] = -column[j];
                }
            }
        }
    }
}

/// Relative size under which a new bound's normal counts as dependent on the active ones.
const DEPENDENCE: f64 = 1e-12;

impl RowBoundedQp {
    /// H (n x n, symmetric positive definite) and the rows D (m x n).
    pub fn new(hessian: &DMatrix<f64>, rows: DMatrix<f64>) -> Result<RowBoundedQp, String> {
        let n = hessian.nrows();
        if hessian.ncols() != n || rows.ncols() != n {
            return Err(format!(
                "the QP's Hessian is {}x{} and its rows have {} columns",
                hessian.nrows(),
                hessian.ncols(),
                rows.ncols()
            ));
        }
        let cholesky = hessian
            .clone()
            .cholesky()
            .ok_or("the QP's Hessian is not positive definite")?;
        let inverse_rows = cholesky.solve(&rows.transpose());
        let coupling = &rows * &inverse_rows;
        if !coupling.iter().all(|v| v.is_finite()) {
            return Err("the QP's matrices are not finite".into());
        }
        Ok(RowBoundedQp {
            factor: cholesky.l(),
            rows,
            inverse_rows,
            coupling,
        })
    }

    pub fn variables(&self) -> usize {
        self.rows.ncols()
    }

    pub fn constraint_rows(&self) -> usize {
        self.rows.nrows()
    }

    /// x0 = -H^-1 c
    fn unconstrained(&self, linear: &DVector<f64>) -> DVector<f64> {
        let mut x = -linear;
        let l = &self.factor;
        let n = x.len();
        for i in 0..n {
            let mut v = x[i];
            for j in 0..i {
                v -= l[(i, j)] * x[j];
            }
            x[i] = v / l[(i, i)];
        }
        for i in (0..n).rev() {
            let mut v = x[i];
            for j in i + 1..n {
                v -= l[(j, i)] * x[j];
            }
            x[i] = v / l[(i, i)];
        }
        x
    }

    /// Solve for the linear term `linear` (c) and the bounds, warm-started from `warm`.
    /// `lower[i] <= upper[i]` is the caller's to keep (a row with lower > upper is
    /// infeasible and reported so).
    pub fn solve(
        &self,
        linear: &DVector<f64>,
        lower: &[f64],
        upper: &[f64],
        warm: &[ActiveBound],
        budget: Budget,
    ) -> Solution {
        let (n, m) = (self.variables(), self.constraint_rows());
        assert!(linear.len() == n && lower.len() == m && upper.len() == m);
        let s = &self.coupling;
        let x0 = self.unconstrained(linear);
        let mut y = &self.rows * &x0;
        // the tolerance on a bound: relative to the row's band and to the row's reach
        let tolerance: Vec<f64> = (0..m)
            .map(|i| 1e-9 * (upper[i] - lower[i]).abs().max(1e-300) + 1e-14 * s[(i, i)].sqrt())
            .collect();
        let slack = |y: &DVector<f64>, b: ActiveBound| {
            if b.upper {
                upper[b.row] - y[b.row]
            } else {
                y[b.row] - lower[b.row]
            }
        };
        let mut active: Vec<ActiveBound> = Vec::new();
        let mut multipliers: Vec<f64>;
        let mut factor = ActiveFactor::default();
        let mut steps = 0u32;
        let mut work = (n * n + m * n) as u64;
        let mut w = Vec::new();
        let mut coupling_wp = Vec::new();
        let failed = |status, steps, work| Solution {
            status,
            x: DVector::zeros(n),
            active: Vec::new(),
            multipliers: Vec::new(),
            steps,
            work,
        };

        // warm start: the previous active bounds made active at once
        let mut is_active = vec![false; m];
        for &b in warm {
            if b.row >= m || is_active[b.row] {
                continue;
            }
            coupling_wp.clear();
            coupling_wp.extend(
                active
                    .iter()
                    .map(|a| a.sign() * b.sign() * s[(a.row, b.row)]),
            );
            factor.forward(&coupling_wp, &mut w);
            let reach = s[(b.row, b.row)] - w.iter().map(|v| v * v).sum::<f64>();
            if reach <= DEPENDENCE * s[(b.row, b.row)] || reach <= 0.0 {
                continue;
            }
            factor.push(w.clone(), reach.sqrt());
            active.push(b);
            is_active[b.row] = true;
        }
        // their multipliers make them tight: S_WW lambda = -slack(x0)_W; a negative one
        // is dropped, the most negative first, until all are >= 0
        loop {
            steps += 1;
            work += (active.len() * active.len()) as u64;
            let rhs: Vec<f64> = active.iter().map(|b| -slack(&y, *b)).collect();
            factor.forward(&rhs, &mut w);
            factor.backward(&mut w);
            match w
                .iter()
                .enumerate()
                .filter(|(_, l)| **l < 0.0)
                .min_by(|a, b| a.1.total_cmp(b.1))
            {
                Some((k, _)) => {
                    is_active[active[k].row] = false;
                    active.remove(k);
                    factor.remove(k);
                }
                None => {
                    multipliers = w.clone();
                    break;
                }
            }
        }
        for (b, l) in active.iter().zip(&multipliers) {
            y.axpy(b.sign() * l, &s.column(b.row), 1.0);
        }

        loop {
            // step 1: the most violated bound
            let mut worst: Option<(ActiveBound, f64)> = None;
            for row in 0..m {
                if is_active[row] {
                    continue;
                }
                for upper_bound in [false, true] {
                    let b = ActiveBound {
                        row,
                        upper: upper_bound,
                    };
                    let v = -slack(&y, b);
                    if v > tolerance[row] && worst.is_none_or(|(_, w)| v > w) {
                        worst = Some((b, v));
                    }
                }
            }
            let Some((p, _)) = worst else {
                let mut x = x0;
                for (b, l) in active.iter().zip(&multipliers) {
                    x.axpy(b.sign() * l, &self.inverse_rows.column(b.row), 1.0);
                }
                return Solution {
                    status: Status::Solved,
                    x,
                    active,
                    multipliers,
                    steps,
                    work,
                };
            };
            let mut added_multiplier = 0.0;
            // step 2: move towards p's bound until it is tight, dropping the bounds whose
            // multipliers reach 0 on the way
            loop {
                steps += 1;
                let q = active.len() as u64;
                work += m as u64 * (q + 3) + q * q;
                if work > budget.work
                    || budget
                        .deadline
                        .is_some_and(|d| std::time::Instant::now() >= d)
                {
                    return failed(Status::BudgetExceeded, steps, work);
                }
                coupling_wp.clear();
                coupling_wp.extend(
                    active
                        .iter()
                        .map(|a| a.sign() * p.sign() * s[(a.row, p.row)]),
                );
                factor.forward(&coupling_wp, &mut w);
                let reach = s[(p.row, p.row)] - w.iter().map(|v| v * v).sum::<f64>();
                let forward = w.clone();
                let mut r = w.clone();
                factor.backward(&mut r);
                let dependent = reach <= DEPENDENCE * s[(p.row, p.row)];
                // partial step: the first active multiplier to reach 0
                let mut partial: Option<(usize, f64)> = None;
                for (k, (rk, lk)) in r.iter().zip(&multipliers).enumerate() {
                    if *rk > 0.0 {
                        let t = lk / rk;
                        if partial.is_none_or(|(_, best)| t < best) {
                            partial = Some((k, t));
                        }
                    }
                }
                let full = if dependent {
                    None
                } else {
                    Some(-slack(&y, p) / reach)
                };
                let (t, drop) = match (partial, full) {
                    (None, None) => return failed(Status::Infeasible, steps, work),
                    (Some((k, t1)), Some(t2)) if t1 < t2 => (t1, Some(k)),
                    (Some((k, t1)), None) => (t1, Some(k)),
                    (_, Some(t2)) => (t2, None),
                };
                if !dependent {
                    // y += t D z, D z = sigma_p S[:, p] - sum_k r_k sigma_k S[:, k]
                    y.axpy(t * p.sign(), &s.column(p.row), 1.0);
                    for (a, rk) in active.iter().zip(&r) {
                        y.axpy(-t * rk * a.sign(), &s.column(a.row), 1.0);
                    }
                }
                for (l, rk) in multipliers.iter_mut().zip(&r) {
                    *l -= t * rk;
                }
                added_multiplier += t;
                match drop {
                    None => {
                        factor.push(forward, reach.sqrt());
                        active.push(p);
                        multipliers.push(added_multiplier);
                        is_active[p.row] = true;
                        break;
                    }
                    Some(k) => {
                        is_active[active[k].row] = false;
                        active.remove(k);
                        multipliers.remove(k);
                        factor.remove(k);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// a small dense problem, checked against its KKT conditions
    fn kkt_residual(
        h: &DMatrix<f64>,
        d: &DMatrix<f64>,
        c: &DVector<f64>,
        lower: &[f64],
        upper: &[f64],
        solution: &Solution,
    ) -> f64 {
        let x = &solution.x;
        let mut gradient = h * x + c;
        for (b, l) in solution.active.iter().zip(&solution.multipliers) {
            assert!(*l >= -1e-12, "multiplier {l}");
            gradient.axpy(-b.sign() * l, &d.row(b.row).transpose(), 1.0);
        }
        let y = d * x;
        for i in 0..y.len() {
            assert!(
                y[i] >= lower[i] - 1e-9 && y[i] <= upper[i] + 1e-9,
                "row {i}"
            );
        }
        gradient.amax()
    }

    #[test]
    fn a_small_problem_meets_its_optimality_conditions() {
        let h = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 3.0, 0.5, 0.0, 0.5, 2.0]);
        let d = DMatrix::from_row_slice(2, 3, &[1.0, 1.0, 0.0, 0.0, 1.0, -1.0]);
        let qp = RowBoundedQp::new(&h, d.clone()).unwrap();
        let c = DVector::from_vec(vec![-8.0, -6.0, 1.0]);
        let (lower, upper) = ([-1.0, -0.5], [1.0, 0.5]);
        let solution = qp.solve(&c, &lower, &upper, &[], Budget::work(1_000_000));
        assert_eq!(solution.status, Status::Solved);
        assert!(
            !solution.active.is_empty(),
            "the unconstrained minimiser breaks a bound"
        );
        assert!(kkt_residual(&h, &d, &c, &lower, &upper, &solution) <= 1e-12);
        // warm-started from its own active set, the same solution in fewer steps
        let again = qp.solve(
            &c,
            &lower,
            &upper,
            &solution.active,
            Budget::work(1_000_000),
        );
        assert!((&again.x - &solution.x).amax() <= 1e-12);
        assert!(again.steps <= solution.steps);
        // a budget of one step is not enough
        let short = qp.solve(&c, &lower, &upper, &[], Budget::work(1));
        assert_eq!(short.status, Status::BudgetExceeded);
    }

    #[test]
    fn a_row_with_no_reach_outside_its_bounds_is_infeasible() {
        let h = DMatrix::identity(2, 2);
        let d = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
        let qp = RowBoundedQp::new(&h, d).unwrap();
        let c = DVector::from_vec(vec![1.0, 1.0]);
        // row 1 is 0 whatever x is, and its bounds exclude 0
        let solution = qp.solve(&c, &[-1.0, 0.5], &[1.0, 1.0], &[], Budget::work(1_000_000));
        assert_eq!(solution.status, Status::Infeasible);
    }

    #[test]
    fn dropping_a_column_keeps_the_factor_of_the_remaining_block() {
        // S = A' A for a random-ish A; remove column 1 and compare with a fresh factor
        let a = DMatrix::from_fn(6, 4, |i, j| {
            ((i * 7 + j * 3) % 5) as f64 - 2.0 + 0.1 * j as f64
        });
        let s = a.transpose() * &a;
        let mut factor = ActiveFactor::default();
        let mut w = Vec::new();
        for j in 0..4 {
            let b: Vec<f64> = (0..j).map(|i| s[(i, j)]).collect();
            factor.forward(&b, &mut w);
            let d = (s[(j, j)] - w.iter().map(|v| v * v).sum::<f64>()).sqrt();
            factor.push(w.clone(), d);
        }
        factor.remove(1);
        let keep = [0, 2, 3];
        for (jj, &j) in keep.iter().enumerate() {
            for (ii, &i) in keep.iter().enumerate() {
                let rr: f64 = (0..=ii.min(jj))
                    .map(|k| factor.columns[ii][k] * factor.columns[jj][k])
                    .sum();
                assert!(
                    (rr - s[(i, j)]).abs() <= 1e-10,
                    "({i},{j}) {rr} {}",
                    s[(i, j)]
                );
            }
        }
    }
}
