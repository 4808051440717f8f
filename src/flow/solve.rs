//! The exact min-cost-flow solver with a free flow amount, for unit-capacity DAGs: successive shortest paths
//! (each path the cheapest augmenting one, so the k-th optimum follows from the (k−1)-th) with the ideas of
//! muSSP (Wang, Wang, Wang, Wu and Yu, "muSSP: Efficient Min-cost Flow Algorithm for Multi-object Tracking",
//! NeurIPS 2019), implemented from the paper's ideas:
//!
//! 1. **Clipping.** An arc u → v (u not the source, v not the sink) is removed before solving when u has exactly
//!    one in-arc, v has exactly one out-arc, arcs u → sink and source → v exist, and
//!    cost(u → v) > cost(u → sink) + cost(source → v) (the cheapest such arcs). This is safe: at most one unit
//!    passes through u and through v, so in any flow that uses u → v the arcs u → sink and source → v are
//!    empty, and ending the path at u and starting a new one at v is feasible and strictly cheaper; the flow
//!    amount being free, an optimum never uses the arc. In tracklet form (u a tracklet's end, v another's
//!    start) this is exactly "a link costs more than exit + entry".
//! 2. **Pruning.** Nodes that the source cannot reach or that cannot reach the sink never carry flow.
//! 3. **DAG initialisation.** The potentials start as the shortest distances from the source, computed in
//!    topological order in O(nodes + arcs); every reduced cost is then ≥ 0 and the shortest-path tree gives the
//!    first path without a Dijkstra run.
//! 4. **Updates limited to what the last path changed.** The solver keeps a shortest-path tree of *tight*
//!    nodes (reduced distance 0 from the source along tree arcs of reduced cost 0). Augmenting along a path
//!    reverses its arcs, which invalidates exactly the tree paths through them: the subtree below the path's
//!    first node. Only those nodes are reset (made *loose*) and only arcs from tight to loose nodes seed the
//!    next Dijkstra run, which stops as soon as the sink is settled. Loose nodes that are not settled take the
//!    sink's distance as their potential increase, through one shared offset instead of a pass over them; heap
//!    entries are keyed so that the offset cancels, and stay valid across runs (stale ones are skipped by an
//!    epoch stamp per node). The sink, whose in-arcs are as many as the tracklets, keeps its candidates in a
//!    heap of its own, keyed by potential of the tail + arc cost, which does not change while the tail stays
//!    tight (muSSP's sink heap).
//!
//! The k-th path's cost is non-decreasing in k, so the solver stops at the first path that would not lower the
//! total cost (cost ≥ −1e−12 · Σ|arc cost| along it, the rounding allowance), or when no path is left.
//! Deterministic: heaps order by (key, node, arc), the DAG pass takes the lowest arc index among equal
//! distances, and paths are read from the flow by arc index.

use super::{Adjacency, Arc, Graph};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The optimum: the chosen source → sink paths, their total cost, the flow per arc and how the solve went.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// Σ cost over arcs with flow, summed in arc order.
    pub cost: f64,
    /// Node sequences from the source to the sink, ordered by their first arc's index; at a node with several
    /// flows in and out (not in tracklet form) the out-arcs are taken in index order.
    pub paths: Vec<Vec<u32>>,
    /// Whether each arc carries flow, by arc index.
    pub arc_flow: Vec<bool>,
    /// Whether the solver kept each arc (not clipped, both ends on some source → sink path), by arc index:
    /// an optimum never needs the others, even with some arc forbidden.
    pub arc_usable: Vec<bool>,
    /// Node potentials under which every residual arc of the kept arcs (along an arc without flow, against
    /// one with flow) has a non-negative reduced cost `cost + π(from) − π(to)`: the certificate of
    /// optimality, and what lets [`super::margins`] run Dijkstra on the final residual graph.
    pub potentials: Vec<f64>,
    pub stats: SolveStats,
}

/// Counts of the work done (time is the caller's to measure: nothing here reads a clock).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct SolveStats {
    /// Paths in the optimum.
    pub paths: usize,
    /// Dijkstra runs (the first path comes from the DAG pass; each run after an augmentation looks for the next).
    pub dijkstra_runs: usize,
    /// Nodes settled, summed over the Dijkstra runs.
    pub settled_nodes: u64,
    /// Nodes whose shortest path an augmentation cut, summed over the augmentations.
    pub reset_nodes: u64,
    /// Arcs removed by clipping.
    pub clipped_arcs: usize,
    /// Nodes on no source → sink path.
    pub pruned_nodes: usize,
}

