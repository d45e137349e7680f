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
        Self { parent: (0..n as u32).collect(), size: vec![1; n] }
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

/// Compressed adjacency lists: the sorted neighbours of every vertex in one buffer.
pub(crate) struct Csr {
    starts: Vec<u32>,
    targets: Vec<u32>,
}

impl Csr {
    /// Undirected adjacency of vertices `0..n` from an edge list.
    pub(crate) fn from_edges(n: usize, edges: &[(u32, u32)]) -> Self {
        let mut starts = vec![0u32; n + 1];
        for &(a, b) in edges {
            starts[a as usize + 1] += 1;
            starts[b as usize + 1] += 1;
        }
        for i in 0..n {
            starts[i + 1] += starts[i];
        }
        let mut fill = starts.clone();
        let mut targets = vec![0u32; edges.len() * 2];
        for &(a, b) in edges {
            targets[fill[a as usize] as usize] = b;
            fill[a as usize] += 1;
            targets[fill[b as usize] as usize] = a;
            fill[b as usize] += 1;
        }
        for i in 0..n {
            targets[starts[i] as usize..starts[i + 1] as usize].sort_unstable();
        }
        Self { starts, targets }
    }

    pub(crate) fn neighbours(&self, v: u32) -> &[u32] {
        &self.targets[self.starts[v as usize] as usize..self.starts[v as usize + 1] as usize]
    }

    pub(crate) fn adjacent(&self, a: u32, b: u32) -> bool {
        self.neighbours(a).binary_search(&b).is_ok()
    }
}

/// Groups vertices `0..n` joined by `edges` into components: `members[starts[g]..starts[g + 1]]` is group g in
/// increasing vertex order, groups ordered by their smallest vertex. Deterministic for a given input.
pub(crate) struct Groups {
    pub members: Vec<u32>,
    pub starts: Vec<u32>,
}

impl Groups {
    pub(crate) fn new(n: usize, edges: &[(u32, u32)]) -> Self {
        let mut uf = UnionFind::new(n);
        for &(a, b) in edges {
            uf.union(a, b);
        }
        // Number the groups by first appearance, count them, then place each vertex.
        let mut slot = vec![u32::MAX; n];
        let mut group_of = vec![0u32; n];
        let mut sizes: Vec<u32> = Vec::new();
        for (v, group) in group_of.iter_mut().enumerate() {
            let root = uf.find(v as u32) as usize;
            if slot[root] == u32::MAX {
                slot[root] = sizes.len() as u32;
                sizes.push(0);
            }
            *group = slot[root];
            sizes[slot[root] as usize] += 1;
        }
        let mut starts = Vec::with_capacity(sizes.len() + 1);
        starts.push(0u32);
        for s in &sizes {
            starts.push(starts.last().unwrap() + s);
        }
        let mut fill = starts.clone();
        let mut members = vec![0u32; n];
        for (v, &g) in group_of.iter().enumerate() {
            members[fill[g as usize] as usize] = v as u32;
            fill[g as usize] += 1;
        }
        Self { members, starts }
    }

    pub(crate) fn len(&self) -> usize {
        self.starts.len() - 1
    }

    pub(crate) fn get(&self, g: usize) -> &[u32] {
        &self.members[self.starts[g] as usize..self.starts[g + 1] as usize]
    }
}

/// The value of one group.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GroupValue {
    pub value: f64,
    /// False when the group was too tangled for the exact search and a greedy answer was kept.
    pub exact: bool,
}

/// Search budget of the exact independent-set search, in branch nodes, per group.
const NODE_BUDGET: u32 = 20_000;

