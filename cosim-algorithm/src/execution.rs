//! A run: at each communication point the exchange, level by level, then the observers,
//! then a step of every slave.
//!
//! The observed signals cost no call of their own where the exchange already reads
//! from their slave: an observed signal is read in the batch of the first level after
//! which nothing is written that it may depend on (an output depends only on the inputs
//! its ModelStructure names; anything else on every input of its slave). What no level
//! can give is read once after the exchange. Under Jacobi ordering everything is read
//! before anything is written, and the observers see the values before the exchange.
//!
//! An FMU holds an input at the value last set until it is set again (FMI 2.0), so a
//! batch whose values are, bit for bit, those it was last given is not set again: a
//! discrete input such as a reset flag costs a call only when it changes.

use crate::batch::Batch;
use crate::connection::{Connection, Feedthrough, Transformation};
use crate::observer::{Observed, Observer};
use crate::run::{Ordering, Pacer, RunConfig, RunEnd};
use crate::slave::{Slave, StepResult, VariableRef};
use cosim_base::stop::StopFlag;
use fmi_boundary::model::non_finite_sign;
use std::collections::HashSet;

/// A system ready to run: slaves, connections in exchange order, signals to observe.
/// Slaves of one type (`S`, such as the FMU adapter) are called directly; the default,
/// `dyn Slave`, lets a system mix kinds of slave.
pub struct Execution<S: Slave + ?Sized = dyn Slave> {
    pub slaves: Vec<Box<S>>,
    pub connections: Vec<Connection>,
    pub order: Vec<Vec<usize>>,
    /// direct feedthrough inside the slaves
    pub feedthrough: Vec<Feedthrough>,
    /// the variables that are outputs (whose dependencies `feedthrough` lists in full)
    pub outputs: HashSet<VariableRef>,
    /// the signals handed to the observers at each point, by name
    pub observed: Vec<(String, VariableRef)>,
}

/// A batch of the plan and where its values sit in the flat value buffer.
struct Placed {
    batch: Batch,
    at: usize,
}

/// One level of the exchange: its reads (sources, and observed signals final here),
/// then its writes, one call per slave and type each. Positions are indices into the
/// plan's two flat buffers, resolved once per run.
struct Stage {
    reads: Vec<Placed>,
    /// per connection: its index, where its source was read, where its value is
    /// written, and its transformation
    links: Vec<(usize, usize, usize, Transformation)>,
    writes: Vec<Placed>,
}

/// The exchange of one run, resolved once: every value read lands in `read_values`,
/// every value written is taken from `write_values`, at positions fixed by the plan.
struct Plan {
    stages: Vec<Stage>,
    /// observed signals that no level reads: read once after the exchange
    after: Vec<Placed>,
    /// per observed signal, in row order: its position in `read_values`
    observed: Vec<usize>,
    read_values: Vec<f64>,
    write_values: Vec<f64>,
    /// the values written at the previous point: what each slave was last given where
    /// its batch was set, and equal to it where the batch was left as it was
    previous_writes: Vec<f64>,
}

/// Whether every value is finite, in integer work a compiler can vectorise.
#[inline]
fn all_finite(values: &[f64]) -> bool {
    values.iter().fold(0u64, |any, v| any | non_finite_sign(*v)) >> 63 == 0
}

/// Whether `values` are, bit for bit, the `previous` ones.
#[inline]
fn unchanged(values: &[f64], previous: &[f64]) -> bool {
    values
        .iter()
        .zip(previous)
        .all(|(v, p)| v.to_bits() == p.to_bits())
}

/// Where each variable sits in a list of batches, adding it (once) if it is not there.
fn place(list: &mut Vec<Batch>, v: VariableRef) -> (usize, usize) {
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
    let p = match list[b].vrs.iter().position(|r| *r == v.vr) {
        Some(p) => p,
        None => {
            list[b].vrs.push(v.vr);
            list[b].vrs.len() - 1
        }
    };
    (b, p)
}

/// Lay batches out one after another from `start`; returns them and the end.
fn lay_out(list: Vec<Batch>, start: usize) -> (Vec<Placed>, usize) {
    let mut at = start;
    let placed = list
        .into_iter()
        .map(|batch| {
            let p = Placed { at, batch };
            at += p.batch.vrs.len();
            p
        })
        .collect();
    (placed, at)
}

#[inline(always)]
fn read_all<S: Slave + ?Sized>(
    slaves: &mut [Box<S>],
    list: &[Placed],
    values: &mut [f64],
) -> Result<(), String> {
    for Placed { batch: b, at } in list {
        let slave = &mut slaves[b.slave];
        if let Err(e) = slave.get_numbers(b.kind, &b.vrs, &mut values[*at..*at + b.vrs.len()]) {
            return Err(format!("{}: {}", slave.name(), e.message));
        }
    }
    Ok(())
}

