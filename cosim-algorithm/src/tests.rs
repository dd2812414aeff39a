use super::*;

use std::collections::HashSet;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering::SeqCst};

/// A mock slave: y = gain * u + state (feedthrough when gain != 0); state += increment each step.
struct Mock {
    name: String,
    gain: f64,
    u: f64,
    state: f64,
    increment: f64,
    fail_at: Option<f64>,
    /// fmi2Terminate calls seen
    terminated: Arc<AtomicUsize>,
    /// fmi2SetReal calls seen
    sets: Arc<AtomicUsize>,
}

impl Slave for Mock {
    fn name(&self) -> &str {
        &self.name
    }
    fn get_real(&mut self, _vr: &[u32], values: &mut [f64]) -> Result<(), SlaveError> {
        values[0] = self.gain * self.u + self.state;
        Ok(())
    }
    fn set_real(&mut self, _vr: &[u32], values: &[f64]) -> Result<(), SlaveError> {
        self.sets.fetch_add(1, SeqCst);
        self.u = values[0];
        Ok(())
    }
    fn get_integer(&mut self, _: &[u32], _: &mut [i32]) -> Result<(), SlaveError> {
        Ok(())
    }
    fn set_integer(&mut self, _: &[u32], _: &[i32]) -> Result<(), SlaveError> {
        Ok(())
    }
    fn get_boolean(&mut self, _: &[u32], _: &mut [bool]) -> Result<(), SlaveError> {
        Ok(())
    }
    fn set_boolean(&mut self, _: &[u32], _: &[bool]) -> Result<(), SlaveError> {
        Ok(())
    }
    fn do_step(&mut self, time: f64, _step: f64) -> Result<StepResult, SlaveError> {
        if self.fail_at.is_some_and(|t| (t - time).abs() < 1e-9) {
            return Err(SlaveError {
                message: "boom".into(),
            });
        }
        self.state += self.increment;
        Ok(StepResult::Completed)
    }
    fn terminate(&mut self) {
        self.terminated.fetch_add(1, SeqCst);
    }
}

fn unboxed_mock(name: &str) -> Box<Mock> {
    Box::new(Mock {
        name: name.into(),
        gain: 0.0,
        u: 0.0,
        state: 0.0,
        increment: 0.0,
        fail_at: None,
        terminated: Arc::new(AtomicUsize::new(0)),
        sets: Arc::new(AtomicUsize::new(0)),
    })
}

fn mock(name: &str, gain: f64, state: f64, increment: f64) -> Box<dyn Slave> {
    Box::new(Mock {
        gain,
        state,
        increment,
        ..*unboxed_mock(name)
    })
}

fn var(slave: usize, vr: u32) -> VariableRef {
    VariableRef {
        slave,
        kind: VariableType::Real,
        vr,
    }
}

#[test]
fn dependency_order_puts_the_feedthrough_output_after_its_input() {
    // 0 (plant): output vr 1, input vr 0, no feedthrough; 1 (controller): output 1 depends on input 0
    let connections = vec![
        Connection {
            from: var(1, 1),
            to: var(0, 0),
            label: "c.y -> p.u".into(),
            transformation: Transformation::Identity,
        },
        Connection {
            from: var(0, 1),
            to: var(1, 0),
            label: "p.y -> c.u".into(),
            transformation: Transformation::Identity,
        },
    ];
    let feedthrough = [Feedthrough {
        input: var(1, 0),
        output: var(1, 1),
    }];
    let order = exchange_order(&connections, &feedthrough, &|v| {
        format!("{}.{}", v.slave, v.vr)
    })
    .unwrap();
    assert_eq!(order, vec![vec![1], vec![0]]);
}