const NONE: u32 = u32::MAX;

/// Solves the network exactly; see the module documentation for the method.
pub fn solve(graph: &Graph) -> Solution {
    let arcs = graph.arcs();
    let n = graph.node_count();
    let (s, t) = (graph.source(), graph.sink());
    let clipped = clipped_arcs(graph);
    let alive = alive_nodes(graph, &clipped);
    let usable = |i: usize| !clipped[i] && alive[arcs[i].tail as usize] && alive[arcs[i].head as usize];
    let mut stats = SolveStats {
        clipped_arcs: clipped.iter().filter(|&&c| c).count(),
        pruned_nodes: alive.iter().filter(|&&a| !a).count(),
        ..SolveStats::default()
    };
    let mut solver = Solver {
        arcs,
        out: Adjacency::new(n, arcs, |a| a.tail, usable),
        inc: Adjacency::new(n, arcs, |a| a.head, usable),
        flow: vec![false; arcs.len()],
        pi: vec![0.0; n],
        offset0: vec![0.0; n],
        tight: vec![false; n],
        epoch: vec![0; n],
        parent: vec![NONE; n],
        tree: Tree::new(n),
        heap: BinaryHeap::new(),
        sink_heap: BinaryHeap::new(),
        offset: 0.0,
        s,
        t,
    };
    if alive[t as usize] {
        solver.initialise(graph, &alive);
        solver.run(&mut stats);
    }
    let cost = arcs
        .iter()
        .zip(&solver.flow)
        .filter(|(_, &f)| f)
        .map(|(a, _)| a.cost)
        .sum();
    let paths = solver.paths();
    stats.paths = paths.len();
    let potentials = (0..n).map(|v| solver.potential(v)).collect();
    Solution {
        cost,
        paths,
        arc_usable: (0..arcs.len()).map(usable).collect(),
        arc_flow: solver.flow,
        potentials,
        stats,
    }
}

/// The arcs that clipping removes (condition in the module documentation).
pub(super) fn clipped_arcs(graph: &Graph) -> Vec<bool> {
    let n = graph.node_count();
    let (s, t) = (graph.source(), graph.sink());
    let mut in_degree = vec![0u32; n];
    let mut out_degree = vec![0u32; n];
    let mut exit = vec![f64::INFINITY; n];
    let mut entry = vec![f64::INFINITY; n];
    for a in graph.arcs() {
        in_degree[a.head as usize] += 1;
        out_degree[a.tail as usize] += 1;
        if a.head == t {
            exit[a.tail as usize] = exit[a.tail as usize].min(a.cost);
        }
        if a.tail == s {
            entry[a.head as usize] = entry[a.head as usize].min(a.cost);
        }
    }
    graph
        .arcs()
        .iter()
        .map(|a| {
            let (u, v) = (a.tail as usize, a.head as usize);
            a.tail != s
                && a.head != t
                && in_degree[u] == 1
                && out_degree[v] == 1
                && exit[u].is_finite()
                && entry[v].is_finite()
                && a.cost > exit[u] + entry[v]
        })
        .collect()
}

/// Nodes on some source → sink path of unclipped arcs.
fn alive_nodes(graph: &Graph, clipped: &[bool]) -> Vec<bool> {
    let n = graph.node_count();
    let arcs = graph.arcs();
    let reach = |start: u32, key: fn(&Arc) -> u32, other: fn(&Arc) -> u32| {
        let adjacency = Adjacency::new(n, arcs, key, |i| !clipped[i]);
        let mut seen = vec![false; n];
        let mut stack = vec![start];
        seen[start as usize] = true;
        while let Some(v) = stack.pop() {
            for &i in adjacency.of(v) {
                let w = other(&arcs[i as usize]);
                if !seen[w as usize] {
                    seen[w as usize] = true;
                    stack.push(w);
                }
            }
        }
        seen
    };
    let from_source = reach(graph.source(), |a| a.tail, |a| a.head);
    let to_sink = reach(graph.sink(), |a| a.head, |a| a.tail);
    from_source.iter().zip(&to_sink).map(|(a, b)| *a && *b).collect()
}