impl<S: Slave + ?Sized> Execution<S> {
    /// Whether writing `input` can change the observed variable `v` at the same point.
    fn affects(&self, input: VariableRef, v: VariableRef) -> bool {
        input.slave == v.slave
            && (input == v
                || !self.outputs.contains(&v)
                || self.feedthrough.contains(&Feedthrough { input, output: v }))
    }

    /// The stages of this ordering, and the observed signals read after the exchange.
    /// Once per run: kept out of the stepping loop's code.
    #[inline(never)]
    fn plan(&self, ordering: Ordering) -> Plan {
        let levels: Vec<Vec<usize>> = match ordering {
            Ordering::GaussSeidel => self.order.clone(),
            Ordering::Jacobi => vec![self.order.iter().flatten().copied().collect()],
        };
        // first in batches per level: (reads, writes, links by batch and position)
        type Links = Vec<(usize, (usize, usize), (usize, usize))>;
        let mut levels_batched: Vec<(Vec<Batch>, Vec<Batch>, Links)> = levels
            .iter()
            .map(|level| {
                let mut reads = Vec::new();
                let mut writes = Vec::new();
                let links = level
                    .iter()
                    .map(|i| {
                        let c = &self.connections[*i];
                        (*i, place(&mut reads, c.from), place(&mut writes, c.to))
                    })
                    .collect();
                (reads, writes, links)
            })
            .collect();
        let mut after: Vec<Batch> = Vec::new();
        // per observed signal: Some(level) or None (after), batch and position
        let mut observed_at: Vec<(Option<usize>, usize, usize)> = Vec::new();
        for (_, v) in self.observed.iter() {
            let level = match ordering {
                // before any write: the values the other slaves receive
                Ordering::Jacobi if !levels_batched.is_empty() => Some(0),
                Ordering::Jacobi => None,
                Ordering::GaussSeidel => {
                    // the first level from which on nothing written can change v
                    let first = levels
                        .iter()
                        .rposition(|level| {
                            level
                                .iter()
                                .any(|c| self.affects(self.connections[*c].to, *v))
                        })
                        .map_or(0, |i| i + 1);
                    // a level that reads from this slave and type anyway
                    (first..levels_batched.len()).find(|j| {
                        levels_batched[*j]
                            .0
                            .iter()
                            .any(|b| b.slave == v.slave && b.kind == v.kind)
                    })
                }
            };
            let (b, p) = match level {
                Some(j) => place(&mut levels_batched[j].0, *v),
                None => place(&mut after, *v),
            };
            observed_at.push((level, b, p));
        }
        // then flat: every level's reads one after another, then the reads after
        let (mut read_end, mut write_end) = (0, 0);
        let mut stages: Vec<Stage> = Vec::new();
        for (reads, writes, links) in levels_batched {
            let (reads, end) = lay_out(reads, read_end);
            read_end = end;
            let (writes, end) = lay_out(writes, write_end);
            write_end = end;
            let links = links
                .into_iter()
                .map(|(i, (rb, rp), (wb, wp))| {
                    let transformation = self.connections[i].transformation;
                    (i, reads[rb].at + rp, writes[wb].at + wp, transformation)
                })
                .collect();
            stages.push(Stage {
                reads,
                links,
                writes,
            });
        }
        let (after, end) = lay_out(after, read_end);
        let observed = observed_at
            .into_iter()
            .map(|(level, b, p)| match level {
                Some(j) => stages[j].reads[b].at + p,
                None => after[b].at + p,
            })
            .collect();
        Plan {
            stages,
            after,
            observed,
            read_values: vec![0.0; end],
            write_values: vec![0.0; write_end],
            previous_writes: vec![0.0; write_end],
        }
    }

    /// The exchange at one point: every stage's reads, links and writes, then the reads
    /// of what no stage read (every observed value is then in `plan.read_values`). At
    /// the `first` point every input is set; later only those whose values changed.
    fn exchange(&mut self, plan: &mut Plan, first: bool) -> Result<(), String> {
        let Plan {
            stages,
            after,
            observed: _,
            read_values,
            write_values,
            previous_writes,
        } = plan;
        for stage in stages.iter() {
            read_all(&mut self.slaves, &stage.reads, read_values)?;
            for (i, from, to, transformation) in &stage.links {
                let value = read_values[*from];
                if !value.is_finite() {
                    let label = &self.connections[*i].label;
                    return Err(format!(
                        "{} is {value} (connection {label})",
                        label.split(" -> ").next().unwrap_or("")
                    ));
                }
                write_values[*to] = transformation.apply(value);
            }
            for Placed { batch: b, at } in &stage.writes {
                let range = *at..*at + b.vrs.len();
                if !first
                    && unchanged(
                        &write_values[range.clone()],
                        &previous_writes[range.clone()],
                    )
                {
                    continue;
                }
                let slave = &mut self.slaves[b.slave];
                if let Err(e) = slave.set_numbers(b.kind, &b.vrs, &write_values[range]) {
                    return Err(format!("{}: {}", slave.name(), e.message));
                }
            }
        }
        // every value is written at every point (each is a connection's), so the
        // buffers trade places: this point's values are the next point's previous ones
        std::mem::swap(write_values, previous_writes);
        read_all(&mut self.slaves, after, read_values)
    }

