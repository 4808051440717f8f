//! The min-cost-flow network of cross-camera association and its exact solver.
//!
//! [`Graph`] is the general problem: nodes, arcs with a cost and capacity 1, one source and one sink, no
//! directed cycle. The flow amount is free: the optimum is the cheapest set of arc-disjoint source→sink paths,
//! however many (none, when no path has a negative cost). [`TrackletGraphBuilder`] builds the network of
//! Zhang, Li and Nevatia (CVPR 2008) over tracklets; [`solve`] finds the optimum exactly in the manner of
//! muSSP (Wang et al., NeurIPS 2019); [`margins`] says how much the optimum worsens without each of its
//! arcs; [`dimacs`] reads and writes the DIMACS-like text that other solvers
//! read, so that the solver can be held against them on the same graphs; [`random`] makes seeded random
//! tracklet graphs for the referee and the benchmark.
//!
//! No function here does I/O: the parser takes file contents, the writer returns a string.

pub mod dimacs;
mod margin;
pub mod random;
mod solve;
mod tracklet;

pub use margin::margins;
pub use solve::{solve, Solution, SolveStats};
pub use tracklet::{link_cost, TrackletCosts, TrackletGraph, TrackletGraphBuilder, TrackletId};

/// One arc: `tail → head` with a cost and capacity 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arc {
    pub tail: u32,
    pub head: u32,
    pub cost: f64,
}

/// Why a set of arcs is not a flow network the solver accepts. `arc` is the arc's index in the list given.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GraphError {
    #[error("{node_count} nodes: expected at least 2 (a source and a sink)")]
    TooFewNodes { node_count: usize },
    #[error("{node_count} nodes or {arc_count} arcs: expected fewer than 2^31 of each")]
    TooLarge { node_count: usize, arc_count: usize },
    #[error("source and sink are both node {node}: expected two different nodes")]
    SourceIsSink { node: u32 },
    #[error("the {end} node {node} is not below the node count {node_count}")]
    NodeOutOfRange {
        end: &'static str,
        node: u32,
        node_count: usize,
    },
    #[error("arc {arc}: node {node} is not below the node count {node_count}")]
    ArcNodeOutOfRange { arc: usize, node: u32, node_count: usize },
    #[error("arc {arc}: cost {cost} is not a finite number")]
    NonFiniteCost { arc: usize, cost: f64 },
    #[error("arc {arc} enters the source: expected no arc into the source")]
    ArcIntoSource { arc: usize },
    #[error("arc {arc} leaves the sink: expected no arc out of the sink")]
    ArcOutOfSink { arc: usize },
    #[error("link {link}: tracklet {tracklet} is not below the tracklet count {tracklet_count}")]
    UnknownTracklet {
        link: usize,
        tracklet: u32,
        tracklet_count: usize,
    },
    #[error("arc {arc} ({tail} → {head}) lies on a directed cycle: expected a DAG")]
    Cycle { arc: usize, tail: u32, head: u32 },
}

impl GraphError {
    /// The index of the arc concerned, when one arc is.
    pub fn arc(&self) -> Option<usize> {
        match self {
            GraphError::ArcNodeOutOfRange { arc, .. }
            | GraphError::NonFiniteCost { arc, .. }
            | GraphError::ArcIntoSource { arc }
            | GraphError::ArcOutOfSink { arc }
            | GraphError::Cycle { arc, .. } => Some(*arc),
            _ => None,
        }
    }
}

/// A validated unit-capacity DAG with one source and one sink. Parallel arcs are allowed; nodes that lie on
/// no source→sink path are allowed too (the solver ignores them).
#[derive(Clone, Debug, PartialEq)]
pub struct Graph {
    node_count: usize,
    source: u32,
    sink: u32,
    arcs: Vec<Arc>,
    /// Every node once, tails before heads (Kahn's order, smallest index first among the ready nodes).
    topological_order: Vec<u32>,
}

impl Graph {
    /// Checks the network: node ids in range, finite costs, nothing into the source or out of the sink, no
    /// directed cycle.
    pub fn new(node_count: usize, source: u32, sink: u32, arcs: Vec<Arc>) -> Result<Graph, GraphError> {
        if node_count < 2 {
            return Err(GraphError::TooFewNodes { node_count });
        }
        if node_count >= 1 << 31 || arcs.len() >= 1 << 31 {
            return Err(GraphError::TooLarge {
                node_count,
                arc_count: arcs.len(),
            });
        }
        for (end, node) in [("source", source), ("sink", sink)] {
            if node as usize >= node_count {
                return Err(GraphError::NodeOutOfRange { end, node, node_count });
            }
        }
        if source == sink {
            return Err(GraphError::SourceIsSink { node: source });
        }
        for (i, a) in arcs.iter().enumerate() {
            for node in [a.tail, a.head] {
                if node as usize >= node_count {
                    return Err(GraphError::ArcNodeOutOfRange {
                        arc: i,
                        node,
                        node_count,
                    });
                }
            }
            if !a.cost.is_finite() {
                return Err(GraphError::NonFiniteCost { arc: i, cost: a.cost });
            }
            if a.head == source {
                return Err(GraphError::ArcIntoSource { arc: i });
            }
            if a.tail == sink {
                return Err(GraphError::ArcOutOfSink { arc: i });
            }
        }
        let topological_order = topological_order(node_count, &arcs)?;
        Ok(Graph {
            node_count,
            source,
            sink,
            arcs,
            topological_order,
        })
    }

