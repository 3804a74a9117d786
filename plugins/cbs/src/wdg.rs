//! The WDG heuristic (Li, Felner, Boyarski, Sharon, Koenig 2019): for every pair of
//! agents in conflict, the least extra cost their two paths must take to avoid each
//! other (from a two-agent CBS under the node's constraints on them), and the least
//! total that covers every pair's extra cost (an edge-weighted vertex cover). It
//! dominates CG, which gives each cardinal pair 1.

use crate::constraint::Constraint;
use dtzoo_mapf::hash::FastMap;

/// A pair's search gives up past this many nodes; its conflict's class then bounds it.
pub const PAIR_NODES: u64 = 256;

/// The weight of a pair that cannot avoid each other under the node's constraints.
pub const UNSOLVABLE: u64 = 1 << 32;

/// Largest component covered exactly (and largest weight); beyond, a matching's
/// weight, also a lower bound of the cover.
const EXACT_VERTICES: usize = 16;
const EXACT_WEIGHT: u64 = 8;

/// A pair of agents under their constraints: the same pair under the same constraints
/// has the same least cost, in any node (its extra cost over a node's paths, though,
/// is the node's: the paths may be held down by constraints the key leaves out).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Key {
    pair: (u32, u32),
    constraints: [Vec<Constraint>; 2],
}

impl Key {
    pub fn new(pair: (u32, u32), mut a: Vec<Constraint>, mut b: Vec<Constraint>) -> Key {
        a.sort_unstable();
        b.sort_unstable();
        Key {
            pair,
            constraints: [a, b],
        }
    }

    pub fn pair(&self) -> (u32, u32) {
        self.pair
    }

    /// The first agent's constraints, then the second's (sorted).
    pub fn constraints(&self) -> &[Vec<Constraint>; 2] {
        &self.constraints
    }
}

/// What a pair's two-agent search found under its key's constraints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pair {
    /// The least sum of the two agents' costs.
    Cost(u64),
    /// It gave up past its node limit, its least cost at least `bound`.
    GaveUp { bound: u64 },
    /// The two cannot avoid each other.
    Unsolvable,
}

/// The pairs' searches done so far in one search.
#[derive(Debug, Default)]
pub struct Cache(FastMap<Key, Pair>);

impl Cache {
    pub fn get(&self, key: &Key) -> Option<Pair> {
        self.0.get(key).copied()
    }

    pub fn put(&mut self, key: Key, pair: Pair) {
        self.0.insert(key, pair);
    }
}

/// The least sum of whole x_v ≥ 0 with x_a + x_b ≥ w for every edge (a, b, w).
pub fn cover(edges: &[(u32, u32, u64)]) -> u64 {
    let edges: Vec<(u32, u32, u64)> = edges.iter().copied().filter(|e| e.2 > 0).collect();
    if edges.iter().any(|e| e.2 >= UNSOLVABLE) {
        return UNSOLVABLE;
    }
    components(&edges)
        .iter()
        .map(|component| {
            let vertices = distinct(component);
            let heaviest = component.iter().map(|e| e.2).max().unwrap_or(0);
            if vertices.len() <= EXACT_VERTICES && heaviest <= EXACT_WEIGHT {
                exact(component, &vertices)
            } else {
                matching(component)
            }
        })
        .sum()
}

