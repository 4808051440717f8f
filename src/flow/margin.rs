//! How much the optimum worsens when one arc of it is forbidden: the *margin* of a chosen link, its
//! confidence. A re-solve per arc would cost a whole solve each; this costs a shortest-path search each.
//!
//! With the flow amount free, the optimum is a min-cost circulation of the network plus a bypass arc
//! sink → source of cost 0 and unbounded capacity. Forbidding an arc e = u → v that carries flow removes its
//! unit; the difference between the old optimum and the new one is a set of arc-disjoint cycles of the old
//! residual graph, one of them through the residual arc v → u (cost −c(e)) and the others of cost ≥ 0 (the
//! old flow is optimal). So the new optimum is the old one plus the cheapest residual cycle through v → u:
//!
//! margin(e) = −c(e) + min( d(u, v),  d(u, t) + d(s, v),  d(u, s) + d(t, v) )
//!
//! where d is the shortest distance in the residual graph without the bypass, and the second and third
//! terms are the cycles through the bypass (t → s always; s → t against the bypass's flow, which is at least
//! one path since e carries flow). A simple cycle passes the source and the sink at most once each, so one
//! use of the bypass is all there is. In tracklet form the familiar alternatives are among these: ending the
//! trajectory at u and starting a new one at v (exit + entry − link), dropping the trajectory's tail, or
//! rerouting through other links.
//!
//! The solver's final potentials make every residual reduced cost non-negative, so d(s, ·) and d(t, ·) are
//! two Dijkstra runs over the graph, and d(u, ·) one run per arc that stops as soon as no target can come
//! closer than the best cycle found (which, in tracklet form, the split at u and v bounds: the search stays
//! near the link).

use super::{Adjacency, Graph, Solution};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// For each arc index in `arcs` (each must carry flow in `solution`, the optimum of `graph`, and leave
/// neither the source nor enter the sink), the rise of the optimal cost when that arc alone is removed from
/// the graph: ≥ 0, and 0 when another optimum does without it.
///
/// Why not arcs of the source or the sink: the search runs on the arcs the solver kept, and an arc it
/// clipped stays useless without another arc only while the entry and exit arcs that justified the clip
/// are there. Removing any other arc lowers degrees and keeps every entry and exit arc, so a clipped arc
/// stays clipped (or dead).
pub fn margins(graph: &Graph, solution: &Solution, arcs: &[u32]) -> Vec<f64> {
    if arcs.is_empty() {
        return Vec::new();
    }
    let residual = Residual::new(graph, solution);
    let mut search = Search::new(graph.node_count());
    let (s, t) = (graph.source(), graph.sink());
    let from_source = search.all_distances(&residual, s);
    let from_sink = search.all_distances(&residual, t);
    arcs.iter()
        .map(|&i| {
            let a = graph.arcs()[i as usize];
            debug_assert!(solution.arc_flow[i as usize], "arc {i} carries no flow");
            debug_assert!(
                a.tail != s && a.head != t,
                "arc {i} leaves the source or enters the sink"
            );
            let best = search.cheapest_detour(&residual, a.tail, a.head, s, t, &from_source, &from_sink);
            (best - a.cost).max(0.0)
        })
        .collect()
}

/// The residual graph of the kept arcs under the solution's flow, with its potentials.
struct Residual<'a> {
    graph: &'a Graph,
    flow: &'a [bool],
    pi: &'a [f64],
    out: Adjacency,
    inc: Adjacency,
}

impl<'a> Residual<'a> {
    fn new(graph: &'a Graph, solution: &'a Solution) -> Self {
        let arcs = graph.arcs();
        let n = graph.node_count();
        let usable = |i: usize| solution.arc_usable[i];
        Residual {
            graph,
            flow: &solution.arc_flow,
            pi: &solution.potentials,
            out: Adjacency::new(n, arcs, |a| a.tail, usable),
            inc: Adjacency::new(n, arcs, |a| a.head, usable),
        }
    }

    /// Calls `f(to, reduced cost)` for every residual arc out of `v`.
    #[inline]
    fn for_each_arc(&self, v: u32, mut f: impl FnMut(u32, f64)) {
        let arcs = self.graph.arcs();
        let pv = self.pi[v as usize];
        for &i in self.out.of(v) {
            if !self.flow[i as usize] {
                let a = &arcs[i as usize];
                f(a.head, (a.cost + pv - self.pi[a.head as usize]).max(0.0));
            }
        }
        for &i in self.inc.of(v) {
            if self.flow[i as usize] {
                let a = &arcs[i as usize];
                f(a.tail, (-a.cost + pv - self.pi[a.tail as usize]).max(0.0));
            }
        }
    }
}

