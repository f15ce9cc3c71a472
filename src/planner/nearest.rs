//! Exact nearest node under the reachability metric, accelerated by a KD-tree over the nodes'
//! predictions `c_u`: with `lambda` the largest `lambda_max(Sigma_u)` of all nodes, every node
//! at Euclidean distance `r` has metric distance at least `r^2 / lambda`, so the search visits
//! nodes in Euclidean order and stops once that bound exceeds the best metric distance found.
//! The answer equals the brute-force argmin (ties broken by the lower index). Nodes whose
//! predictions coincide exactly (regrasps that leave the object alone) share one KD-tree point:
//! kiddo's fixed leaf buckets cannot hold more than their size of identical points.

use super::node::Reachability;
use kiddo::{KdTree, SquaredEuclidean};

enum Index {
    K1(KdTree<f64, 1>),
    K2(KdTree<f64, 2>),
    K3(KdTree<f64, 3>),
    K4(KdTree<f64, 4>),
    K5(KdTree<f64, 5>),
    K6(KdTree<f64, 6>),
    K7(KdTree<f64, 7>),
    /// More than 7 object coordinates: brute force.
    None,
}

macro_rules! each {
    ($self:expr, $t:ident => $body:expr, none => $none:expr) => {
        match $self {
            Index::K1($t) => $body,
            Index::K2($t) => $body,
            Index::K3($t) => $body,
            Index::K4($t) => $body,
            Index::K5($t) => $body,
            Index::K6($t) => $body,
            Index::K7($t) => $body,
            Index::None => $none,
        }
    };
}

fn arr<const K: usize>(x: &[f64]) -> [f64; K] {
    std::array::from_fn(|i| x[i])
}

/// The nodes' reachability ellipsoids, indexed for nearest queries.
pub struct NearestIndex {
    index: Index,
    items: Vec<Reachability>,
    /// Node ids per distinct KD-tree point.
    groups: Vec<Vec<usize>>,
    group_of: std::collections::HashMap<Vec<u64>, usize>,
    lambda: f64,
}

impl NearestIndex {
    /// An empty index for `dim` object coordinates.
    pub fn new(dim: usize) -> NearestIndex {
        let index = match dim {
            1 => Index::K1(KdTree::new()),
            2 => Index::K2(KdTree::new()),
            3 => Index::K3(KdTree::new()),
            4 => Index::K4(KdTree::new()),
            5 => Index::K5(KdTree::new()),
            6 => Index::K6(KdTree::new()),
            7 => Index::K7(KdTree::new()),
            _ => Index::None,
        };
        NearestIndex {
            index,
            items: Vec::new(),
            groups: Vec::new(),
            group_of: Default::default(),
            lambda: 0.0,
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether the index is empty.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// Adds the next node (its index is `len()` before the call).
    pub fn push(&mut self, r: Reachability) {
        let id = self.items.len();
        let key: Vec<u64> = r.c_u.iter().map(|v| v.to_bits()).collect();
        match self.group_of.get(&key) {
            Some(&g) => self.groups[g].push(id),
            None => {
                let g = self.groups.len();
                self.groups.push(vec![id]);
                self.group_of.insert(key, g);
                let c = r.c_u.clone();
                each!(&mut self.index, t => t.add(&arr(&c), g as u64), none => ());
            }
        }
        self.lambda = self.lambda.max(r.lambda_max);
        self.items.push(r);
    }

    /// The node minimizing the metric distance to `x`, and that distance, by brute force.
    pub fn nearest_brute_force(&self, x: &[f64]) -> Option<(usize, f64)> {
        self.nearest_brute_force_where(x, |_| true)
    }

    /// [`Self::nearest_brute_force`] among the nodes `keep` accepts.
    pub fn nearest_brute_force_where(&self, x: &[f64], keep: impl Fn(usize) -> bool) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for (i, r) in self.items.iter().enumerate() {
            if !keep(i) {
                continue;
            }
            let d = r.distance(x);
            if best.is_none_or(|(_, b)| d < b) {
                best = Some((i, d));
            }
        }
        best
    }

    /// The node minimizing the metric distance to `x` (exactly the brute-force answer).
    pub fn nearest(&self, x: &[f64]) -> Option<(usize, f64)> {
        self.nearest_where(x, |_| true)
    }

    /// The node minimizing the metric distance to `x` among those `keep` accepts (exactly the
    /// brute-force answer over them).
    pub fn nearest_where(&self, x: &[f64], keep: impl Fn(usize) -> bool) -> Option<(usize, f64)> {
        let n = self.items.len();
        if n == 0 {
            return None;
        }
        if n <= 64 || matches!(self.index, Index::None) {
            return self.nearest_brute_force_where(x, keep);
        }
        let groups = self.groups.len();
        let mut k = 32usize;
        let mut best: Option<(usize, f64)> = None;
        loop {
            let k_now = k.min(groups);
            let found: Vec<(u64, f64)> = each!(&self.index,
                t => t.nearest_n::<SquaredEuclidean>(&arr(x), k_now).into_iter().map(|nn| (nn.item, nn.distance)).collect(),
                none => Vec::new());
            // Every round re-scores all it found (ties may come back in another order); the rounds
            // grow geometrically, so this costs at most a third more.
            let r2 = found.iter().map(|f| f.1).fold(0.0, f64::max);
            for &(g, _) in &found {
                for &i in &self.groups[g as usize] {
                    if !keep(i) {
                        continue;
                    }
                    let d = self.items[i].distance(x);
                    if best.is_none_or(|(bi, bd)| d < bd || (d == bd && i < bi)) {
                        best = Some((i, d));
                    }
                }
            }
            if k_now >= groups {
                return best;
            }
            // Unvisited nodes are at least as far (Euclidean) as the farthest one found; the
            // bound is strict so that ties at the boundary are visited too.
            if let Some((_, bd)) = best
                && r2 / self.lambda > bd
            {
                return best;
            }
            k *= 4;
        }
    }

    /// The ellipsoid of node `i`.
    pub fn get(&self, i: usize) -> &Reachability {
        &self.items[i]
    }
}
