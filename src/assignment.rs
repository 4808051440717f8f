//! Linear sum assignment on `f64` costs: the shortest augmenting path method (Crouse 2016), with the
//! column order and tie rules of scipy's `linear_sum_assignment`, so that ties break as py-motmetrics'
//! default solver breaks them.
//!
//! Why not an integer solver: per-frame costs are `1 − IoU` in [0, 1], and scaling them to integers can
//! merge two distinct costs into one, which changes which optimum is picked when two matchings are close.
//! Working on the same `f64` values in the same order of operations as scipy picks the same matching,
//! ties included.

/// A minimum-cost assignment of `min(rows, cols)` pairs of a dense `rows × cols` cost matrix (row-major,
/// every entry finite), as `(row, col)` pairs sorted by row.
///
/// Rows are augmented one at a time along a shortest path in the reduced costs; among columns of equal
/// path cost an unassigned one is preferred, and columns are scanned from the last to the first, as scipy
/// does (a constant matrix gives the identity). A tall matrix is solved transposed.
pub fn min_cost_assignment(cost: &[f64], rows: usize, cols: usize) -> Vec<(usize, usize)> {
    assert_eq!(cost.len(), rows * cols, "a {rows} x {cols} cost matrix");
    debug_assert!(cost.iter().all(|c| c.is_finite()), "costs are finite");
    if rows == 0 || cols == 0 {
        return Vec::new();
    }
    if cols < rows {
        let mut transposed = vec![0.0; rows * cols];
        for i in 0..rows {
            for j in 0..cols {
                transposed[j * rows + i] = cost[i * cols + j];
            }
        }
        // Column j of the original is row j here; report pairs by original row.
        let col4row = solve_wide(&transposed, cols, rows);
        let mut pairs: Vec<(usize, usize)> = col4row.iter().enumerate().map(|(j, &i)| (i, j)).collect();
        pairs.sort_unstable();
        return pairs;
    }
    solve_wide(cost, rows, cols).into_iter().enumerate().collect()
}

const NONE: usize = usize::MAX;

/// The column of each row, for `rows ≤ cols`.
fn solve_wide(cost: &[f64], rows: usize, cols: usize) -> Vec<usize> {
    let mut s = Solver {
        cost,
        cols,
        u: vec![0.0; rows],
        v: vec![0.0; cols],
        path_cost: vec![f64::INFINITY; cols],
        path: vec![NONE; cols],
        col4row: vec![NONE; rows],
        row4col: vec![NONE; cols],
        seen_row: vec![false; rows],
        seen_col: vec![false; cols],
        remaining: Vec::with_capacity(cols),
    };
    for row in 0..rows {
        let (sink, min_val) = s.shortest_augmenting_path(row);
        // Dual update: rows and columns on the search tree move by how far inside the tree they lie.
        s.u[row] += min_val;
        for i in 0..rows {
            if s.seen_row[i] && i != row {
                s.u[i] += min_val - s.path_cost[s.col4row[i]];
            }
        }
        for j in 0..cols {
            if s.seen_col[j] {
                s.v[j] -= min_val - s.path_cost[j];
            }
        }
        // Flip the alternating path ending at the sink.
        let mut j = sink;
        loop {
            let i = s.path[j];
            s.row4col[j] = i;
            std::mem::swap(&mut s.col4row[i], &mut j);
            if i == row {
                break;
            }
        }
    }
    s.col4row
}

struct Solver<'a> {
    cost: &'a [f64],
    cols: usize,
    u: Vec<f64>,
    v: Vec<f64>,
    path_cost: Vec<f64>,
    path: Vec<usize>,
    col4row: Vec<usize>,
    row4col: Vec<usize>,
    seen_row: Vec<bool>,
    seen_col: Vec<bool>,
    remaining: Vec<usize>,
}

impl Solver<'_> {
    /// Dijkstra from `start` over reduced costs until an unassigned column is reached: the sink and the
    /// length of the path to it.
    fn shortest_augmenting_path(&mut self, start: usize) -> (usize, f64) {
        let nc = self.cols;
        self.remaining.clear();
        self.remaining.extend((0..nc).rev());
        self.seen_row.fill(false);
        self.seen_col.fill(false);
        self.path_cost.fill(f64::INFINITY);
        let mut min_val = 0.0;
        let mut i = start;
        loop {
            self.seen_row[i] = true;
            let mut index = NONE;
            let mut lowest = f64::INFINITY;
            for (it, &j) in self.remaining.iter().enumerate() {
                let r = min_val + self.cost[i * nc + j] - self.u[i] - self.v[j];
                if r < self.path_cost[j] {
                    self.path[j] = i;
                    self.path_cost[j] = r;
                }
                if self.path_cost[j] < lowest || (self.path_cost[j] == lowest && self.row4col[j] == NONE) {
                    lowest = self.path_cost[j];
                    index = it;
                }
            }
            min_val = lowest;
            assert!(
                index != NONE && lowest.is_finite(),
                "finite costs always admit an assignment"
            );
            let j = self.remaining.swap_remove(index);
            self.seen_col[j] = true;
            if self.row4col[j] == NONE {
                return (j, min_val);
            }
            i = self.row4col[j];
        }
    }
}

