//! The master algorithm: a fixed-step co-simulation over [`Slave`]s, which it knows
//! only through this trait (FMUs, or mocks in tests). Connections are resolved once
//! to value references; time is the step index times h, never accumulated.

use std::collections::HashMap;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    Real,
    Integer,
    Boolean,
}

/// A variable of one slave: (slave index, type, value reference).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct VariableRef {
    pub slave: usize,
    pub kind: Kind,
    pub vr: u32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SlaveError {
    pub message: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepResult {
    Completed,
    Discarded { terminate: bool },
}

/// What the master needs of a simulator.
pub trait Slave {
    fn name(&self) -> &str;
    fn get_real(&mut self, vr: &[u32], values: &mut [f64]) -> Result<(), SlaveError>;
    fn set_real(&mut self, vr: &[u32], values: &[f64]) -> Result<(), SlaveError>;
    fn get_integer(&mut self, vr: &[u32], values: &mut [i32]) -> Result<(), SlaveError>;
    fn set_integer(&mut self, vr: &[u32], values: &[i32]) -> Result<(), SlaveError>;
    fn get_boolean(&mut self, vr: &[u32], values: &mut [bool]) -> Result<(), SlaveError>;
    fn set_boolean(&mut self, vr: &[u32], values: &[bool]) -> Result<(), SlaveError>;
    fn do_step(&mut self, time: f64, step: f64) -> Result<StepResult, SlaveError>;
    /// The end of the run (fmi2Terminate), before the slave is freed; a slave that
    /// cannot terminate (it failed) is left to be freed.
    fn terminate(&mut self) {}
}

/// What a connection does to the value on its way (SSP 1.0's transformations).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Transformation {
    /// the value as it is
    #[default]
    Identity,
    /// `factor * value + offset` (ssc:LinearTransformation; Real connections)
    Linear { factor: f64, offset: f64 },
    /// a table from the source's value to the destination's
    /// (ssc:BooleanMappingTransformation; Boolean connections)
    BooleanMapping { when_false: bool, when_true: bool },
}

impl Transformation {
    pub fn apply(self, value: f64) -> f64 {
        match self {
            Transformation::Identity => value,
            Transformation::Linear { factor, offset } => factor * value + offset,
            Transformation::BooleanMapping {
                when_false,
                when_true,
            } => {
                let mapped = if value != 0.0 { when_true } else { when_false };
                if mapped { 1.0 } else { 0.0 }
            }
        }
    }

    /// The transformation that applies `self` first, then `then`.
    pub fn and_then(self, then: Transformation) -> Transformation {
        use Transformation::*;
        match (self, then) {
            (Identity, t) | (t, Identity) => t,
            (
                Linear {
                    factor: a,
                    offset: b,
                },
                Linear {
                    factor: c,
                    offset: d,
                },
            ) => Linear {
                factor: c * a,
                offset: c * b + d,
            },
            (
                BooleanMapping {
                    when_false: f1,
                    when_true: t1,
                },
                BooleanMapping {
                    when_false: f2,
                    when_true: t2,
                },
            ) => {
                let second = |v: bool| if v { t2 } else { f2 };
                BooleanMapping {
                    when_false: second(f1),
                    when_true: second(t1),
                }
            }
            // mixed kinds cannot meet: a connection chain has one type
            (first, _) => first,
        }
    }
}

/// A connection from an output to an input, with a label for messages.
#[derive(Debug, Clone)]
pub struct Connection {
    pub from: VariableRef,
    pub to: VariableRef,
    pub label: String,
    pub transformation: Transformation,
}

/// Direct feedthrough inside a slave: `output` depends on `input` at the same point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Feedthrough {
    pub input: VariableRef,
    pub output: VariableRef,
}