/// A residual arc: `arc << 1` along the arc (it carries no flow), `arc << 1 | 1` against it (it does).
type Residual = u32;

struct Solver<'a> {
    arcs: &'a [Arc],
    /// Usable arcs by tail and by head.
    out: Adjacency,
    inc: Adjacency,
    flow: Vec<bool>,
    /// A tight node's potential; a loose node's potential when it was made loose (its *base*).
    pi: Vec<f64>,
    /// For a loose node, `offset` when it was made loose: its potential is `pi + offset − offset0`.
    offset0: Vec<f64>,
    tight: Vec<bool>,
    /// Bumped whenever a node turns tight or loose; heap entries carry the stamps they were made with.
    epoch: Vec<u32>,
    /// A tight node's tree arc (residual, into it); `NONE` for the source and loose nodes.
    parent: Vec<Residual>,
    tree: Tree,
    /// Candidates for loose nodes other than the sink.
    heap: BinaryHeap<Entry>,
    /// Candidates for the sink.
    sink_heap: BinaryHeap<SinkEntry>,
    /// The sum of the sink's reduced distances over the Dijkstra runs so far: what every loose node not yet
    /// settled has added to its potential.
    offset: f64,
    s: u32,
    t: u32,
}

impl Solver<'_> {
    #[inline]
    fn from(&self, r: Residual) -> u32 {
        let a = &self.arcs[(r >> 1) as usize];
        if r & 1 == 0 {
            a.tail
        } else {
            a.head
        }
    }

    #[inline]
    fn to(&self, r: Residual) -> u32 {
        let a = &self.arcs[(r >> 1) as usize];
        if r & 1 == 0 {
            a.head
        } else {
            a.tail
        }
    }

    #[inline]
    fn cost(&self, r: Residual) -> f64 {
        let c = self.arcs[(r >> 1) as usize].cost;
        if r & 1 == 0 {
            c
        } else {
            -c
        }
    }

    /// A node's potential: its own when tight; when loose, its base plus what the sink's distances added
    /// since it was made loose.
    fn potential(&self, v: usize) -> f64 {
        if self.tight[v] {
            self.pi[v]
        } else {
            self.pi[v] + self.offset - self.offset0[v]
        }
    }

    /// Potentials = shortest distances from the source in topological order; every alive node tight.
    fn initialise(&mut self, graph: &Graph, alive: &[bool]) {
        let s = self.s;
        self.tight[s as usize] = true;
        for &v in graph.topological_order() {
            if v == s || !alive[v as usize] {
                continue;
            }
            let (mut best, mut best_arc) = (f64::INFINITY, NONE);
            for &i in self.inc.of(v) {
                let a = &self.arcs[i as usize];
                let d = self.pi[a.tail as usize] + a.cost;
                if d < best {
                    (best, best_arc) = (d, i);
                }
            }
            debug_assert!(best_arc != NONE, "an alive node has an in-arc from an alive node");
            self.pi[v as usize] = best;
            self.parent[v as usize] = best_arc << 1;
            self.tight[v as usize] = true;
            self.tree.attach(v, self.arcs[best_arc as usize].tail);
        }
        for k in 0..self.inc.of(self.t).len() {
            let i = self.inc.of(self.t)[k];
            let u = self.arcs[i as usize].tail;
            self.push_sink(u, i);
        }
    }

    fn run(&mut self, stats: &mut SolveStats) {
        let (s, t) = (self.s, self.t);
        let mut path: Vec<Residual> = Vec::new();
        let mut affected: Vec<u32> = Vec::new();
        while self.tight[t as usize] {
            // The tree path to the sink is the cheapest augmenting path; its reduced cost is 0, its cost π(t).
            path.clear();
            let (mut cost, mut magnitude) = (0.0, 0.0);
            let mut v = t;
            while v != s {
                let r = self.parent[v as usize];
                path.push(r);
                cost += self.cost(r);
                magnitude += self.cost(r).abs();
                v = self.from(r);
            }
            if cost >= -1e-12 * magnitude {
                break;
            }
            for &r in &path {
                self.flow[(r >> 1) as usize] = r & 1 == 0;
            }
            // Every tree path through the reversed arcs starts with the path's first arc.
            let first = self.to(*path.last().expect("the sink is not the source"));
            self.tree.subtree(first, &mut affected);
            for &v in &affected {
                let v = v as usize;
                self.tight[v] = false;
                self.epoch[v] += 1;
                self.offset0[v] = self.offset;
                self.parent[v] = NONE;
            }
            self.tree.clear(&affected);
            stats.reset_nodes += affected.len() as u64;
            for &v in &affected {
                if v != t {
                    self.seed(v);
                }
            }
            stats.dijkstra_runs += 1;
            self.dijkstra(stats);
        }
    }

    /// Pushes the residual arcs from tight nodes into the loose node `v`.
    fn seed(&mut self, v: u32) {
        for k in 0..self.inc.of(v).len() {
            let i = self.inc.of(v)[k];
            if !self.flow[i as usize] && self.tight[self.arcs[i as usize].tail as usize] {
                self.push(i << 1);
            }
        }
        for k in 0..self.out.of(v).len() {
            let i = self.out.of(v)[k];
            if self.flow[i as usize] && self.tight[self.arcs[i as usize].head as usize] {
                self.push(i << 1 | 1);
            }
        }
    }

    /// A candidate along residual arc `r` from a tight node to a loose node other than the sink. Its key is the
    /// head's reduced distance plus the shared offset, which does not change while both ends keep their state.
    fn push(&mut self, r: Residual) {
        let (u, v) = (self.from(r) as usize, self.to(r) as usize);
        let key = self.pi[u] + self.cost(r) - self.pi[v] + self.offset0[v];
        self.heap.push(Entry {
            key,
            node: v as u32,
            arc: r,
            node_epoch: self.epoch[v],
            tail_epoch: self.epoch[u],
        });
    }

    /// A candidate for the sink along arc `arc` from the tight node `u`.
    fn push_sink(&mut self, u: u32, arc: u32) {
        self.sink_heap.push(SinkEntry {
            key: self.pi[u as usize] + self.arcs[arc as usize].cost,
            arc,
            tail_epoch: self.epoch[u as usize],
        });
    }

    fn entry_valid(&self, e: &Entry) -> bool {
        let u = self.from(e.arc) as usize;
        let v = e.node as usize;
        !self.tight[v]
            && self.epoch[v] == e.node_epoch
            && self.tight[u]
            && self.epoch[u] == e.tail_epoch
            && self.flow[(e.arc >> 1) as usize] == (e.arc & 1 == 1)
    }

    fn sink_entry_valid(&self, e: &SinkEntry) -> bool {
        let u = self.arcs[e.arc as usize].tail as usize;
        self.tight[u] && self.epoch[u] == e.tail_epoch && !self.flow[e.arc as usize]
    }

    /// Settles loose nodes in order of reduced distance until the sink is settled (or nothing is left).
    fn dijkstra(&mut self, stats: &mut SolveStats) {
        let t = self.t as usize;
        let mut last_key = None;
        loop {
            while self.heap.peek().is_some_and(|e| !self.entry_valid(e)) {
                self.heap.pop();
            }
            while self.sink_heap.peek().is_some_and(|e| !self.sink_entry_valid(e)) {
                self.sink_heap.pop();
            }
            let sink_key = self.sink_heap.peek().map(|e| e.key - self.pi[t] + self.offset0[t]);
            let take_sink = match (self.heap.peek(), sink_key) {
                (None, None) => {
                    // The sink is out of reach: every loose node left is unreachable, and raising their
                    // potentials by the largest distance settled keeps every reduced cost non-negative.
                    if let Some(key) = last_key {
                        self.offset = key;
                    }
                    return;
                }
                (None, Some(_)) => true,
                (Some(_), None) => false,
                (Some(e), Some(k)) => k.total_cmp(&e.key).then(self.t.cmp(&e.node)) == Ordering::Less,
            };
            let (v, r, key) = if take_sink {
                let e = self.sink_heap.pop().expect("peeked");
                (self.t, e.arc << 1, sink_key.expect("peeked"))
            } else {
                let e = self.heap.pop().expect("peeked");
                (e.node, e.arc, e.key)
            };
            last_key = Some(key);
            let u = self.from(r);
            self.pi[v as usize] = self.pi[u as usize] + self.cost(r);
            self.tight[v as usize] = true;
            self.epoch[v as usize] += 1;
            self.parent[v as usize] = r;
            self.tree.attach(v, u);
            stats.settled_nodes += 1;
            if v == self.t {
                // Loose nodes left unsettled add the sink's reduced distance to their potentials.
                self.offset = key;
                return;
            }
            for k in 0..self.out.of(v).len() {
                let i = self.out.of(v)[k];
                let w = self.arcs[i as usize].head;
                if self.flow[i as usize] {
                    continue;
                }
                if w == self.t {
                    self.push_sink(v, i);
                } else if !self.tight[w as usize] {
                    self.push(i << 1);
                }
            }
            for k in 0..self.inc.of(v).len() {
                let i = self.inc.of(v)[k];
                let w = self.arcs[i as usize].tail;
                if self.flow[i as usize] && !self.tight[w as usize] {
                    self.push(i << 1 | 1);
                }
            }
        }
    }

    /// The flow as paths, each out-arc of the source with flow starting one, out-arcs taken in index order.
    fn paths(&self) -> Vec<Vec<u32>> {
        let mut next = vec![0u32; self.tight.len()];
        let mut paths = Vec::new();
        for &first in self.out.of(self.s) {
            if !self.flow[first as usize] {
                continue;
            }
            let mut path = vec![self.s];
            let mut v = self.arcs[first as usize].head;
            path.push(v);
            while v != self.t {
                let out = self.out.of(v);
                let k = (next[v as usize] as usize..out.len())
                    .find(|&k| self.flow[out[k] as usize])
                    .expect("flow is conserved at every node but the source and the sink");
                next[v as usize] = k as u32 + 1;
                v = self.arcs[out[k] as usize].head;
                path.push(v);
            }
            paths.push(path);
        }
        paths
    }
}

