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
//!    epoch stamp per node). The sink, whose in-arcs are as many as the tracklets, keeps its candidates apart
//!    (muSSP's sink heap), as a tournament tree over its in-arcs keyed by potential of the tail + arc cost,
//!    which does not change while the tail stays tight: a reset or a settling updates the tail's leaves, and
//!    nothing stale is ever popped.
//! 5. **A monotone heap and compressed rows.** The keys of loose nodes never go below the last key taken, over
//!    all runs, so they sit in a radix heap (O(1) push, cheap pops) instead of a binary heap; the arcs kept
//!    are laid out by tail (ends, cost and state side by side) and indexed by head: two passes over the arcs
//!    (degrees, clipping) and one fill per direction, rows counted in place and filled from their ends.
//!
//! The k-th path's cost is non-decreasing in k, so the solver stops at the first path that would not lower the
//! total cost (cost ≥ −1e−12 · Σ|arc cost| along it, the rounding allowance), or when no path is left.
//! Deterministic: the same graph gives the same sequence of operations (the radix heap takes equal keys
//! last in, first out; the sink heap orders by key, then arc index), the DAG pass takes the lowest arc index
//! among equal distances, and paths are read from the flow by arc index.

use super::Graph;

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

/// The top bit of a slot's tail marks an arc with flow (residual against it), that of its head a dead arc
/// (an end on no source → sink path: never residual); an arc with neither is free (residual along it).
/// Node ids are below 2^31.
const MARK: u32 = 1 << 31;

/// Solves the network exactly; see the module documentation for the method.
pub fn solve(graph: &Graph) -> Solution {
    let net = Network::new(graph);
    let n = graph.node_count();
    let (s, t) = (graph.source(), graph.sink());
    let mut solver = Solver {
        nodes: vec![Node::default(); n],
        heap: RadixHeap::new(),
        sink: SinkTree::default(),
        offset: 0.0,
        s,
        t,
        net,
    };
    solver.initialise(graph.topological_order());
    let mut stats = SolveStats {
        clipped_arcs: solver.net.clipped_count,
        pruned_nodes: solver.net.alive.iter().filter(|&&a| !a).count(),
        ..SolveStats::default()
    };
    if solver.net.alive[t as usize] {
        solver.run(&mut stats);
    }
    let net = &solver.net;
    let mut arc_flow = vec![false; graph.arcs().len()];
    let mut arc_usable = vec![false; graph.arcs().len()];
    // Each node's first out-arc with flow, and its head, for reading the paths without visiting the slots.
    let mut flow_out = vec![(NONE, NONE); n];
    for (slot, a) in net.slots.iter().enumerate() {
        let arc = net.arc[slot] as usize;
        arc_flow[arc] = a.flow();
        arc_usable[arc] = !a.dead();
        if a.flow() && flow_out[a.tail() as usize].0 == NONE {
            flow_out[a.tail() as usize] = (slot as u32, a.head());
        }
    }
    let cost = graph
        .arcs()
        .iter()
        .zip(&arc_flow)
        .filter(|(_, &f)| f)
        .map(|(a, _)| a.cost)
        .sum();
    let paths = solver.paths(flow_out);
    stats.paths = paths.len();
    let potentials = (0..n).map(|v| solver.potential(v)).collect();
    Solution {
        cost,
        paths,
        arc_flow,
        arc_usable,
        potentials,
        stats,
    }
}

/// The arcs the solver keeps in compressed rows: *slots* grouped by tail (arc index order within a node),
/// each with its ends, cost and state side by side; and the slots grouped by head.
struct Network {
    out_start: Vec<u32>,
    slots: Vec<Slot>,
    /// The arc index of each slot.
    arc: Vec<u32>,
    in_start: Vec<u32>,
    in_slot: Vec<u32>,
    alive: Vec<bool>,
    clipped_count: usize,
}