/// Schedule the connections in levels so that each output is read only after every
/// input it depends on directly has been set (Gauss-Seidel in dependency order):
/// level 0 holds the connections whose source depends on no connected input, level
/// k those that wait for level k - 1. Within a level, reads and writes are batched.
/// A cycle through direct feedthrough is an algebraic loop: the error lists it.
pub fn exchange_order(
    connections: &[Connection],
    feedthrough: &[Feedthrough],
    name_of: &dyn Fn(VariableRef) -> String,
) -> Result<Vec<Vec<usize>>, String> {
    // connection j must come before connection i when j feeds an input on which
    // i's source output depends
    let feeding: HashMap<VariableRef, usize> = connections
        .iter()
        .enumerate()
        .map(|(i, c)| (c.to, i))
        .collect();
    let before: Vec<Vec<usize>> = connections
        .iter()
        .map(|c| {
            feedthrough
                .iter()
                .filter(|f| f.output == c.from)
                .filter_map(|f| feeding.get(&f.input).copied())
                .collect()
        })
        .collect();
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        Open,
        Done,
    }
    let mut marks = vec![Mark::New; connections.len()];
    let mut order = Vec::with_capacity(connections.len());
    let mut path: Vec<usize> = Vec::new();
    fn visit(
        i: usize,
        before: &[Vec<usize>],
        marks: &mut [Mark],
        order: &mut Vec<usize>,
        path: &mut Vec<usize>,
    ) -> Result<(), Vec<usize>> {
        match marks[i] {
            Mark::Done => return Ok(()),
            Mark::Open => {
                let start = path.iter().position(|p| *p == i).unwrap_or(0);
                return Err(path[start..].to_vec());
            }
            Mark::New => {}
        }
        marks[i] = Mark::Open;
        path.push(i);
        for j in &before[i] {
            visit(*j, before, marks, order, path)?;
        }
        path.pop();
        marks[i] = Mark::Done;
        order.push(i);
        Ok(())
    }
    for i in 0..connections.len() {
        visit(i, &before, &mut marks, &mut order, &mut path).map_err(|cycle| {
            let mut names: Vec<String> = Vec::new();
            for c in cycle.iter().rev() {
                names.push(name_of(connections[*c].from));
                names.push(name_of(connections[*c].to));
            }
            names.push(names[0].clone());
            format!(
                "algebraic loop through direct feedthrough: {}",
                names.join(" -> ")
            )
        })?;
    }
    // in topological order every predecessor's level is known
    let mut level = vec![0usize; connections.len()];
    for i in &order {
        level[*i] = before[*i].iter().map(|j| level[*j] + 1).max().unwrap_or(0);
    }
    let depth = level.iter().copied().max().map_or(0, |d| d + 1);
    let mut levels = vec![Vec::new(); depth];
    for i in order {
        levels[level[i]].push(i);
    }
    Ok(levels)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ordering {
    /// exchange in dependency order at each communication point (no added delay)
    GaussSeidel,
    /// every input from the outputs read before any input is set at that point
    Jacobi,
}

#[derive(Debug, Clone)]
pub struct RunConfig {
    pub start_time: f64,
    pub step: f64,
    pub steps: u64,
    pub ordering: Ordering,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEnd {
    Completed,
    /// a slave asked to terminate (fmi2Discard with fmi2Terminated); the run stops cleanly
    Terminated {
        time: f64,
        slave: String,
    },
    /// a slave failed, or a value became NaN or infinite
    Failed {
        time: f64,
        message: String,
    },
}

/// Recorded signals, column by column; row n is the communication point n.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub time: Vec<f64>,
    pub names: Vec<String>,
    pub columns: Vec<Vec<f64>>,
}

impl Recording {
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }
}

/// Values read or written in one batch: one call per slave and type.
struct Batch {
    slave: usize,
    kind: Kind,
    vrs: Vec<u32>,
}

fn batches_positions(record: &[(String, VariableRef)]) -> (Vec<Batch>, Vec<(usize, usize)>) {
    batches(&record.iter().map(|(_, v)| *v).collect::<Vec<_>>())
}

fn batches(variables: &[VariableRef]) -> (Vec<Batch>, Vec<(usize, usize)>) {
    // map each variable to (batch, position)
    let mut list: Vec<Batch> = Vec::new();
    let mut at = Vec::with_capacity(variables.len());
    for v in variables {
        let b = match list
            .iter()
            .position(|b| b.slave == v.slave && b.kind == v.kind)
        {
            Some(b) => b,
            None => {
                list.push(Batch {
                    slave: v.slave,
                    kind: v.kind,
                    vrs: Vec::new(),
                });
                list.len() - 1
            }
        };
        at.push((b, list[b].vrs.len()));
        list[b].vrs.push(v.vr);
    }
    (list, at)
}

/// Scratch buffers for typed batch calls.
#[derive(Default)]
struct Buffers {
    integers: Vec<i32>,
    booleans: Vec<bool>,
}

fn read(
    slave: &mut dyn Slave,
    kind: Kind,
    vrs: &[u32],
    out: &mut [f64],
    buffers: &mut Buffers,
) -> Result<(), SlaveError> {
    match kind {
        Kind::Real => slave.get_real(vrs, out),
        Kind::Integer => {
            buffers.integers.resize(vrs.len(), 0);
            slave.get_integer(vrs, &mut buffers.integers)?;
            for (o, v) in out.iter_mut().zip(&buffers.integers) {
                *o = *v as f64;
            }
            Ok(())
        }
        Kind::Boolean => {
            buffers.booleans.resize(vrs.len(), false);
            slave.get_boolean(vrs, &mut buffers.booleans)?;
            for (o, v) in out.iter_mut().zip(&buffers.booleans) {
                *o = if *v { 1.0 } else { 0.0 };
            }
            Ok(())
        }
    }
}

