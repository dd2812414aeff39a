//! The task's reference trajectory: a straight line in the task plane (eqs 20 to 22).

use serde::{Deserialize, Serialize};

/// How the reference moves along the line during a trial.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Profile {
    /// Constant velocity (a ramp from 0 to the line's length), as in the paper.
    Ramp,
    /// Minimum-jerk: 10 s^3 - 15 s^4 + 6 s^5 of the normalised time s.
    MinimumJerk,
}

impl Profile {
    pub fn from_index(index: i32) -> Profile {
        if index == 1 {
            Profile::MinimumJerk
        } else {
            Profile::Ramp
        }
    }
}

/// A line from (x1, y1) to (x2, y2) traversed in `duration` seconds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskLine {
    pub start: (f64, f64),
    pub end: (f64, f64),
    pub duration: f64,
    pub profile: Profile,
}

impl TaskLine {
    /// Eq 20: the line's length, the range of the reference (0.2828 m by default).
    pub fn magnitude(&self) -> f64 {
        ((self.end.0 - self.start.0).powi(2) + (self.end.1 - self.start.1).powi(2)).sqrt()
    }

    /// Distance along the line at time t of the trial (m).
    pub fn along(&self, t: f64) -> f64 {
        let s = (t / self.duration).clamp(0.0, 1.0);
        let shape = match self.profile {
            Profile::Ramp => s,
            Profile::MinimumJerk => s * s * s * (10.0 - 15.0 * s + 6.0 * s * s),
        };
        self.magnitude() * shape
    }

    /// The task-plane point at distance `d` along the line.
    pub fn point(&self, d: f64) -> (f64, f64) {
        let m = self.magnitude();
        let (ux, uy) = (
            (self.end.0 - self.start.0) / m,
            (self.end.1 - self.start.1) / m,
        );
        (self.start.0 + d * ux, self.start.1 + d * uy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_line_spans_paper_range() {
        let line = TaskLine {
            start: (0.0, 0.1),
            end: (0.2, 0.3),
            duration: 10.0,
            profile: Profile::Ramp,
        };
        assert!((line.magnitude() - 0.2828).abs() < 5e-5);
        assert_eq!(line.along(0.0), 0.0);
        assert!((line.along(5.0) - line.magnitude() / 2.0).abs() < 1e-15);
        assert!((line.along(12.0) - line.magnitude()).abs() < 1e-15);
        let (x, y) = line.point(line.magnitude());
        assert!((x - 0.2).abs() < 1e-15 && (y - 0.3).abs() < 1e-15);
    }

    #[test]
    fn minimum_jerk_is_smooth_at_ends() {
        let line = TaskLine {
            start: (0.0, 0.0),
            end: (1.0, 0.0),
            duration: 1.0,
            profile: Profile::MinimumJerk,
        };
        assert_eq!(line.along(0.0), 0.0);
        assert!((line.along(1.0) - 1.0).abs() < 1e-15);
        assert!((line.along(0.5) - 0.5).abs() < 1e-15);
        let slope = (line.along(1e-4) - line.along(0.0)) / 1e-4;
        assert!(slope < 1e-6);
    }
}