impl Network {
    /// Lays out the arcs that clipping keeps; every slot starts free, every node dead (see
    /// [`Solver::initialise`]). Two passes over the arcs (degrees, then clipping) and one fill per direction:
    /// the rows are counted in place and filled from their ends backwards, so that each ends in arc order (by
    /// tail) and in slot order (by head) with its start left behind.
    fn new(graph: &Graph) -> Self {
        let n = graph.node_count();
        let arcs = graph.arcs();
        let (s, t) = (graph.source(), graph.sink());
        // out_start[v] and in_start[v] first count v's out- and in-arcs; with the cheapest exit and entry of
        // each node they decide clipping.
        let mut out_start = vec![0u32; n + 1];
        let mut in_start = vec![0u32; n + 1];
        let mut exit = vec![f64::INFINITY; n];
        let mut entry = vec![f64::INFINITY; n];
        for a in arcs {
            out_start[a.tail as usize] += 1;
            in_start[a.head as usize] += 1;
            if a.head == t {
                exit[a.tail as usize] = exit[a.tail as usize].min(a.cost);
            }
            if a.tail == s {
                entry[a.head as usize] = entry[a.head as usize].min(a.cost);
            }
        }
        let clipped: Vec<u32> = (0..arcs.len() as u32)
            .filter(|&i| {
                let a = &arcs[i as usize];
                let (u, v) = (a.tail as usize, a.head as usize);
                a.tail != s && a.head != t && in_start[u] == 1 && out_start[v] == 1 && a.cost > exit[u] + entry[v]
            })
            .collect();
        drop((exit, entry));
        for &i in &clipped {
            out_start[arcs[i as usize].tail as usize] -= 1;
            in_start[arcs[i as usize].head as usize] -= 1;
        }
        // Counts to row ends (the extra entry n ends the last row).
        let (mut out_end, mut in_end) = (0u32, 0u32);
        for v in 0..=n {
            out_end += out_start[v];
            out_start[v] = out_end;
            in_end += in_start[v];
            in_start[v] = in_end;
        }
        let m = out_end as usize;
        let empty = Slot {
            tail_flow: 0,
            head_dead: 0,
            cost: 0.0,
        };
        let mut slots = vec![empty; m];
        let mut arc = vec![0u32; m];
        let mut next_clipped = clipped.len();
        for (i, a) in arcs.iter().enumerate().rev() {
            if next_clipped > 0 && clipped[next_clipped - 1] as usize == i {
                next_clipped -= 1;
                continue;
            }
            let row = &mut out_start[a.tail as usize];
            *row -= 1;
            slots[*row as usize] = Slot {
                tail_flow: a.tail,
                head_dead: a.head,
                cost: a.cost,
            };
            arc[*row as usize] = i as u32;
        }
        let mut in_slot = vec![0u32; m];
        for (k, slot) in slots.iter().enumerate().rev() {
            let row = &mut in_start[slot.head() as usize];
            *row -= 1;
            in_slot[*row as usize] = k as u32;
        }
        Network {
            out_start,
            slots,
            arc,
            in_start,
            in_slot,
            alive: vec![false; n],
            clipped_count: clipped.len(),
        }
    }

    #[inline]
    fn out(&self, v: u32) -> std::ops::Range<usize> {
        self.out_start[v as usize] as usize..self.out_start[v as usize + 1] as usize
    }
}

/// One kept arc in 16 bytes: its ends, with its state in their top bits (see `MARK`), and its cost.
#[derive(Clone, Copy, Debug)]
struct Slot {
    tail_flow: u32,
    head_dead: u32,
    cost: f64,
}

impl Slot {
    #[inline]
    fn tail(&self) -> u32 {
        self.tail_flow & !MARK
    }

    #[inline]
    fn head(&self) -> u32 {
        self.head_dead & !MARK
    }

    #[inline]
    fn flow(&self) -> bool {
        self.tail_flow & MARK != 0
    }

    #[inline]
    fn dead(&self) -> bool {
        self.head_dead & MARK != 0
    }

    /// Neither with flow nor dead: residual along the arc.
    #[inline]
    fn free(&self) -> bool {
        (self.tail_flow | self.head_dead) & MARK == 0
    }

    #[inline]
    fn set_flow(&mut self, flow: bool) {
        self.tail_flow = if flow {
            self.tail_flow | MARK
        } else {
            self.tail_flow & !MARK
        };
    }

    #[inline]
    fn set_dead(&mut self) {
        self.head_dead |= MARK;
    }
}