#[test]
fn algebraic_loop_is_named() {
    let connections = vec![
        Connection {
            from: var(1, 1),
            to: var(0, 0),
            label: "b.y -> a.u".into(),
            transformation: Transformation::Identity,
        },
        Connection {
            from: var(0, 1),
            to: var(1, 0),
            label: "a.y -> b.u".into(),
            transformation: Transformation::Identity,
        },
    ];
    let feedthrough = [
        Feedthrough {
            input: var(1, 0),
            output: var(1, 1),
        },
        Feedthrough {
            input: var(0, 0),
            output: var(0, 1),
        },
    ];
    let names = |v: VariableRef| {
        format!(
            "{}.{}",
            ["a", "b"][v.slave],
            if v.vr == 0 { "u" } else { "y" }
        )
    };
    let e = exchange_order(&connections, &feedthrough, &names).unwrap_err();
    assert!(e.contains("algebraic loop"), "{e}");
    assert!(e.contains("a.y -> b.u") && e.contains("b.y -> a.u"), "{e}");
}

#[test]
fn terminate_reaches_every_slave() {
    let (a, b) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
    let counted = |terminated: &Arc<AtomicUsize>| {
        Box::new(Mock {
            terminated: terminated.clone(),
            ..*unboxed_mock("m")
        }) as Box<dyn Slave>
    };
    let mut execution = Execution {
        slaves: vec![counted(&a), counted(&b)],
        connections: vec![],
        order: vec![],
        feedthrough: vec![],
        outputs: HashSet::new(),
        observed: vec![],
    };
    execution.terminate();
    assert_eq!((a.load(SeqCst), b.load(SeqCst)), (1, 1));
}

fn two_mocks(ordering: Ordering) -> Recording {
    two_mocks_with(ordering, Transformation::Identity)
}

fn two_mocks_with(ordering: Ordering, transformation: Transformation) -> Recording {
    // a: a counter 1, 2, 3, ... without feedthrough; b: y = 2 u and c: y = u, direct feedthrough
    let mut e = Execution {
        slaves: vec![
            mock("a", 0.0, 1.0, 1.0),
            mock("b", 2.0, 0.0, 0.0),
            mock("c", 1.0, 0.0, 0.0),
        ],
        connections: vec![
            Connection {
                from: var(1, 1),
                to: var(2, 0),
                label: "b.y -> c.u".into(),
                transformation: Transformation::Identity,
            },
            Connection {
                from: var(0, 1),
                to: var(1, 0),
                label: "a.y -> b.u".into(),
                transformation,
            },
        ],
        order: vec![vec![1], vec![0]],
        feedthrough: vec![],
        outputs: HashSet::new(),
        observed: vec![("c.y".into(), var(2, 1))],
    };
    let (r, end) = run_recorded(
        &mut e,
        &RunConfig {
            start_time: 0.0,
            step: 0.1,
            steps: 3,
            ordering,
            times: None,
            stop: None,
        },
    );
    assert_eq!(end, RunEnd::Completed);
    r
}

#[test]
fn gauss_seidel_has_no_delay_and_jacobi_one_sample() {
    let gs = two_mocks(Ordering::GaussSeidel);
    assert_eq!(gs.column("c.y").unwrap(), &[2.0, 4.0, 6.0, 8.0]);
    // time is start + n h, not accumulated
    assert_eq!(gs.time, vec![0.0, 0.1, 0.2, 3.0 * 0.1]);
    // Jacobi: every input from the outputs read before any is set, one sample late
    let j = two_mocks(Ordering::Jacobi);
    // c.y recorded before c's input is set: one more sample late
    assert_eq!(j.column("c.y").unwrap(), &[0.0, 0.0, 2.0, 4.0]);
}

#[test]
fn a_linear_transformation_acts_on_the_value_in_transit() {
    // a.y = 1, 2, 3, 4 -> (3 a.y - 0.5) -> b (y = 2 u) -> c (y = u)
    let t = Transformation::Linear {
        factor: 3.0,
        offset: -0.5,
    };
    let r = two_mocks_with(Ordering::GaussSeidel, t);
    let expected: Vec<f64> = [1.0, 2.0, 3.0, 4.0]
        .iter()
        .map(|a| 2.0 * (3.0 * a - 0.5))
        .collect();
    assert_eq!(r.column("c.y").unwrap(), expected.as_slice());
}