/// py-motmetrics' assignment with forbidden pairs (`None`): as many allowed pairs as possible, and among
/// those the cheapest. Forbidden entries become one large cost `2·r·c + 1` (r = min(rows, cols), c = the
/// largest |allowed cost| + 1), so that one more forbidden pair always costs more than any allowed ones;
/// forbidden pairs are then dropped from the answer. Pairs are `(row, col)`, sorted by row.
pub fn assignment_with_forbidden_pairs(cost: &[Option<f64>], rows: usize, cols: usize) -> Vec<(usize, usize)> {
    assert_eq!(cost.len(), rows * cols, "a {rows} x {cols} cost matrix");
    let Some(largest) = cost.iter().flatten().map(|c| c.abs()).reduce(f64::max) else {
        return Vec::new();
    };
    let forbidden = (2 * rows.min(cols)) as f64 * (largest + 1.0) + 1.0;
    let dense: Vec<f64> = cost.iter().map(|c| c.unwrap_or(forbidden)).collect();
    let mut pairs = min_cost_assignment(&dense, rows, cols);
    pairs.retain(|&(i, j)| cost[i * cols + j].is_some());
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;

    fn total(cost: &[f64], cols: usize, pairs: &[(usize, usize)]) -> f64 {
        pairs.iter().map(|&(i, j)| cost[i * cols + j]).sum()
    }

    /// Every assignment of `min(rows, cols)` pairs, by brute force.
    fn brute_force(cost: &[f64], rows: usize, cols: usize) -> f64 {
        fn go(cost: &[f64], rows: usize, cols: usize, i: usize, used: &mut Vec<bool>, need: usize) -> f64 {
            if need == 0 {
                return 0.0;
            }
            if rows - i < need {
                return f64::INFINITY;
            }
            let mut best = go(cost, rows, cols, i + 1, used, need);
            for j in 0..cols {
                if !used[j] {
                    used[j] = true;
                    best = best.min(cost[i * cols + j] + go(cost, rows, cols, i + 1, used, need - 1));
                    used[j] = false;
                }
            }
            best
        }
        go(cost, rows, cols, 0, &mut vec![false; cols], rows.min(cols))
    }

    #[test]
    fn optimal_on_small_matrices_of_every_shape() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % 1000) as f64 / 100.0
        };
        for rows in 1..=5 {
            for cols in 1..=5 {
                for _ in 0..20 {
                    let cost: Vec<f64> = (0..rows * cols).map(|_| next()).collect();
                    let pairs = min_cost_assignment(&cost, rows, cols);
                    assert_eq!(pairs.len(), rows.min(cols));
                    assert!(pairs.windows(2).all(|w| w[0].0 < w[1].0));
                    let got = total(&cost, cols, &pairs);
                    let want = brute_force(&cost, rows, cols);
                    assert!((got - want).abs() < 1e-9, "{rows}x{cols}: {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn ties_break_as_scipy_does() {
        // scipy.optimize.linear_sum_assignment(np.zeros((3, 3))) is the identity; np.ones((2, 3)) gives
        // rows [0, 1] to columns [0, 1]; np.ones((3, 2)) gives rows [0, 1] to columns [0, 1].
        assert_eq!(min_cost_assignment(&[0.0; 9], 3, 3), [(0, 0), (1, 1), (2, 2)]);
        assert_eq!(min_cost_assignment(&[1.0; 6], 2, 3), [(0, 0), (1, 1)]);
        assert_eq!(min_cost_assignment(&[1.0; 6], 3, 2), [(0, 0), (1, 1)]);
    }

    #[test]
    fn forbidden_pairs_never_come_back_and_do_not_crowd_out_allowed_ones() {
        // Row 0 could take column 0 cheaply, but then row 1 has nothing: two pairs beat one cheap one.
        let cost = [Some(0.1), Some(0.4), Some(0.2), None];
        assert_eq!(assignment_with_forbidden_pairs(&cost, 2, 2), [(0, 1), (1, 0)]);
        assert_eq!(assignment_with_forbidden_pairs(&[None, None], 1, 2), []);
        assert_eq!(assignment_with_forbidden_pairs(&[None, Some(0.3)], 2, 1), [(1, 0)]);
    }
}