/// Everything the solver keeps about a node, side by side in 32 bytes (a node's visit touches half a cache
/// line).
#[derive(Clone, Copy, Debug)]
struct Node {
    /// A tight node's potential; a loose node's potential when it was made loose (its *base*).
    pi: f64,
    /// A loose node's `offset0`, or a tight node's tree arc and tree parent (see the accessors): a loose
    /// node has no tree arc, and a tight node needs no offset.
    link: u64,
    /// Bumped whenever the node turns tight or loose, so even exactly when it is tight (nodes start loose);
    /// heap entries carry the stamps they were made with.
    epoch: u32,
    /// The shortest-path tree below the source's children as child lists (first child, next sibling), so that
    /// a subtree is listed in O(its size). The source keeps no list: an augmentation cuts the subtree of one
    /// of its children, which then needs no unlinking.
    first_child: u32,
    next: u32,
    /// The sink tree's leaf of the node's first arc into the sink (its others follow), `NONE` without one.
    sink_leaf: u32,
}

impl Node {
    #[inline]
    fn tight(&self) -> bool {
        self.epoch & 1 == 0
    }

    /// For a loose node, `offset` when it was made loose: its potential is `pi + offset − offset0`.
    #[inline]
    fn offset0(&self) -> f64 {
        f64::from_bits(self.link)
    }

    /// A tight node's tree arc (residual, into it); not the source's.
    #[inline]
    fn parent(&self) -> Residual {
        (self.link >> 32) as u32
    }

    /// A tight node's parent in the tree (the tail of its tree arc, kept so that a walk up the tree does
    /// not wait on the arcs); not the source's.
    #[inline]
    fn up(&self) -> u32 {
        self.link as u32
    }

    #[inline]
    fn set_tree_arc(&mut self, parent: Residual, up: u32) {
        self.link = (parent as u64) << 32 | up as u64;
    }
}

impl Default for Node {
    fn default() -> Self {
        Node {
            pi: 0.0,
            link: 0.0f64.to_bits(),
            epoch: 1,
            first_child: NONE,
            next: NONE,
            sink_leaf: NONE,
        }
    }
}

/// A residual arc: `slot << 1` along the slot's arc (it carries no flow), `slot << 1 | 1` against it (it does).
type Residual = u32;

struct Solver {
    net: Network,
    nodes: Vec<Node>,
    /// Candidates for loose nodes other than the sink.
    heap: RadixHeap,
    /// Candidates for the sink.
    sink: SinkTree,
    /// The sum of the sink's reduced distances over the Dijkstra runs so far: what every loose node not yet
    /// settled has added to its potential.
    offset: f64,
    s: u32,
    t: u32,
}

impl Solver {
    #[inline]
    fn from(&self, r: Residual) -> u32 {
        let slot = (r >> 1) as usize;
        if r & 1 == 0 {
            self.net.slots[slot].tail()
        } else {
            self.net.slots[slot].head()
        }
    }

    #[inline]
    fn to(&self, r: Residual) -> u32 {
        let slot = (r >> 1) as usize;
        if r & 1 == 0 {
            self.net.slots[slot].head()
        } else {
            self.net.slots[slot].tail()
        }
    }

    #[inline]
    fn cost(&self, r: Residual) -> f64 {
        let c = self.net.slots[(r >> 1) as usize].cost;
        if r & 1 == 0 {
            c
        } else {
            -c
        }
    }

    /// A node's potential: its own when tight; when loose, its base plus what the sink's distances added
    /// since it was made loose.
    fn potential(&self, v: usize) -> f64 {
        if self.nodes[v].tight() {
            self.nodes[v].pi
        } else {
            self.nodes[v].pi + self.offset - self.nodes[v].offset0()
        }
    }