fn distinct(edges: &[(u32, u32, u64)]) -> Vec<u32> {
    let mut v: Vec<u32> = edges.iter().flat_map(|e| [e.0, e.1]).collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// The edges grouped by connected component.
fn components(edges: &[(u32, u32, u64)]) -> Vec<Vec<(u32, u32, u64)>> {
    let vertices = distinct(edges);
    let index = |v: u32| vertices.binary_search(&v).unwrap_or(0);
    let mut root: Vec<usize> = (0..vertices.len()).collect();
    fn find(root: &mut [usize], mut i: usize) -> usize {
        while root[i] != i {
            root[i] = root[root[i]];
            i = root[i];
        }
        i
    }
    for e in edges {
        let (a, b) = (find(&mut root, index(e.0)), find(&mut root, index(e.1)));
        root[a] = b;
    }
    let mut groups: FastMap<usize, Vec<(u32, u32, u64)>> = FastMap::default();
    for e in edges {
        let r = find(&mut root, index(e.0));
        groups.entry(r).or_default().push(*e);
    }
    let mut out: Vec<_> = groups.into_values().collect();
    out.sort_unstable();
    out
}

/// The exact cover of one small component, by depth-first search over the vertices'
/// values, each at least what its edges to values already set still need.
fn exact(edges: &[(u32, u32, u64)], vertices: &[u32]) -> u64 {
    let index = |v: u32| vertices.binary_search(&v).unwrap_or(0);
    // Edges by their later endpoint, with the earlier one: checked when the later is set.
    let mut back: Vec<Vec<(usize, u64)>> = vec![Vec::new(); vertices.len()];
    let mut most = vec![0; vertices.len()];
    for &(a, b, w) in edges {
        let (i, j) = (index(a).min(index(b)), index(a).max(index(b)));
        back[j].push((i, w));
        most[i] = most[i].max(w);
        most[j] = most[j].max(w);
    }
    let mut values = vec![0; vertices.len()];
    let mut best = most.iter().sum();
    search(&back, &most, &mut values, 0, 0, &mut best);
    best
}

fn search(
    back: &[Vec<(usize, u64)>],
    most: &[u64],
    values: &mut [u64],
    at: usize,
    sum: u64,
    best: &mut u64,
) {
    if sum >= *best {
        return;
    }
    if at == values.len() {
        *best = sum;
        return;
    }
    let least = back[at]
        .iter()
        .map(|&(i, w)| w.saturating_sub(values[i]))
        .max()
        .unwrap_or(0);
    for x in least..=most[at].max(least) {
        values[at] = x;
        search(back, most, values, at + 1, sum + x, best);
    }
}

/// The weight of a matching, heaviest edges first: no cover costs less.
fn matching(edges: &[(u32, u32, u64)]) -> u64 {
    let mut sorted = edges.to_vec();
    sorted.sort_by_key(|e| std::cmp::Reverse(e.2));
    let mut used = Vec::new();
    let mut total = 0;
    for (a, b, w) in sorted {
        if !used.contains(&a) && !used.contains(&b) {
            used.extend([a, b]);
            total += w;
        }
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The least cover by trying every assignment of 0..=3 to up to five vertices.
    fn brute(edges: &[(u32, u32, u64)]) -> u64 {
        let n = 5u32;
        let mut best = u64::MAX;
        for code in 0..4u64.pow(n) {
            let x = |v: u32| (code / 4u64.pow(v)) % 4;
            if edges.iter().all(|&(a, b, w)| x(a) + x(b) >= w) {
                best = best.min((0..n).map(x).sum());
            }
        }
        best
    }

    #[test]
    fn covers_are_least() {
        assert_eq!(cover(&[]), 0);
        assert_eq!(cover(&[(0, 1, 2)]), 2);
        // A star: the centre carries it.
        assert_eq!(cover(&[(0, 1, 2), (0, 2, 2), (0, 3, 1)]), 2);
        // A triangle of ones: 2 (as CG), of twos: 3 (1 on each vertex).
        assert_eq!(cover(&[(0, 1, 1), (1, 2, 1), (0, 2, 1)]), 2);
        assert_eq!(cover(&[(0, 1, 2), (1, 2, 2), (0, 2, 2)]), 3);
        // Components add up; zero weights are no edges.
        assert_eq!(cover(&[(0, 1, 1), (2, 3, 3), (4, 5, 0)]), 4);
        assert_eq!(cover(&[(0, 1, UNSOLVABLE), (2, 3, 1)]), UNSOLVABLE);
        // Every graph on five vertices with weights up to 3, against brute force.
        let pairs: Vec<(u32, u32)> = (0..5)
            .flat_map(|a| (a + 1..5).map(move |b| (a, b)))
            .collect();
        let mut seed = 7u64;
        for _ in 0..400 {
            let edges: Vec<(u32, u32, u64)> = pairs
                .iter()
                .filter_map(|&(a, b)| {
                    seed = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    let w = (seed >> 33) % 5;
                    (w <= 3).then_some((a, b, w))
                })
                .collect();
            assert_eq!(cover(&edges), brute(&edges), "{edges:?}");
        }
    }

    #[test]
    fn large_components_fall_back_to_a_lower_bound() {
        // A path of 20 vertices with weight 1: the exact cover is 10, the matching 10.
        let path: Vec<(u32, u32, u64)> = (0..19).map(|i| (i, i + 1, 1)).collect();
        assert_eq!(cover(&path), 10);
        // Weight past the exact bound: a matching's weight, never above the cover.
        let heavy = [(0, 1, 9), (1, 2, 9)];
        assert_eq!(cover(&heavy), 9);
    }
}