#[test]
fn transformations_compose_in_order() {
    let first = Transformation::Linear {
        factor: 2.0,
        offset: 1.0,
    };
    let second = Transformation::Linear {
        factor: -3.0,
        offset: 0.25,
    };
    for x in [-2.0, 0.0, 0.5, 7.0] {
        assert_eq!(
            first.and_then(second).apply(x),
            second.apply(first.apply(x))
        );
    }
    let not = Transformation::BooleanMapping {
        when_false: true,
        when_true: false,
    };
    let always = Transformation::BooleanMapping {
        when_false: true,
        when_true: true,
    };
    for x in [0.0, 1.0] {
        assert_eq!(not.and_then(not).apply(x), x);
        assert_eq!(not.apply(x), 1.0 - x);
        assert_eq!(not.and_then(always).apply(x), 1.0);
    }
}

#[test]
fn a_failing_step_keeps_what_was_recorded() {
    let mut e = Execution {
        slaves: vec![Box::new(Mock {
            state: 1.0,
            increment: 0.5,
            fail_at: Some(0.2),
            ..*unboxed_mock("a")
        })],
        connections: vec![],
        order: vec![],
        feedthrough: vec![],
        outputs: HashSet::new(),
        observed: vec![("a.y".into(), var(0, 1))],
    };
    let (r, end) = run_recorded(
        &mut e,
        &RunConfig {
            start_time: 0.0,
            step: 0.1,
            steps: 10,
            ordering: Ordering::GaussSeidel,
            times: None,
            stop: None,
        },
    );
    assert_eq!(r.time.len(), 3);
    // the points reached, as columns: y = 1 + 0.5 n at points 0, 1 and 2
    assert_eq!(
        r.column("a.y").map(|c| c.to_vec()),
        Some(vec![1.0, 1.5, 2.0])
    );
    match end {
        RunEnd::Failed { time, message } => {
            assert!((time - 0.2).abs() < 1e-12);
            assert_eq!(message, "a: boom");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn nan_stops_the_run() {
    let mut e = Execution {
        slaves: vec![mock("a", 0.0, f64::NAN, 0.0)],
        connections: vec![],
        order: vec![],
        feedthrough: vec![],
        outputs: HashSet::new(),
        observed: vec![("a.y".into(), var(0, 1))],
    };
    let (r, end) = run_recorded(
        &mut e,
        &RunConfig {
            start_time: 0.0,
            step: 0.1,
            steps: 10,
            ordering: Ordering::GaussSeidel,
            times: None,
            stop: None,
        },
    );
    assert!(r.time.is_empty());
    assert!(
        matches!(end, RunEnd::Failed { ref message, .. } if message.contains("a.y is NaN")),
        "{end:?}"
    );
}

fn run_recorded<S: Slave + ?Sized>(
    e: &mut Execution<S>,
    config: &RunConfig,
) -> (Recording, RunEnd) {
    let mut recorder = Recorder::default();
    let end = e.run(config, &mut [&mut recorder]);
    (recorder.recording, end)
}

#[test]
fn the_recording_has_one_column_per_signal_in_order() {
    // two slaves, y = state + n * increment each, observed in an order unlike theirs
    let mut e = Execution {
        slaves: vec![mock("a", 0.0, 1.0, 1.0), mock("b", 0.0, -2.0, 0.25)],
        connections: vec![],
        order: vec![],
        feedthrough: vec![],
        outputs: HashSet::new(),
        observed: vec![
            ("b.y".into(), var(1, 1)),
            ("a.y".into(), var(0, 1)),
            ("b.y again".into(), var(1, 1)),
        ],
    };
    let (r, end) = run_recorded(
        &mut e,
        &RunConfig {
            start_time: 0.0,
            step: 0.1,
            steps: 4,
            ordering: Ordering::GaussSeidel,
            times: None,
            stop: None,
        },
    );
    assert_eq!(end, RunEnd::Completed);
    let b: Vec<f64> = (0..5).map(|n| -2.0 + 0.25 * n as f64).collect();
    let a: Vec<f64> = (0..5).map(|n| 1.0 + n as f64).collect();
    assert_eq!(r.names, ["b.y", "a.y", "b.y again"]);
    assert_eq!(r.columns(), vec![b.clone(), a, b]);
}

#[test]
fn an_input_is_set_again_only_when_its_value_changes() {
    // a: y = 1 at every point (held), b: y = 0, 1, 2, ... (changing); each feeds c's
    // and d's input. The held value is set once, at the first point; the changing one
    // at every point; what the receivers hold is what they were sent either way.
    let counter = |name: &str, state: f64, increment: f64| Mock {
        state,
        increment,
        ..*unboxed_mock(name)
    };
    let (c, d) = (counter("c", 0.0, 0.0), counter("d", 0.0, 0.0));
    let (c_sets, d_sets) = (c.sets.clone(), d.sets.clone());
    let mut e = Execution {
        slaves: vec![
            Box::new(counter("a", 1.0, 0.0)),
            Box::new(counter("b", 0.0, 1.0)),
            Box::new(Mock { gain: 1.0, ..c }),
            Box::new(Mock { gain: 1.0, ..d }),
        ],
        connections: vec![
            Connection {
                from: var(0, 1),
                to: var(2, 0),
                label: "a.y -> c.u".into(),
                transformation: Transformation::Identity,
            },
            Connection {
                from: var(1, 1),
                to: var(3, 0),
                label: "b.y -> d.u".into(),
                transformation: Transformation::Identity,
            },
        ],
        order: vec![vec![0, 1]],
        feedthrough: vec![],
        outputs: HashSet::new(),
        observed: vec![("c.y".into(), var(2, 1)), ("d.y".into(), var(3, 1))],
    };
    let (r, end) = run_recorded(
        &mut e,
        &RunConfig {
            start_time: 0.0,
            step: 0.1,
            steps: 5,
            ordering: Ordering::GaussSeidel,
            times: None,
            stop: None,
        },
    );
    assert_eq!(end, RunEnd::Completed);
    assert_eq!(r.column("c.y").map(|c| c.to_vec()), Some(vec![1.0; 6]));
    assert_eq!(
        r.column("d.y").map(|c| c.to_vec()),
        Some(vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    );
    assert_eq!((c_sets.load(SeqCst), d_sets.load(SeqCst)), (1, 6));
}

/// A slave that asks the run to stop during its step at `at` (as a signal handler's
/// thread would while the master is inside a step), counting its steps.
struct Requester {
    flag: StopFlag,
    at: Option<f64>,
    steps: Arc<AtomicUsize>,
}

impl Slave for Requester {
    fn name(&self) -> &str {
        "requester"
    }
    fn get_real(&mut self, _: &[u32], values: &mut [f64]) -> Result<(), SlaveError> {
        values.fill(0.0);
        Ok(())
    }
    fn set_real(&mut self, _: &[u32], _: &[f64]) -> Result<(), SlaveError> {
        Ok(())
    }
    fn get_integer(&mut self, _: &[u32], _: &mut [i32]) -> Result<(), SlaveError> {
        Ok(())
    }
    fn set_integer(&mut self, _: &[u32], _: &[i32]) -> Result<(), SlaveError> {
        Ok(())
    }
    fn get_boolean(&mut self, _: &[u32], _: &mut [bool]) -> Result<(), SlaveError> {
        Ok(())
    }
    fn set_boolean(&mut self, _: &[u32], _: &[bool]) -> Result<(), SlaveError> {
        Ok(())
    }
    fn do_step(&mut self, time: f64, _step: f64) -> Result<StepResult, SlaveError> {
        self.steps.fetch_add(1, SeqCst);
        if self.at.is_some_and(|t| (t - time).abs() < 1e-9) {
            self.flag.request(StopReason::Signal(15));
        }
        Ok(StepResult::Completed)
    }
}

#[test]
fn a_stop_request_ends_the_run_before_the_next_step_of_any_slave() {
    let flag = StopFlag::new();
    let (first, second) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
    let slaves: Vec<Box<dyn Slave>> = vec![
        Box::new(Requester {
            flag: flag.clone(),
            at: Some(0.3),
            steps: first.clone(),
        }),
        Box::new(Requester {
            flag: flag.clone(),
            at: None,
            steps: second.clone(),
        }),
    ];
    let mut e: Execution = Execution {
        slaves,
        connections: vec![],
        order: vec![],
        feedthrough: vec![],
        outputs: HashSet::new(),
        observed: vec![("requester.y".into(), var(0, 1))],
    };
    let config = RunConfig {
        start_time: 0.0,
        step: 0.1,
        steps: 10,
        ordering: Ordering::GaussSeidel,
        times: None,
        stop: Some(flag.clone()),
    };
    let (r, end) = run_recorded(&mut e, &config);
    // the first slave asked during its step at point 3: the second is not stepped there
    assert_eq!(first.load(SeqCst), 4);
    assert_eq!(second.load(SeqCst), 3);
    // every point that was exchanged is recorded: 0 to 3
    assert_eq!(r.time.len(), 4);
    match end {
        RunEnd::Stopped { time, message } => {
            assert!((time - 0.3).abs() < 1e-12, "{time}");
            assert_eq!(
                message,
                "stopped by SIGTERM at point 3 (t = 0.30000000000000004 s), the last one recorded"
            );
        }
        other => panic!("{other:?}"),
    }
    // a later request keeps the first reason
    assert!(!flag.request(StopReason::Signal(2)));
    assert_eq!(flag.reason(), Some(StopReason::Signal(15)));
    assert_eq!(StopReason::Signal(15).exit_status(), 143);
    // a flag requested before the run: nothing is stepped at all
    first.store(0, SeqCst);
    let (r, end) = run_recorded(&mut e, &config);
    assert_eq!(first.load(SeqCst), 0);
    assert!(r.time.is_empty());
    assert_eq!(
        end,
        RunEnd::Stopped {
            time: 0.0,
            message: "stopped by SIGTERM before point 0 (nothing recorded)".into()
        }
    );
}

#[test]
fn the_operators_stop_is_kept_apart_from_the_signals_and_exits_1() {
    use crate::OperatorControl::{Key, Page};
    for (reason, words, status) in [
        (StopReason::Operator(Page), "the operator (page)", 1),
        (StopReason::Operator(Key), "the operator (key)", 1),
        (StopReason::Signal(2), "SIGINT", 130),
        (StopReason::Signal(1), "SIGHUP", 129),
    ] {
        let flag = StopFlag::new();
        assert!(flag.request(reason));
        assert_eq!(flag.reason(), Some(reason));
        assert_eq!(reason.to_string(), words);
        assert_eq!(reason.exit_status(), status);
        // the first request stands
        assert!(!flag.request(StopReason::Signal(15)));
        assert_eq!(flag.reason(), Some(reason));
    }
}

#[test]
fn a_run_that_fails_before_its_first_point_is_an_empty_recording() {
    // (fes-ilc simulate once panicked reading the columns of such a run)
    let mut recorder = Recorder::default();
    recorder.start(&["a.y".to_string(), "b.y".to_string()], 11);
    let r = &recorder.recording;
    assert_eq!(r.columns(), vec![Vec::<f64>::new(), Vec::new()]);
    assert_eq!(r.column("b.y").map(|c| c.len()), Some(0));
}
