//! Exact nearest node under the reachability metric, accelerated by KD-trees over the nodes'
//! predictions `c_u`. A node at Euclidean distance `r` from `x` has metric distance at least
//! `r^2 / lambda_max(Sigma_u)`, so once some node is at metric distance `d*`, only nodes within
//! `r^2 <= d* lambda_max` can do better. Nodes are kept in classes of similar `lambda_max`
//! (powers of two), each with its own KD-tree, so every class is searched with its own, tight
//! radius; a query takes a few nearest neighbours per class for a first `d*`, then one radius
//! query per class. The answer equals the brute-force argmin (ties broken by the lower index), and
//! the query falls back to brute force when the radii would cover most nodes anyway. Nodes whose
//! predictions coincide exactly (regrasps that leave the object alone) share one KD-tree point:
//! kiddo's fixed leaf buckets cannot hold more than their size of identical points.
//!
//! With quaternion blocks the metric lives in the tangent space, `d = e' Sigma^-1 e` with
//! `e = x (-) c_u`, and the KD-trees hold an embedding `E(c_u)` with `|E(x) - E(c_u)|^2 <= |e|^2`
//! ([`ObjectLayout::embed`]: a quaternion `Q` becomes `2 Q`, canonicalized `w >= 0` for stored
//! points). Since `Q` and `-Q` are the same orientation, a query searches with every sign variant
//! of `x`'s quaternions (two for one free body); for each node one variant satisfies the bound, so
//! `d >= |E_s(x) - E(c_u)|^2 / lambda_max` for some `s` and the search stays exact. For planar
//! objects the embedding is the identity and there is one variant.

use super::node::Reachability;
use crate::model::ObjectLayout;
use kiddo::{KdTree, SquaredEuclidean};
use std::collections::HashMap;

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

/// One class of nodes with similar `lambda_max`.
struct Class {
    index: Index,
    /// Node ids per distinct KD-tree point.
    groups: Vec<Vec<usize>>,
    group_of: HashMap<Vec<u64>, usize>,
    /// Largest `lambda_max` in the class.
    lambda: f64,
    nodes: usize,
}

impl Class {
    fn new(dim: usize) -> Class {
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
        Class { index, groups: Vec::new(), group_of: HashMap::new(), lambda: 0.0, nodes: 0 }
    }

    /// Adds node `id` whose embedded prediction is `point`.
    fn push(&mut self, id: usize, r: &Reachability, point: &[f64]) {
        let key: Vec<u64> = point.iter().map(|v| v.to_bits()).collect();
        match self.group_of.get(&key) {
            Some(&g) => self.groups[g].push(id),
            None => {
                let g = self.groups.len();
                self.groups.push(vec![id]);
                self.group_of.insert(key, g);
                each!(&mut self.index, t => t.add(&arr(point), g as u64), none => ());
            }
        }
        self.lambda = self.lambda.max(r.lambda_max);
        self.nodes += 1;
    }

    /// Groups of the `k` nearest points (Euclidean).
    fn nearest_groups(&self, x: &[f64], k: usize) -> Vec<u64> {
        each!(&self.index,
            t => t.nearest_n::<SquaredEuclidean>(&arr(x), k).into_iter().map(|nn| nn.item).collect(),
            none => Vec::new())
    }

    /// Groups of the points within squared distance `r2`.
    fn groups_within(&self, x: &[f64], r2: f64) -> Vec<u64> {
        each!(&self.index,
            t => t.within_unsorted::<SquaredEuclidean>(&arr(x), r2).into_iter().map(|nn| nn.item).collect(),
            none => Vec::new())
    }
}

/// The nodes' reachability ellipsoids, indexed for nearest queries.
pub struct NearestIndex {
    layout: ObjectLayout,
    dim: usize,
    items: Vec<Reachability>,
    classes: Vec<Class>,
    /// Class of each power-of-two bin of `lambda_max` (key: the binary exponent).
    class_of: HashMap<i32, usize>,
}

impl NearestIndex {
    /// An empty index for objects laid out as `layout` (`ObjectLayout::scalar(3)` for a planar
    /// object).
    pub fn new(layout: ObjectLayout) -> NearestIndex {
        let dim = layout.embedding_dim();
        NearestIndex { layout, dim, items: Vec::new(), classes: Vec::new(), class_of: HashMap::new() }
    }

    /// The object layout the metric uses.
    pub fn layout(&self) -> &ObjectLayout {
        &self.layout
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
        let bin = r.lambda_max.max(1e-300).log2().floor() as i32;
        let c = match self.class_of.get(&bin) {
            Some(&c) => c,
            None => {
                self.classes.push(Class::new(self.dim));
                self.class_of.insert(bin, self.classes.len() - 1);
                self.classes.len() - 1
            }
        };
        let mut point = vec![0.0; self.dim];
        self.layout.embed(&r.c_u, None, &mut point);
        self.classes[c].push(id, &r, &point);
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
            let d = r.distance(&self.layout, x);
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
        if n <= 64 || self.dim > 7 || self.classes.iter().any(|c| !c.lambda.is_finite()) {
            return self.nearest_brute_force_where(x, keep);
        }
        let mut best: Option<(usize, f64)> = None;
        let consider = |best: &mut Option<(usize, f64)>, class: &Class, g: u64| {
            for &i in &class.groups[g as usize] {
                if !keep(i) {
                    continue;
                }
                let d = self.items[i].distance(&self.layout, x);
                if best.is_none_or(|(bi, bd)| d < bd || (d == bd && i < bi)) {
                    *best = Some((i, d));
                }
            }
        };
        // The query's embedded sign variants (one without quaternions).
        let variants: Vec<Vec<f64>> = if self.layout.balls == 0 {
            vec![x[..self.dim].to_vec()]
        } else {
            (0..self.layout.embedding_variants())
                .map(|s| {
                    let mut e = vec![0.0; self.dim];
                    self.layout.embed(x, Some(s), &mut e);
                    e
                })
                .collect()
        };
        // A first d* from a few neighbours of every class.
        for class in &self.classes {
            for e in &variants {
                for g in class.nearest_groups(e, 4) {
                    consider(&mut best, class, g);
                }
            }
        }
        let Some((_, first)) = best else {
            // Nothing accepted among the neighbours: scan all.
            return self.nearest_brute_force_where(x, keep);
        };
        // Radii: only nodes with |E(x) - E(c)|^2 <= d* lambda can beat d*. When they would cover
        // most of the nodes, the plain scan is cheaper. With quaternions a small absolute slack
        // covers the rounding of the embedding near zero angle.
        let covered: usize = self.classes.iter().filter(|c| first * c.lambda > 0.0).map(|c| c.nodes).sum();
        if covered == 0 {
            return best;
        }
        let slack = if self.layout.balls == 0 { 0.0 } else { 1e-20 };
        let mut visited = 0usize;
        for class in &self.classes {
            for e in &variants {
                let d_star = best.map_or(f64::INFINITY, |b| b.1);
                let r2 = d_star * class.lambda * (1.0 + 1e-9) + slack;
                let found = class.groups_within(e, r2);
                visited += found.len();
                if visited > n / 2 {
                    return self.nearest_brute_force_where(x, keep);
                }
                for g in found {
                    consider(&mut best, class, g);
                }
            }
        }
        best
    }

    /// The ellipsoid of node `i`.
    pub fn get(&self, i: usize) -> &Reachability {
        &self.items[i]
    }
}
