//! From matched detections to unique objects and their value.
//!
//! Matched detections are joined into groups by union–find. A group that is a clique of matches (every
//! member matched to every other: one object seen by several UAVs) is worth its best confidence, exactly the
//! paper's max_i c_ij. Chains are possible too — a matched to c and c to b, but a and b more than the radius
//! apart — and there "one object" is not the only reading: a and b may be two objects with c a duplicate of
//! one. A group is therefore worth its heaviest set of pairwise unmatched detections (a maximum-weight
//! independent set of its match graph), which is the max for a clique. This keeps J monotone: another UAV's
//! detections can only add vertices and edges to the match graph, and an independent set of the old graph
//! stays independent, so J never drops when a UAV is added — plain "max over a chain" would drop.

/// Disjoint-set forest with path halving and union by size.
pub(crate) struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl UnionFind {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
        }
    }

    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let grand = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = grand;
            x = grand;
        }
        x
    }

    pub(crate) fn union(&mut self, a: u32, b: u32) {
        let (mut ra, mut rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        if self.size[ra as usize] < self.size[rb as usize] {
            std::mem::swap(&mut ra, &mut rb);
        }
        self.parent[rb as usize] = ra;
        self.size[ra as usize] += self.size[rb as usize];
    }
}

/// Groups vertices `0..n` joined by `edges` into components, each listed in increasing vertex order, the
/// components ordered by their smallest vertex. Deterministic for a given input.
pub(crate) fn components(n: usize, edges: &[(u32, u32)]) -> Vec<Vec<u32>> {
    let mut uf = UnionFind::new(n);
    for &(a, b) in edges {
        uf.union(a, b);
    }
    let mut slot = vec![u32::MAX; n];
    let mut groups: Vec<Vec<u32>> = Vec::new();
    for v in 0..n as u32 {
        let root = uf.find(v) as usize;
        if slot[root] == u32::MAX {
            slot[root] = groups.len() as u32;
            groups.push(Vec::new());
        }
        groups[slot[root] as usize].push(v);
    }
    groups
}

/// The value of one group and which of its members carry it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct GroupValue {
    pub value: f64,
    /// Positions (within the group's member list) of the detections counted as unique objects.
    pub chosen: Vec<u32>,
    /// False when the group was too tangled for the exact search and a greedy answer was kept.
    pub exact: bool,
}

/// Search budget of the exact independent-set search, in branch nodes, per group.
const NODE_BUDGET: u32 = 20_000;

/// Values a group. `weights[i]` is member i's confidence; `adjacent(i, j)` whether members i and j are matched.
pub(crate) fn value_group(weights: &[f64], adjacent: impl Fn(usize, usize) -> bool) -> GroupValue {
    let k = weights.len();
    let argmax = |w: &[f64]| {
        (0..w.len()).fold(0, |best, i| if w[i] > w[best] { i } else { best }) // first of equal maxima
    };
    if k == 1 {
        return GroupValue {
            value: weights[0],
            chosen: vec![0],
            exact: true,
        };
    }
    let edges = (0..k)
        .map(|i| (i + 1..k).filter(|&j| adjacent(i, j)).count())
        .sum::<usize>();
    if edges == k * (k - 1) / 2 {
        let best = argmax(weights);
        return GroupValue {
            value: weights[best],
            chosen: vec![best as u32],
            exact: true,
        };
    }
    if k > 64 {
        let chosen = greedy(weights, &adjacent);
        let value = chosen.iter().map(|&i| weights[i as usize]).sum();
        return GroupValue {
            value,
            chosen,
            exact: false,
        };
    }
    let adj: Vec<u64> = (0..k)
        .map(|i| {
            (0..k)
                .filter(|&j| j != i && adjacent(i, j))
                .fold(0u64, |m, j| m | (1 << j))
        })
        .collect();
    let start = greedy(weights, &adjacent);
    let mut search = Search {
        weights,
        adj: &adj,
        best_value: start.iter().map(|&i| weights[i as usize]).sum(),
        best_set: start.iter().fold(0u64, |m, &i| m | (1 << i)),
        nodes: 0,
    };
    let all = if k == 64 { u64::MAX } else { (1u64 << k) - 1 };
    search.branch(all, 0.0, 0);
    let exact = search.nodes <= NODE_BUDGET;
    let chosen = (0..k as u32)
        .filter(|&i| search.best_set & (1 << i) != 0)
        .collect();
    GroupValue {
        value: search.best_value,
        chosen,
        exact,
    }
}