    /// Prunes and initialises: a node is alive when it is on some source → sink path of kept arcs; a slot
    /// with a dead end is dead; potentials = shortest distances from the source, every alive node tight. A
    /// pass in reverse topological order marks the nodes that reach the sink; one in topological order keeps
    /// those an alive node enters, which are then alive (their in-arcs from alive nodes are exactly those
    /// of the kept ones; the distances are taken over them at once, and the tree is hung in this order).
    fn initialise(&mut self, order: &[u32]) {
        let (s, t) = (self.s, self.t);
        let net = &mut self.net;
        let mut alive = std::mem::take(&mut net.alive);
        // First `alive` means "reaches the sink"; from the forward pass on, nodes before the current one in
        // topological order hold whether they are alive.
        alive[t as usize] = true;
        for &u in order.iter().rev() {
            if u != t {
                alive[u as usize] = net.out(u).any(|slot| alive[net.slots[slot].head() as usize]);
            }
        }
        self.nodes[s as usize].epoch = 0;
        for &v in order {
            if v == s {
                continue;
            }
            let (mut best, mut best_slot) = (f64::INFINITY, NONE);
            let reaches = alive[v as usize];
            for k in net.in_start[v as usize]..net.in_start[v as usize + 1] {
                let slot = net.in_slot[k as usize];
                let a = &mut net.slots[slot as usize];
                if !reaches || !alive[a.tail() as usize] {
                    a.set_dead();
                    continue;
                }
                let d = self.nodes[a.tail() as usize].pi + a.cost;
                // The first slot by head (tail order, then arc order) among equal distances.
                if d < best {
                    (best, best_slot) = (d, slot);
                }
            }
            if best_slot == NONE {
                alive[v as usize] = false;
                continue;
            }
            let tail = net.slots[best_slot as usize].tail();
            let node = &mut self.nodes[v as usize];
            node.pi = best;
            node.set_tree_arc(best_slot << 1, tail);
            node.epoch = 0;
            attach(&mut self.nodes, v, tail, s);
        }
        self.net.alive = alive;
        if !self.net.alive[t as usize] {
            return;
        }
        let net = &mut self.net;
        let sink_slots = &net.in_slot[net.in_start[t as usize] as usize..net.in_start[t as usize + 1] as usize];
        let mut leaves = Vec::with_capacity(sink_slots.len());
        for (leaf, &slot) in sink_slots.iter().enumerate() {
            let a = &net.slots[slot as usize];
            // A node's arcs into the sink are side by side among the sink's in-arcs, in the order of its row.
            let tail = a.tail() as usize;
            if self.nodes[tail].sink_leaf == NONE {
                self.nodes[tail].sink_leaf = leaf as u32;
            }
            leaves.push(if a.free() {
                (self.nodes[tail].pi + a.cost, slot)
            } else {
                (f64::INFINITY, slot)
            });
        }
        self.sink = SinkTree::new(&leaves);
    }