fn write(
    slave: &mut dyn Slave,
    kind: Kind,
    vrs: &[u32],
    values: &[f64],
    buffers: &mut Buffers,
) -> Result<(), SlaveError> {
    match kind {
        Kind::Real => slave.set_real(vrs, values),
        Kind::Integer => {
            buffers.integers.clear();
            buffers.integers.extend(values.iter().map(|v| *v as i32));
            slave.set_integer(vrs, &buffers.integers)
        }
        Kind::Boolean => {
            buffers.booleans.clear();
            buffers.booleans.extend(values.iter().map(|v| *v != 0.0));
            slave.set_boolean(vrs, &buffers.booleans)
        }
    }
}

/// A system ready to run: slaves, connections in exchange order, signals to record.
pub struct Execution<'a> {
    pub slaves: Vec<Box<dyn Slave + 'a>>,
    pub connections: Vec<Connection>,
    pub order: Vec<Vec<usize>>,
    pub record: Vec<(String, VariableRef)>,
}

/// One level of the exchange: its sources read in batches, then its destinations
/// written in batches (one call per slave and type each).
struct Stage {
    connections: Vec<usize>,
    sources: Vec<Batch>,
    source_at: Vec<(usize, usize)>,
    source_values: Vec<Vec<f64>>,
    destinations: Vec<Batch>,
    destination_at: Vec<(usize, usize)>,
    destination_values: Vec<Vec<f64>>,
}

impl Stage {
    fn new(level: &[usize], connections: &[Connection]) -> Stage {
        let from: Vec<VariableRef> = level.iter().map(|i| connections[*i].from).collect();
        let to: Vec<VariableRef> = level.iter().map(|i| connections[*i].to).collect();
        let (sources, source_at) = batches(&from);
        let (destinations, destination_at) = batches(&to);
        Stage {
            connections: level.to_vec(),
            source_values: sources.iter().map(|b| vec![0.0; b.vrs.len()]).collect(),
            destination_values: destinations
                .iter()
                .map(|b| vec![0.0; b.vrs.len()])
                .collect(),
            sources,
            source_at,
            destinations,
            destination_at,
        }
    }

    fn exchange(
        &mut self,
        slaves: &mut [Box<dyn Slave + '_>],
        connections: &[Connection],
        buffers: &mut Buffers,
    ) -> Result<(), String> {
        for (b, values) in self.sources.iter().zip(self.source_values.iter_mut()) {
            read(slaves[b.slave].as_mut(), b.kind, &b.vrs, values, buffers)
                .map_err(|e| format!("{}: {}", slaves[b.slave].name(), e.message))?;
        }
        for (k, ((sb, sp), (db, dp))) in self.source_at.iter().zip(&self.destination_at).enumerate()
        {
            let value = self.source_values[*sb][*sp];
            if !value.is_finite() {
                let label = &connections[self.connections[k]].label;
                return Err(format!(
                    "{} is {value} (connection {label})",
                    label.split(" -> ").next().unwrap_or("")
                ));
            }
            self.destination_values[*db][*dp] =
                connections[self.connections[k]].transformation.apply(value);
        }
        for (b, values) in self.destinations.iter().zip(&self.destination_values) {
            write(slaves[b.slave].as_mut(), b.kind, &b.vrs, values, buffers)
                .map_err(|e| format!("{}: {}", slaves[b.slave].name(), e.message))?;
        }
        Ok(())
    }
}

fn push(recording: &mut Recording, time: f64, values: &[Vec<f64>], at: &[(usize, usize)]) {
    recording.time.push(time);
    for (column, (b, p)) in recording.columns.iter_mut().zip(at) {
        column.push(values[*b][*p]);
    }
}

impl<'a> Execution<'a> {
    /// Read every recorded signal, refusing NaN and infinities.
    fn sample(
        &mut self,
        batches: &[Batch],
        values: &mut [Vec<f64>],
        buffers: &mut Buffers,
    ) -> Result<(), String> {
        for (b, out) in batches.iter().zip(values.iter_mut()) {
            read(self.slaves[b.slave].as_mut(), b.kind, &b.vrs, out, buffers)
                .map_err(|e| format!("{}: {}", self.slaves[b.slave].name(), e.message))?;
        }
        if values.iter().flatten().all(|v| v.is_finite()) {
            return Ok(());
        }
        // the error path: find which signal it was
        let (_, at) = batches_positions(&self.record);
        for (i, (b, p)) in at.iter().enumerate() {
            let value = values[*b][*p];
            if !value.is_finite() {
                return Err(format!("{} is {value}", self.record[i].0));
            }
        }
        Ok(())
    }