    pub fn node_count(&self) -> usize {
        self.node_count
    }

    pub fn source(&self) -> u32 {
        self.source
    }

    pub fn sink(&self) -> u32 {
        self.sink
    }

    /// The arcs in the order given to [`Graph::new`]; an arc's index is its position here.
    pub fn arcs(&self) -> &[Arc] {
        &self.arcs
    }

    /// Every node once, each arc's tail before its head.
    pub fn topological_order(&self) -> &[u32] {
        &self.topological_order
    }
}

/// Offsets into a list of arc indices grouped by node (compressed sparse rows), arcs ascending within a node.
#[derive(Clone, Debug)]
pub(crate) struct Adjacency {
    start: Vec<u32>,
    arcs: Vec<u32>,
}

impl Adjacency {
    /// Groups the arcs that `keep` accepts by `key` (the tail for out-arcs, the head for in-arcs).
    pub(crate) fn new(
        node_count: usize,
        arcs: &[Arc],
        key: impl Fn(&Arc) -> u32,
        keep: impl Fn(usize) -> bool,
    ) -> Self {
        let mut start = vec![0u32; node_count + 1];
        for (i, a) in arcs.iter().enumerate() {
            if keep(i) {
                start[key(a) as usize + 1] += 1;
            }
        }
        for v in 0..node_count {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut list = vec![0u32; start[node_count] as usize];
        for (i, a) in arcs.iter().enumerate() {
            if keep(i) {
                let slot = &mut fill[key(a) as usize];
                list[*slot as usize] = i as u32;
                *slot += 1;
            }
        }
        Adjacency { start, arcs: list }
    }

    #[inline]
    pub(crate) fn of(&self, node: u32) -> &[u32] {
        &self.arcs[self.start[node as usize] as usize..self.start[node as usize + 1] as usize]
    }
}

/// Kahn's algorithm with the smallest ready node first, or the error naming an arc on a cycle.
fn topological_order(node_count: usize, arcs: &[Arc]) -> Result<Vec<u32>, GraphError> {
    let out = Adjacency::new(node_count, arcs, |a| a.tail, |_| true);
    let mut in_degree = vec![0u32; node_count];
    for a in arcs {
        in_degree[a.head as usize] += 1;
    }
    let mut ready: std::collections::BinaryHeap<std::cmp::Reverse<u32>> = (0..node_count as u32)
        .filter(|&v| in_degree[v as usize] == 0)
        .map(std::cmp::Reverse)
        .collect();
    let mut order = Vec::with_capacity(node_count);
    while let Some(std::cmp::Reverse(v)) = ready.pop() {
        order.push(v);
        for &i in out.of(v) {
            let h = arcs[i as usize].head as usize;
            in_degree[h] -= 1;
            if in_degree[h] == 0 {
                ready.push(std::cmp::Reverse(h as u32));
            }
        }
    }
    if order.len() == node_count {
        return Ok(order);
    }
    // Every node left has an in-arc from another node left; walking such arcs backwards must come round.
    let incoming = Adjacency::new(node_count, arcs, |a| a.head, |_| true);
    let left = |v: u32| in_degree[v as usize] > 0;
    let start = (0..node_count as u32).find(|&v| left(v)).expect("some node is left");
    let mut seen_at = vec![usize::MAX; node_count];
    let mut walk: Vec<u32> = Vec::new();
    let mut v = start;
    while seen_at[v as usize] == usize::MAX {
        seen_at[v as usize] = walk.len();
        let &arc = incoming
            .of(v)
            .iter()
            .find(|&&i| left(arcs[i as usize].tail))
            .expect("a node left has an in-arc from a node left");
        walk.push(arc);
        v = arcs[arc as usize].tail;
    }
    let arc = *walk[seen_at[v as usize]..].iter().min().expect("a cycle has an arc") as usize;
    Err(GraphError::Cycle {
        arc,
        tail: arcs[arc].tail,
        head: arcs[arc].head,
    })
}
