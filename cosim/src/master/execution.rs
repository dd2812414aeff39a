//! A run: at each communication point the exchange, level by level, then the observers,
//! then a step of every slave.
//!
//! The observed signals cost no call of their own where the exchange already reads
//! from their slave: an observed signal is read in the batch of the first level after
//! which nothing is written that it may depend on (an output depends only on the inputs
//! its ModelStructure names; anything else on every input of its slave). What no level
//! can give is read once after the exchange. Under Jacobi ordering everything is read
//! before anything is written, and the observers see the values before the exchange.

use super::batch::Batch;
use super::observer::Observer;
use super::{Connection, Feedthrough, Ordering, RunConfig, RunEnd, Slave, StepResult, VariableRef};
use std::collections::HashSet;

/// A system ready to run: slaves, connections in exchange order, signals to observe.
pub struct Execution<'a> {
    pub slaves: Vec<Box<dyn Slave + 'a>>,
    pub connections: Vec<Connection>,
    pub order: Vec<Vec<usize>>,
    /// direct feedthrough inside the slaves
    pub feedthrough: Vec<Feedthrough>,
    /// the variables that are outputs (whose dependencies `feedthrough` lists in full)
    pub outputs: HashSet<VariableRef>,
    /// the signals handed to the observers at each point, by name
    pub observed: Vec<(String, VariableRef)>,
}

/// One level of the exchange: its reads (sources, and observed signals final here),
/// then its writes, one call per slave and type each.
struct Stage {
    reads: Vec<Batch>,
    read_values: Vec<Vec<f64>>,
    /// per connection: its index, where its source was read, where its value is written
    links: Vec<(usize, (usize, usize), (usize, usize))>,
    /// per observed signal read here: (index in the row, read batch, position)
    observed: Vec<(usize, usize, usize)>,
    writes: Vec<Batch>,
    write_values: Vec<Vec<f64>>,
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

fn values_for(list: &[Batch]) -> Vec<Vec<f64>> {
    list.iter().map(|b| vec![0.0; b.vrs.len()]).collect()
}

fn read_all(
    slaves: &mut [Box<dyn Slave + '_>],
    list: &[Batch],
    values: &mut [Vec<f64>],
) -> Result<(), String> {
    for (b, out) in list.iter().zip(values.iter_mut()) {
        slaves[b.slave]
            .get_numbers(b.kind, &b.vrs, out)
            .map_err(|e| format!("{}: {}", slaves[b.slave].name(), e.message))?;
    }
    Ok(())
}

impl Execution<'_> {
    /// Whether writing `input` can change the observed variable `v` at the same point.
    fn affects(&self, input: VariableRef, v: VariableRef) -> bool {
        input.slave == v.slave
            && (input == v
                || !self.outputs.contains(&v)
                || self.feedthrough.contains(&Feedthrough { input, output: v }))
    }

    /// The stages of this ordering, and the observed signals read after the exchange.
    fn plan(&self, ordering: Ordering) -> (Vec<Stage>, Vec<Batch>, Vec<(usize, usize, usize)>) {
        let levels: Vec<Vec<usize>> = match ordering {
            Ordering::GaussSeidel => self.order.clone(),
            Ordering::Jacobi => vec![self.order.iter().flatten().copied().collect()],
        };
        let mut stages: Vec<Stage> = levels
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
                Stage {
                    read_values: Vec::new(),
                    write_values: Vec::new(),
                    reads,
                    links,
                    observed: Vec::new(),
                    writes,
                }
            })
            .collect();
        let mut after: Vec<Batch> = Vec::new();
        let mut after_at = Vec::new();
        for (o, (_, v)) in self.observed.iter().enumerate() {
            let level = match ordering {
                // before any write: the values the other slaves receive
                Ordering::Jacobi if !stages.is_empty() => Some(0),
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
                    (first..stages.len()).find(|j| {
                        stages[*j]
                            .reads
                            .iter()
                            .any(|b| b.slave == v.slave && b.kind == v.kind)
                    })
                }
            };
            match level {
                Some(j) => {
                    let (b, p) = place(&mut stages[j].reads, *v);
                    stages[j].observed.push((o, b, p));
                }
                None => {
                    let (b, p) = place(&mut after, *v);
                    after_at.push((o, b, p));
                }
            }
        }
        for s in &mut stages {
            s.read_values = values_for(&s.reads);
            s.write_values = values_for(&s.writes);
        }
        (stages, after, after_at)
    }

    /// The exchange at one point: every stage's reads, links and writes; the observed
    /// values land in `row`.
    fn exchange(&mut self, stages: &mut [Stage], row: &mut [f64]) -> Result<(), String> {
        for stage in stages.iter_mut() {
            read_all(&mut self.slaves, &stage.reads, &mut stage.read_values)?;
            for (o, b, p) in &stage.observed {
                row[*o] = stage.read_values[*b][*p];
            }
            for (i, (rb, rp), (wb, wp)) in &stage.links {
                let value = stage.read_values[*rb][*rp];
                if !value.is_finite() {
                    let label = &self.connections[*i].label;
                    return Err(format!(
                        "{} is {value} (connection {label})",
                        label.split(" -> ").next().unwrap_or("")
                    ));
                }
                stage.write_values[*wb][*wp] = self.connections[*i].transformation.apply(value);
            }
            for (b, values) in stage.writes.iter().zip(&stage.write_values) {
                self.slaves[b.slave]
                    .set_numbers(b.kind, &b.vrs, values)
                    .map_err(|e| format!("{}: {}", self.slaves[b.slave].name(), e.message))?;
            }
        }
        Ok(())
    }

    /// Run `config.steps` steps, handing every communication point (0 to steps) to the
    /// observers. Whatever happens, the observers have seen every point completed.
    pub fn run(&mut self, config: &RunConfig, observers: &mut [&mut dyn Observer]) -> RunEnd {
        let names: Vec<String> = self.observed.iter().map(|(n, _)| n.clone()).collect();
        for observer in observers.iter_mut() {
            observer.start(&names, config.steps + 1);
        }
        let (mut stages, after, after_at) = self.plan(config.ordering);
        let mut after_values = values_for(&after);
        let mut row = vec![0.0; self.observed.len()];
        for n in 0..=config.steps {
            let time = config.time(n);
            let fail = |message: String| RunEnd::Failed { time, message };
            if let Err(message) = self.exchange(&mut stages, &mut row) {
                return fail(message);
            }
            if let Err(message) = read_all(&mut self.slaves, &after, &mut after_values) {
                return fail(message);
            }
            for (o, b, p) in &after_at {
                row[*o] = after_values[*b][*p];
            }
            if let Some(o) = row.iter().position(|v| !v.is_finite()) {
                return fail(format!("{} is {}", self.observed[o].0, row[o]));
            }
            for observer in observers.iter_mut() {
                observer.observe(n, time, &row);
            }
            if n == config.steps {
                break;
            }
            let step = config.time(n + 1) - time;
            for slave in self.slaves.iter_mut() {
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