    /// Run `config.steps` steps. The observer sees the step index after each
    /// communication point (for progress). Whatever happens, the recording holds
    /// every communication point completed so far.
    pub fn run(
        &mut self,
        config: &RunConfig,
        mut observer: impl FnMut(u64),
    ) -> (Recording, RunEnd) {
        let mut recording = Recording {
            names: self.record.iter().map(|(n, _)| n.clone()).collect(),
            columns: (0..self.record.len())
                .map(|_| Vec::with_capacity(config.steps as usize + 1))
                .collect(),
            time: Vec::with_capacity(config.steps as usize + 1),
        };
        // Gauss-Seidel: one stage per level; Jacobi: every connection in one stage,
        // all sources read before any destination is written
        let levels: Vec<Vec<usize>> = match config.ordering {
            Ordering::GaussSeidel => self.order.clone(),
            Ordering::Jacobi => vec![self.order.iter().flatten().copied().collect()],
        };
        let mut stages: Vec<Stage> = levels
            .iter()
            .map(|level| Stage::new(level, &self.connections))
            .collect();
        let recorded: Vec<VariableRef> = self.record.iter().map(|(_, v)| *v).collect();
        let (record_batches, record_at) = batches(&recorded);
        let mut record_values: Vec<Vec<f64>> = record_batches
            .iter()
            .map(|b| vec![0.0; b.vrs.len()])
            .collect();
        let mut buffers = Buffers::default();
        for n in 0..=config.steps {
            let time = config.start_time + n as f64 * config.step;
            let fail = |message: String| RunEnd::Failed { time, message };
            if config.ordering == Ordering::Jacobi {
                // record what the outputs are before any input changes: the values
                // the other slaves receive
                if let Err(message) = self.sample(&record_batches, &mut record_values, &mut buffers)
                {
                    return (recording, fail(message));
                }
                push(&mut recording, time, &record_values, &record_at);
            }
            // 1. exchange
            for stage in stages.iter_mut() {
                if let Err(message) =
                    stage.exchange(&mut self.slaves, &self.connections, &mut buffers)
                {
                    return (recording, fail(message));
                }
            }
            // 2. record (Gauss-Seidel: the consistent values after the exchange)
            if config.ordering == Ordering::GaussSeidel {
                if let Err(message) = self.sample(&record_batches, &mut record_values, &mut buffers)
                {
                    return (recording, fail(message));
                }
                push(&mut recording, time, &record_values, &record_at);
            }
            observer(n);
            if n == config.steps {
                break;
            }
            // 3. step every slave from this point
            for slave in self.slaves.iter_mut() {
                match slave.do_step(time, config.step) {
                    Ok(StepResult::Completed) => {}
                    Ok(StepResult::Discarded { terminate: true }) => {
                        return (
                            recording,
                            RunEnd::Terminated {
                                time,
                                slave: slave.name().to_string(),
                            },
                        );
                    }
                    Ok(StepResult::Discarded { terminate: false }) => {
                        return (
                            recording,
                            fail(format!("{}: fmi2DoStep returned fmi2Discard", slave.name())),
                        );
                    }
                    Err(e) => return (recording, fail(format!("{}: {}", slave.name(), e.message))),
                }
            }
        }
        (recording, RunEnd::Completed)
    }

    /// End the run for every slave (fmi2Terminate), whatever the outcome, before they
    /// are freed.
    pub fn terminate(&mut self) {
        for slave in &mut self.slaves {
            slave.terminate();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
            kind: Kind::Real,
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
            record: vec![],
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
            record: vec![("c.y".into(), var(2, 1))],
        };
        let (r, end) = e.run(
            &RunConfig {
                start_time: 0.0,
                step: 0.1,
                steps: 3,
                ordering,
            },
            |_| {},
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
                fail_at: Some(0.2),
                ..*unboxed_mock("a")
            })],
            connections: vec![],
            order: vec![],
            record: vec![("a.y".into(), var(0, 1))],
        };
        let (r, end) = e.run(
            &RunConfig {
                start_time: 0.0,
                step: 0.1,
                steps: 10,
                ordering: Ordering::GaussSeidel,
            },
            |_| {},
        );
        assert_eq!(r.time.len(), 3);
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
            record: vec![("a.y".into(), var(0, 1))],
        };
        let (r, end) = e.run(
            &RunConfig {
                start_time: 0.0,
                step: 0.1,
                steps: 10,
                ordering: Ordering::GaussSeidel,
            },
            |_| {},
        );
        assert!(r.time.is_empty());
        assert!(
            matches!(end, RunEnd::Failed { ref message, .. } if message.contains("a.y is NaN")),
            "{end:?}"
        );
    }
}