    /// Run `config.steps` steps, handing every communication point (0 to steps) to the
    /// observers. Whatever happens, the observers have seen every point completed.
    pub fn run(&mut self, config: &RunConfig, observers: &mut [&mut dyn Observer]) -> RunEnd {
        self.run_paced(config, observers, None)
    }

    /// The same, each point paced by `pacer` (a real-time run): it waits before the
    /// point's exchange and measures after its last fmi2DoStep.
    pub fn run_paced(
        &mut self,
        config: &RunConfig,
        observers: &mut [&mut dyn Observer],
        mut pacer: Option<&mut dyn Pacer>,
    ) -> RunEnd {
        let names: Vec<String> = self.observed.iter().map(|(n, _)| n.clone()).collect();
        for observer in observers.iter_mut() {
            observer.start(&names, config.steps + 1);
        }
        let end = self.run_points(config, observers, &mut pacer);
        for observer in observers.iter_mut() {
            observer.finish();
        }
        end
    }

    fn run_points(
        &mut self,
        config: &RunConfig,
        observers: &mut [&mut dyn Observer],
        pacer: &mut Option<&mut dyn Pacer>,
    ) -> RunEnd {
        let mut plan = self.plan(config.ordering);
        let stop = config.stop.as_ref();
        // `recorded`: the last point the observers saw, None before point 0
        let stopped = |recorded: Option<u64>, time: f64| {
            stop.and_then(StopFlag::reason)
                .map(|reason| RunEnd::Stopped {
                    time,
                    message: match recorded {
                        Some(n) => format!(
                            "stopped by {reason} at point {n} (t = {} s), the last one recorded",
                            config.time(n)
                        ),
                        None => format!("stopped by {reason} before point 0 (nothing recorded)"),
                    },
                })
        };
        for n in 0..=config.steps {
            let time = config.time(n);
            let fail = |message: String| RunEnd::Failed { time, message };
            if let Some(p) = pacer.as_deref_mut() {
                let next = (n < config.steps).then(|| config.time(n + 1));
                if let Err(message) = p.begin_point(n, time, next, stop) {
                    return RunEnd::Stopped { time, message };
                }
            }
            if let Some(end) = stopped(n.checked_sub(1), time) {
                return end;
            }
            if let Err(message) = self.exchange(&mut plan, n == 0) {
                return fail(message);
            }
            // every value read is observed or the source of a connection, and those were
            // checked on the way: a value that is not finite is an observed one
            if !all_finite(&plan.read_values) {
                let values = &plan.read_values;
                if let Some(o) = plan.observed.iter().position(|p| !values[*p].is_finite()) {
                    return fail(format!(
                        "{} is {}",
                        self.observed[o].0, values[plan.observed[o]]
                    ));
                }
            }
            let values = Observed::planned(&plan.read_values, &plan.observed);
            for observer in observers.iter_mut() {
                observer.observe(n, time, values);
            }
            if n == config.steps {
                if let Some(p) = pacer.as_deref_mut() {
                    if let Err(message) = p.end_point(n, time, None) {
                        return RunEnd::Stopped { time, message };
                    }
                }
                break;
            }
            let step = config.time(n + 1) - time;
            for slave in self.slaves.iter_mut() {
                // no step begins after a stop request: a stimulator's step is a pulse
                if let Some(end) = stopped(Some(n), time) {
                    return end;
                }
                match slave.do_step(time, step) {
                    Ok(StepResult::Completed) => {}
                    Ok(StepResult::Discarded { terminate: true }) => {
                        return RunEnd::Terminated {
                            time,
                            slave: slave.name().to_string(),
                        };
                    }
                    Ok(StepResult::Discarded { terminate: false }) => {
                        return fail(format!("{}: fmi2DoStep returned fmi2Discard", slave.name()));
                    }
                    Err(e) => return fail(format!("{}: {}", slave.name(), e.message)),
                }
            }
            if let Some(p) = pacer.as_deref_mut() {
                if let Err(message) = p.end_point(n, time, Some(config.time(n + 1))) {
                    return RunEnd::Stopped { time, message };
                }
            }
        }
        RunEnd::Completed
    }

    /// End the run for every slave (fmi2Terminate) before they are freed.
    pub fn terminate(&mut self) {
        for slave in &mut self.slaves {
            slave.terminate();
        }
    }
}