/// Dijkstra's state, reused from search to search (only the nodes a search touched are reset).
struct Search {
    reduced: Vec<f64>,
    settled: Vec<bool>,
    touched: Vec<u32>,
    heap: BinaryHeap<Candidate>,
}

impl Search {
    fn new(n: usize) -> Self {
        Search {
            reduced: vec![f64::INFINITY; n],
            settled: vec![false; n],
            touched: Vec::new(),
            heap: BinaryHeap::new(),
        }
    }

    fn reset(&mut self) {
        for &v in &self.touched {
            self.reduced[v as usize] = f64::INFINITY;
            self.settled[v as usize] = false;
        }
        self.touched.clear();
        self.heap.clear();
    }

    fn relax(&mut self, v: u32, key: f64) {
        let slot = &mut self.reduced[v as usize];
        if key < *slot {
            if slot.is_infinite() {
                self.touched.push(v);
            }
            *slot = key;
            self.heap.push(Candidate { key, node: v });
        }
    }

    /// The next node to settle and its reduced distance, skipping candidates already beaten.
    fn pop(&mut self) -> Option<(u32, f64)> {
        while let Some(c) = self.heap.pop() {
            if !self.settled[c.node as usize] && c.key == self.reduced[c.node as usize] {
                self.settled[c.node as usize] = true;
                return Some((c.node, c.key));
            }
        }
        None
    }

    fn settle_arcs(&mut self, residual: &Residual, v: u32, key: f64) {
        residual.for_each_arc(v, |w, rc| {
            if !self.settled[w as usize] {
                self.relax(w, key + rc);
            }
        });
    }

    /// The residual distance from `root` to every node (infinite where out of reach).
    fn all_distances(&mut self, residual: &Residual, root: u32) -> Vec<f64> {
        self.reset();
        self.relax(root, 0.0);
        while let Some((v, key)) = self.pop() {
            self.settle_arcs(residual, v, key);
        }
        let pi = residual.pi;
        let distances = self
            .reduced
            .iter()
            .enumerate()
            .map(|(x, &r)| r - pi[root as usize] + pi[x])
            .collect();
        self.reset();
        distances
    }

    /// min(d(u, v), d(u, t) + d(s, v), d(u, s) + d(t, v)): the cheapest way back from u to v once the arc
    /// u → v is given up (see the module documentation).
    #[allow(clippy::too_many_arguments)]
    fn cheapest_detour(
        &mut self,
        residual: &Residual,
        u: u32,
        v: u32,
        s: u32,
        t: u32,
        from_source: &[f64],
        from_sink: &[f64],
    ) -> f64 {
        let pi = residual.pi;
        // Each target with what is added after it: v directly, t then s ⇝ v, s then t ⇝ v.
        let targets = [(v, 0.0), (t, from_source[v as usize]), (s, from_sink[v as usize])];
        let mut done = [false; 3];
        let mut best = f64::INFINITY;
        self.reset();
        self.relax(u, 0.0);
        while let Some((x, key)) = self.pop() {
            let real = |node: u32| key - pi[u as usize] + pi[node as usize];
            for (k, &(target, extra)) in targets.iter().enumerate() {
                if x == target && !done[k] {
                    done[k] = true;
                    best = best.min(real(target) + extra);
                }
            }
            // Every target not yet settled is at least `key` away in reduced terms.
            let bound = targets
                .iter()
                .zip(&done)
                .filter(|(_, &d)| !d)
                .map(|(&(target, extra), _)| real(target) + extra)
                .fold(f64::INFINITY, f64::min);
            if bound >= best {
                break;
            }
            self.settle_arcs(residual, x, key);
        }
        self.reset();
        best
    }
}

/// A heap entry: reach `node` at reduced distance `key` (min-heap by key, then node).
#[derive(Clone, Copy, Debug)]
struct Candidate {
    key: f64,
    node: u32,
}

impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> Ordering {
        other.key.total_cmp(&self.key).then(other.node.cmp(&self.node))
    }
}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Candidate {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Candidate {}