/// A candidate for a loose node: reach `node` along `arc`, at reduced distance `key − offset`.
#[derive(Clone, Copy, Debug)]
struct Entry {
    key: f64,
    node: u32,
    arc: Residual,
    node_epoch: u32,
    tail_epoch: u32,
}

/// A candidate for the sink along `arc`: potential of its tail + the arc's cost.
#[derive(Clone, Copy, Debug)]
struct SinkEntry {
    key: f64,
    arc: u32,
    tail_epoch: u32,
}

// Min-heaps: the smallest key first, then the smallest node, then the smallest arc.
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .key
            .total_cmp(&self.key)
            .then(other.node.cmp(&self.node))
            .then(other.arc.cmp(&self.arc))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Entry {}

impl Ord for SinkEntry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.key.total_cmp(&self.key).then(other.arc.cmp(&self.arc))
    }
}

impl PartialOrd for SinkEntry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for SinkEntry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for SinkEntry {}

/// The shortest-path tree as child lists (first child, siblings both ways), so that a subtree is cut in O(1)
/// and listed in O(its size).
struct Tree {
    parent: Vec<u32>,
    first_child: Vec<u32>,
    next: Vec<u32>,
    prev: Vec<u32>,
}

impl Tree {
    fn new(n: usize) -> Self {
        Tree {
            parent: vec![NONE; n],
            first_child: vec![NONE; n],
            next: vec![NONE; n],
            prev: vec![NONE; n],
        }
    }