    fn run(&mut self, stats: &mut SolveStats) {
        let (s, t) = (self.s, self.t);
        let mut path: Vec<Residual> = Vec::new();
        let mut affected: Vec<u32> = Vec::new();
        while self.nodes[t as usize].tight() {
            // The tree path to the sink is the cheapest augmenting path; its reduced cost is 0, its cost π(t).
            path.clear();
            let (mut cost, mut magnitude) = (0.0, 0.0);
            let mut v = t;
            while v != s {
                let node = &self.nodes[v as usize];
                let r = node.parent();
                path.push(r);
                cost += self.cost(r);
                magnitude += self.cost(r).abs();
                v = node.up();
            }
            if cost >= -1e-12 * magnitude {
                break;
            }
            for &r in &path {
                self.net.slots[(r >> 1) as usize].set_flow(r & 1 == 0);
            }
            // The arc into the sink now carries flow (its tail is reset below, unless it is the source).
            self.sink.set(self.sink_leaf((path[0] >> 1) as usize), f64::INFINITY);
            // Every tree path through the reversed arcs starts with the path's first arc.
            let first = self.to(*path.last().expect("the sink is not the source"));
            self.subtree(first, &mut affected);
            for &v in &affected {
                let node = &mut self.nodes[v as usize];
                debug_assert!(node.tight(), "the tree holds tight nodes");
                node.epoch += 1;
                node.link = self.offset.to_bits();
                node.first_child = NONE;
                node.next = NONE;
            }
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

    /// The sink tree's leaf of `slot`, an arc into the sink: its tail's first, plus its tail's arcs into the
    /// sink before it.
    fn sink_leaf(&self, slot: usize) -> u32 {
        let u = self.net.slots[slot].tail();
        let before = self.net.out(u).start..slot;
        self.nodes[u as usize].sink_leaf + before.filter(|&k| self.net.slots[k].head() == self.t).count() as u32
    }

    /// Pushes the residual arcs from tight nodes into the loose node `v` (just reset), and empties the sink's
    /// leaves of its free arcs into the sink.
    fn seed(&mut self, v: u32) {
        for k in self.net.in_start[v as usize]..self.net.in_start[v as usize + 1] {
            let slot = self.net.in_slot[k as usize];
            if self.net.slots[slot as usize].free() && self.nodes[self.net.slots[slot as usize].tail() as usize].tight()
            {
                self.push(slot << 1);
            }
        }
        let mut leaf = self.nodes[v as usize].sink_leaf;
        for slot in self.net.out(v) {
            let a = &self.net.slots[slot];
            if a.head() == self.t {
                if a.free() {
                    self.sink.set(leaf, f64::INFINITY);
                }
                leaf += 1;
            } else if a.flow() && self.nodes[a.head() as usize].tight() {
                self.push((slot as u32) << 1 | 1);
            }
        }
    }

    /// A candidate along residual arc `r` from a tight node to a loose node other than the sink. Its key is the
    /// head's reduced distance plus the shared offset, which does not change while both ends keep their state.
    #[inline]
    fn push(&mut self, r: Residual) {
        let (u, v) = (self.from(r) as usize, self.to(r) as usize);
        let key = self.nodes[u].pi + self.cost(r) - self.nodes[v].pi + self.nodes[v].offset0();
        self.heap.push(
            key,
            Entry {
                arc: r,
                head: v as u32,
                tail: u as u32,
                node_epoch: self.nodes[v].epoch,
                tail_epoch: self.nodes[u].epoch,
            },
        );
    }

    #[inline]
    fn entry_valid(&self, e: &Entry) -> bool {
        // The stamps were taken with the head loose and the tail tight, so equal stamps say both still are.
        // The arc is then still residual: an augmentation through it resets both its ends, and its head, not
        // the source (always tight), was tight then, that is, settled since the stamp.
        self.nodes[e.head as usize].epoch == e.node_epoch && {
            let valid = self.nodes[e.tail as usize].epoch == e.tail_epoch;
            debug_assert!(!valid || self.net.slots[(e.arc >> 1) as usize].flow() == (e.arc & 1 == 1));
            valid
        }
    }

    /// Settles loose nodes in order of reduced distance until the sink is settled (or nothing is left).
    fn dijkstra(&mut self, stats: &mut SolveStats) {
        let t = self.t as usize;
        let mut last_key = None;
        loop {
            let best_exit = self.sink.min();
            let sink_key = best_exit.map(|(key, _)| key - self.nodes[t].pi + self.nodes[t].offset0());
            // The sink goes first unless a loose node is strictly closer (the heap's minimum may be stale; a
            // stale one is popped and dropped, which only raises the minimum).
            let take_sink = match (self.heap.min_key(), sink_key) {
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
                (Some(k), Some(sink)) => order_bits(sink) <= k,
            };
            let (r, key, u, v) = if take_sink {
                let (_, slot) = best_exit.expect("looked at");
                let tail = self.net.slots[slot as usize].tail();
                (slot << 1, sink_key.expect("looked at"), tail, self.t)
            } else {
                let (key, e) = self.heap.pop().expect("the heap has a minimum");
                if !self.entry_valid(&e) {
                    continue;
                }
                (e.arc, key, e.tail, e.head)
            };
            last_key = Some(key);
            self.nodes[v as usize].pi = self.nodes[u as usize].pi + self.cost(r);
            self.nodes[v as usize].epoch += 1;
            self.nodes[v as usize].set_tree_arc(r, u);
            attach(&mut self.nodes, v, u, self.s);
            stats.settled_nodes += 1;
            if v == self.t {
                // Loose nodes left unsettled add the sink's reduced distance to their potentials.
                self.offset = key;
                return;
            }
            let mut leaf = self.nodes[v as usize].sink_leaf;
            for slot in self.net.out(v) {
                let a = self.net.slots[slot];
                let w = a.head();
                if w == self.t {
                    if a.free() {
                        let key = self.nodes[v as usize].pi + a.cost;
                        self.sink.set(leaf, key);
                    }
                    leaf += 1;
                    continue;
                }
                if a.free() && !self.nodes[w as usize].tight() {
                    self.push((slot as u32) << 1);
                }
            }
            for k in self.net.in_start[v as usize]..self.net.in_start[v as usize + 1] {
                let slot = self.net.in_slot[k as usize];
                if self.net.slots[slot as usize].flow()
                    && !self.nodes[self.net.slots[slot as usize].tail() as usize].tight()
                {
                    self.push(slot << 1 | 1);
                }
            }
        }
    }

    /// The flow as paths, each out-arc of the source with flow starting one, out-arcs taken in index order.
    /// `flow_out` holds each node's first out-arc with flow (slot, head), and becomes the arc the next path
    /// through the node takes, marked `USED` once taken: a later path through the node (which carries more
    /// than one unit) looks further along its row.
    fn paths(&self, mut flow_out: Vec<(u32, u32)>) -> Vec<Vec<u32>> {
        const USED: u32 = 1 << 31;
        let slots = &self.net.slots;
        let mut paths = Vec::new();
        for first in self.net.out(self.s) {
            if !slots[first].flow() {
                continue;
            }
            let mut path = vec![self.s];
            let mut v = slots[first].head();
            path.push(v);
            while v != self.t {
                let (slot, head) = flow_out[v as usize];
                let next = if slot & USED == 0 {
                    (slot | USED, head)
                } else {
                    let mut slot = (slot & !USED) as usize + 1;
                    while !slots[slot].flow() {
                        slot += 1;
                    }
                    debug_assert_eq!(
                        slots[slot].tail(),
                        v,
                        "flow is conserved at every node but the source and the sink"
                    );
                    (slot as u32 | USED, slots[slot].head())
                };
                flow_out[v as usize] = next;
                v = next.1;
                path.push(v);
            }
            paths.push(path);
        }
        paths
    }
}

/// A candidate for a loose node: reach the head of residual arc `arc` from its tail.
#[derive(Clone, Copy, Debug)]
struct Entry {
    arc: Residual,
    /// The arc's ends, kept so that the checks of both and the settling look up the two nodes and the arc
    /// at once rather than one after the other.
    head: u32,
    tail: u32,
    node_epoch: u32,
    tail_epoch: u32,
}

/// `x` as an unsigned integer with the same order (negative numbers below positive ones).
#[inline]
fn order_bits(x: f64) -> u64 {
    let bits = x.to_bits();
    if bits >> 63 == 1 {
        !bits
    } else {
        bits | 1 << 63
    }
}

/// The inverse of [`order_bits`].
#[inline]
fn from_order_bits(bits: u64) -> f64 {
    f64::from_bits(if bits >> 63 == 1 { bits & !(1 << 63) } else { !bits })
}

/// A monotone priority queue (radix heap) over the keys' order bits: every key pushed is at least the last
/// key popped, which Dijkstra guarantees — within a run a node's key is at least its tail's, and a run's
/// seeds are at least the offset, the sink's key of the run before, which is at least every key popped
/// then (the sink is taken before any strictly farther node). Rounding may put a key a few ulps below;
/// such a key is raised to the last key popped. Bucket 0 holds keys equal to the last one popped, bucket
/// b > 0 keys whose highest bit differing from it is bit b − 1; a pop empties the lowest bucket into lower
/// ones around its minimum, so each entry moves at most 64 times and usually once or twice. Push and a
/// look at the minimum take O(1).
struct RadixHeap {
    last: u64,
    buckets: Vec<Vec<(u64, Entry)>>,
    /// The smallest key in each bucket (u64::MAX when empty).
    mins: [u64; 65],
    /// Bit b set when bucket b is not empty.
    occupied: u128,
    spare: Vec<(u64, Entry)>,
}

impl RadixHeap {
    fn new() -> Self {
        RadixHeap {
            last: 0,
            buckets: (0..65).map(|_| Vec::new()).collect(),
            mins: [u64::MAX; 65],
            occupied: 0,
            spare: Vec::new(),
        }
    }

    #[inline]
    fn bucket(&self, key: u64) -> usize {
        (64 - (key ^ self.last).leading_zeros()) as usize
    }

    #[inline]
    fn push(&mut self, key: f64, entry: Entry) {
        let key = order_bits(key).max(self.last);
        let b = self.bucket(key);
        self.buckets[b].push((key, entry));
        self.mins[b] = self.mins[b].min(key);
        self.occupied |= 1 << b;
    }

    /// The smallest key's order bits.
    #[inline]
    fn min_key(&self) -> Option<u64> {
        (self.occupied != 0).then(|| self.mins[self.occupied.trailing_zeros() as usize])
    }

    /// Removes an entry of the smallest key.
    fn pop(&mut self) -> Option<(f64, Entry)> {
        if self.occupied == 0 {
            return None;
        }
        let b = self.occupied.trailing_zeros() as usize;
        if b != 0 {
            self.last = self.mins[b];
            std::mem::swap(&mut self.spare, &mut self.buckets[b]);
            self.mins[b] = u64::MAX;
            self.occupied &= !(1 << b);
            // Every entry goes to a bucket below b (all empty), so b < 65 bits say which are occupied now.
            let mut occupied = 0u64;
            for &(key, entry) in &self.spare {
                let to = (64 - (key ^ self.last).leading_zeros()) as usize;
                self.buckets[to].push((key, entry));
                self.mins[to] = self.mins[to].min(key);
                occupied |= 1 << to;
            }
            self.occupied |= occupied as u128;
            self.spare.clear();
        }
        let (key, entry) = self.buckets[0].pop().expect("bucket 0 holds the minimum");
        if self.buckets[0].is_empty() {
            self.occupied &= !1;
            self.mins[0] = u64::MAX;
        }
        Some((from_order_bits(key), entry))
    }
}

/// The sink's candidates, one per in-arc of the sink (muSSP's sink heap, as a tournament tree): a leaf holds
/// potential of the tail + the arc's cost while the tail is tight and the arc free, +∞ otherwise. A node's
/// settling or reset updates its leaves, walking up only while the minimum changes; the minimum is at the
/// root. No stale entries, and tracklet ends near in time share the upper levels. Ties go to the leftmost
/// leaf, that of the lower slot (leaves are in the order of the sink's in-arcs). Four children to a node,
/// the four in one cache line: a walk up reads one line per level, over half the levels of a binary tree.
#[derive(Default)]
struct SinkTree {
    /// Node j (the root 0; the children of j are 4j + 1 ..= 4j + 4; the leaves from `first_leaf`) at flat
    /// place j + 3, so that the children of j fill group j + 1. Each holds (key, slot of the leaf).
    groups: Vec<Group>,
    first_leaf: usize,
}

/// Four tree nodes in one cache line.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Group([(f64, u32); 4]);

impl SinkTree {
    /// The tree over leaves (key, slot into the sink), in the order of the sink's in-arcs.
    fn new(leaves: &[(f64, u32)]) -> Self {
        let mut width = 1;
        while width < leaves.len() {
            width *= 4;
        }
        let first_leaf = (width - 1) / 3;
        let mut tree = SinkTree {
            groups: vec![Group([(f64::INFINITY, NONE); 4]); (first_leaf + width + 3).div_ceil(4)],
            first_leaf,
        };
        for (i, &leaf) in leaves.iter().enumerate() {
            *tree.node_mut(first_leaf + i) = leaf;
        }
        for j in (0..first_leaf).rev() {
            *tree.node_mut(j) = Self::best_child(&tree.groups[j + 1]);
        }
        tree
    }

    #[inline]
    fn node_mut(&mut self, j: usize) -> &mut (f64, u32) {
        // Node j sits at flat place j + 3 (see `groups`).
        let flat = j + 3;
        &mut self.groups[flat / 4].0[flat % 4]
    }

    /// The smallest key of four children, the leftmost among equal ones.
    #[inline]
    fn best_child(group: &Group) -> (f64, u32) {
        let [a, b, c, d] = group.0;
        let better = |x: (f64, u32), y: (f64, u32)| if y.0 < x.0 { y } else { x };
        better(better(better(a, b), c), d)
    }

    /// Sets the key of `leaf` (its slot stays).
    #[inline]
    fn set(&mut self, leaf: u32, key: f64) {
        let mut j = self.first_leaf + leaf as usize;
        self.node_mut(j).0 = key;
        while j > 0 {
            j = (j - 1) / 4;
            let best = Self::best_child(&self.groups[j + 1]);
            let node = self.node_mut(j);
            if best.0.to_bits() == node.0.to_bits() && best.1 == node.1 {
                break;
            }
            *node = best;
        }
    }

    /// The smallest finite key and its slot.
    #[inline]
    fn min(&self) -> Option<(f64, u32)> {
        let (key, slot) = self.groups.first()?.0[3];
        key.is_finite().then_some((key, slot))
    }
}

impl Solver {
    /// Lists `root`, a child of the source, and every node below it into `out`.
    fn subtree(&mut self, root: u32, out: &mut Vec<u32>) {
        out.clear();
        out.push(root);
        let mut k = 0;
        while k < out.len() {
            let mut c = self.nodes[out[k] as usize].first_child;
            while c != NONE {
                out.push(c);
                c = self.nodes[c as usize].next;
            }
            k += 1;
        }
    }
}

/// Hangs `child` under `parent` in the shortest-path tree (in front of its siblings), unless `parent` is the
/// source `s`, which keeps no list.
#[inline]
fn attach(nodes: &mut [Node], child: u32, parent: u32, s: u32) {
    if parent == s {
        return;
    }
    nodes[child as usize].next = nodes[parent as usize].first_child;
    nodes[parent as usize].first_child = child;
}