/// Heaviest-first greedy independent set: optimal on cliques, a lower bound elsewhere.
fn greedy(weights: &[f64], adjacent: &impl Fn(usize, usize) -> bool) -> Vec<u32> {
    let mut order: Vec<usize> = (0..weights.len()).collect();
    order.sort_by(|&a, &b| weights[b].total_cmp(&weights[a]).then(a.cmp(&b)));
    let mut chosen: Vec<u32> = Vec::new();
    for i in order {
        if chosen.iter().all(|&c| !adjacent(i, c as usize)) {
            chosen.push(i as u32);
        }
    }
    chosen.sort_unstable();
    chosen
}

struct Search<'a> {
    weights: &'a [f64],
    adj: &'a [u64],
    best_value: f64,
    best_set: u64,
    nodes: u32,
}

impl Search<'_> {
    /// Branch and bound over the candidate set `open` (bit mask), `value` and `set` chosen so far.
    fn branch(&mut self, open: u64, value: f64, set: u64) {
        self.nodes += 1;
        if self.nodes > NODE_BUDGET {
            return;
        }
        let bound = value + bits(open).map(|i| self.weights[i]).sum::<f64>();
        if bound <= self.best_value {
            return;
        }
        // Branch on the open vertex with most open neighbours; if none has any, take them all.
        let pivot =
            bits(open).max_by_key(|&i| ((self.adj[i] & open).count_ones(), std::cmp::Reverse(i)));
        match pivot {
            Some(v) if self.adj[v] & open != 0 => {
                let bit = 1u64 << v;
                self.branch(
                    open & !bit & !self.adj[v],
                    value + self.weights[v],
                    set | bit,
                );
                self.branch(open & !bit, value, set);
            }
            _ => {
                self.best_value = bound;
                self.best_set = set | open;
            }
        }
    }
}

fn bits(mut m: u64) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (m != 0).then(|| {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            i
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_edges(edges: &[(usize, usize)]) -> impl Fn(usize, usize) -> bool + '_ {
        move |a, b| {
            edges
                .iter()
                .any(|&(x, y)| (x, y) == (a, b) || (y, x) == (a, b))
        }
    }

    #[test]
    fn clique_is_worth_its_best_member() {
        let g = value_group(&[0.3, 0.9, 0.5], from_edges(&[(0, 1), (1, 2), (0, 2)]));
        assert_eq!(
            g,
            GroupValue {
                value: 0.9,
                chosen: vec![1],
                exact: true
            }
        );
    }

    #[test]
    fn chain_takes_the_better_reading() {
        // a — c — b: either {a, b} (two objects) or {c}.
        let g = value_group(&[0.6, 0.5, 0.9], from_edges(&[(0, 2), (2, 1)]));
        assert!((g.value - 1.1).abs() < 1e-12);
        assert_eq!(g.chosen, vec![0, 1]);
        let g = value_group(&[0.2, 0.3, 0.9], from_edges(&[(0, 2), (2, 1)]));
        assert_eq!(g.value, 0.9);
        assert_eq!(g.chosen, vec![2]);
    }

    #[test]
    fn exact_search_beats_greedy_where_greedy_is_wrong() {
        // Star with a heavy centre: greedy takes the centre (1.0), optimum is the three leaves (3 × 0.4).
        let g = value_group(&[1.0, 0.4, 0.4, 0.4], from_edges(&[(0, 1), (0, 2), (0, 3)]));
        assert!((g.value - 1.2).abs() < 1e-12, "{g:?}");
        assert!(g.exact);
    }

    #[test]
    fn components_are_canonical() {
        let c = components(6, &[(4, 1), (2, 5), (1, 3)]);
        assert_eq!(c, vec![vec![0], vec![1, 3, 4], vec![2, 5]]);
    }
}
