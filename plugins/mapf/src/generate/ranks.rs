//! A set of positions 0..n that answers "the k-th member" in O(log n): a Fenwick tree
//! of counts, so that drawing the k-th still-free cell of a long list costs a few
//! lookups, not a pass over the list.

#[derive(Debug, Clone)]
pub struct Ranks {
    /// Fenwick tree: `tree[i]` counts the members in `(i - lowbit(i), i]`, 1-based.
    tree: Vec<u32>,
    len: usize,
}

impl Ranks {
    /// Every position of `0..n` a member.
    pub fn full(n: usize) -> Ranks {
        let mut tree = vec![0u32; n + 1];
        for i in 1..=n {
            tree[i] += 1;
            let parent = i + lowbit(i);
            if parent <= n {
                tree[parent] += tree[i];
            }
        }
        Ranks { tree, len: n }
    }

    /// Members left.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Members below position `p`.
    pub fn rank(&self, p: usize) -> usize {
        let mut i = p;
        let mut count = 0;
        while i > 0 {
            count += self.tree[i] as usize;
            i -= lowbit(i);
        }
        count
    }

    /// Removes member `p`.
    pub fn remove(&mut self, p: usize) {
        let mut i = p + 1;
        while i < self.tree.len() {
            self.tree[i] -= 1;
            i += lowbit(i);
        }
        self.len -= 1;
    }

    /// The member with exactly `k` members below it (`k < len`).
    pub fn nth(&self, mut k: usize) -> usize {
        debug_assert!(k < self.len);
        let n = self.tree.len() - 1;
        let mut pos = 0;
        let mut step = if n == 0 { 0 } else { 1 << n.ilog2() };
        while step > 0 {
            let next = pos + step;
            if next <= n && (self.tree[next] as usize) <= k {
                pos = next;
                k -= self.tree[next] as usize;
            }
            step >>= 1;
        }
        pos
    }
}

fn lowbit(i: usize) -> usize {
    i & i.wrapping_neg()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Against a plain list of the members, after any removals.
        #[test]
        fn answers_as_a_list_does(n in 1usize..200, picks in prop::collection::vec(0usize..1000, 0..200)) {
            let mut ranks = Ranks::full(n);
            let mut list: Vec<usize> = (0..n).collect();
            for pick in picks {
                if list.is_empty() {
                    break;
                }
                let k = pick % list.len();
                prop_assert_eq!(ranks.nth(k), list[k]);
                let p = list.remove(k);
                prop_assert_eq!(ranks.rank(p), k);
                ranks.remove(p);
                prop_assert_eq!(ranks.len(), list.len());
            }
            for (k, &p) in list.iter().enumerate() {
                prop_assert_eq!(ranks.nth(k), p);
                prop_assert_eq!(ranks.rank(p), k);
            }
        }
    }
}