    fn attach(&mut self, child: u32, parent: u32) {
        let (c, p) = (child as usize, parent as usize);
        let head = self.first_child[p];
        self.next[c] = head;
        self.prev[c] = NONE;
        if head != NONE {
            self.prev[head as usize] = child;
        }
        self.first_child[p] = child;
        self.parent[c] = parent;
    }

    /// Cuts `root` from its parent and lists `root` and every node below it into `out`.
    fn subtree(&mut self, root: u32, out: &mut Vec<u32>) {
        let r = root as usize;
        let (prev, next) = (self.prev[r], self.next[r]);
        if prev == NONE {
            self.first_child[self.parent[r] as usize] = next;
        } else {
            self.next[prev as usize] = next;
        }
        if next != NONE {
            self.prev[next as usize] = prev;
        }
        out.clear();
        out.push(root);
        let mut k = 0;
        while k < out.len() {
            let mut c = self.first_child[out[k] as usize];
            while c != NONE {
                out.push(c);
                c = self.next[c as usize];
            }
            k += 1;
        }
    }

    /// Forgets the links of nodes cut out by [`Tree::subtree`].
    fn clear(&mut self, nodes: &[u32]) {
        for &v in nodes {
            let v = v as usize;
            self.parent[v] = NONE;
            self.first_child[v] = NONE;
            self.next[v] = NONE;
            self.prev[v] = NONE;
        }
    }
}