/// Values a group. `weights[i]` is member i's confidence; `adjacent(i, j)` whether members i and j are matched;
/// `chosen(i)` is called for every member counted as a unique object.
pub(crate) fn value_group(
    weights: &[f64],
    adjacent: impl Fn(usize, usize) -> bool,
    mut chosen: impl FnMut(usize),
) -> GroupValue {
    let k = weights.len();
    let edges = (0..k).map(|i| (i + 1..k).filter(|&j| adjacent(i, j)).count()).sum::<usize>();
    if edges == k * (k - 1) / 2 {
        // A clique (or a single detection): one object, worth its best confidence (first of equal maxima).
        let best = (0..k).fold(0, |best, i| if weights[i] > weights[best] { i } else { best });
        chosen(best);
        return GroupValue { value: weights[best], exact: true };
    }
    if k > 64 {
        let set = greedy(weights, &adjacent);
        set.iter().for_each(|&i| chosen(i as usize));
        return GroupValue { value: set.iter().map(|&i| weights[i as usize]).sum(), exact: false };
    }
    let adj: Vec<u64> =
        (0..k).map(|i| (0..k).filter(|&j| j != i && adjacent(i, j)).fold(0u64, |m, j| m | (1 << j))).collect();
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
    (0..k).filter(|&i| search.best_set & (1 << i) != 0).for_each(chosen);
    GroupValue { value: search.best_value, exact: search.nodes <= NODE_BUDGET }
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
        let pivot = bits(open).max_by_key(|&i| ((self.adj[i] & open).count_ones(), std::cmp::Reverse(i)));
        match pivot {
            Some(v) if self.adj[v] & open != 0 => {
                let bit = 1u64 << v;
                self.branch(open & !bit & !self.adj[v], value + self.weights[v], set | bit);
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
        move |a, b| edges.iter().any(|&(x, y)| (x, y) == (a, b) || (y, x) == (a, b))
    }

    fn value(weights: &[f64], edges: &[(usize, usize)]) -> (GroupValue, Vec<usize>) {
        let mut chosen = Vec::new();
        let g = value_group(weights, from_edges(edges), |i| chosen.push(i));
        (g, chosen)
    }

    #[test]
    fn clique_is_worth_its_best_member() {
        let (g, chosen) = value(&[0.3, 0.9, 0.5], &[(0, 1), (1, 2), (0, 2)]);
        assert_eq!((g, chosen), (GroupValue { value: 0.9, exact: true }, vec![1]));
        assert_eq!(value(&[0.4], &[]), (GroupValue { value: 0.4, exact: true }, vec![0]));
    }

    #[test]
    fn chain_takes_the_better_reading() {
        // a — c — b: either {a, b} (two objects) or {c}.
        let (g, chosen) = value(&[0.6, 0.5, 0.9], &[(0, 2), (2, 1)]);
        assert!((g.value - 1.1).abs() < 1e-12);
        assert_eq!(chosen, vec![0, 1]);
        let (g, chosen) = value(&[0.2, 0.3, 0.9], &[(0, 2), (2, 1)]);
        assert_eq!((g.value, chosen), (0.9, vec![2]));
    }

    #[test]
    fn exact_search_beats_greedy_where_greedy_is_wrong() {
        // Star with a heavy centre: greedy takes the centre (1.0), optimum is the three leaves (3 × 0.4).
        let (g, chosen) = value(&[1.0, 0.4, 0.4, 0.4], &[(0, 1), (0, 2), (0, 3)]);
        assert!((g.value - 1.2).abs() < 1e-12 && g.exact, "{g:?}");
        assert_eq!(chosen, vec![1, 2, 3]);
    }

    #[test]
    fn groups_are_canonical() {
        let g = Groups::new(6, &[(4, 1), (2, 5), (1, 3)]);
        let all: Vec<&[u32]> = (0..g.len()).map(|i| g.get(i)).collect();
        assert_eq!(all, vec![&[0][..], &[1, 3, 4], &[2, 5]]);
        let csr = Csr::from_edges(6, &[(4, 1), (2, 5), (1, 3)]);
        assert_eq!(csr.neighbours(1), &[3, 4]);
        assert!(csr.adjacent(5, 2) && !csr.adjacent(0, 1));
    }
}
