//! The exchange schedule: connections in dependency levels (Gauss-Seidel order).

use crate::connection::{Connection, Feedthrough};
use crate::slave::VariableRef;
use std::collections::HashMap;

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
