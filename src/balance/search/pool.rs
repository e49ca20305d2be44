//! The pool of a search: the K best leaves and every leaf within the re-evaluation band
//! δ of the K-th, whose threshold prunes the search.

use super::space::Leaf;

/// The pool of the K best leaves plus every leaf within `band` of the K-th, at most
/// [`MAX_BANDED`] of them beyond the K.
#[derive(Debug, Clone)]
pub(super) struct Pool {
    pub(super) keep: usize,
    pub(super) band: f64,
    pub(super) leaves: Vec<Leaf>,
}

/// Most leaves the pool keeps beyond the K best.
///
/// A tolerance far below the hardware's (`[targets] com_xy_m = 1e-8`) puts thousands of
/// configurations within the band, and evaluating every one exactly and comparing it
/// with the others would take minutes. A full pool prunes at its last leaf, so the band
/// it covers shrinks to [`Pool::covered_band`], which the search then states.
// NOTE: 1000, well above the most leaves a band holds on the shipped data.
pub(super) const MAX_BANDED: usize = 1000;

impl Pool {
    /// Prune threshold: nodes whose bound reaches it cannot enter the pool.
    pub(super) fn threshold(&self) -> f64 {
        if self.leaves.len() < self.keep {
            f64::INFINITY
        } else if self.leaves.len() >= self.keep + MAX_BANDED {
            self.leaves[self.leaves.len() - 1]
                .lin
                .min(self.leaves[self.keep - 1].lin + self.band)
        } else {
            self.leaves[self.keep - 1].lin + self.band
        }
    }

    /// The band above the K-th best within which every configuration is in the pool:
    /// `band`, or less once the pool is full ([`MAX_BANDED`]). Every leaf evicted from a
    /// full pool, and every node pruned, was at or above its last leaf then, and the last
    /// leaf only falls, so nothing below the last leaf is missing.
    pub(super) fn covered_band(leaves: &[Leaf], keep: usize, band: f64) -> f64 {
        match (leaves.get(keep.max(1) - 1), leaves.len() >= keep + MAX_BANDED) {
            (Some(kth), true) => band.min(leaves[leaves.len() - 1].lin - kth.lin),
            _ => band,
        }
    }

    pub(super) fn insert(&mut self, leaf: Leaf) {
        if leaf.lin >= self.threshold() || self.leaves.iter().any(|l| l.config.choice == leaf.config.choice) {
            return;
        }
        let pos = self.leaves.partition_point(|l| l.lin <= leaf.lin);
        self.leaves.insert(pos, leaf);
        let keep = self.keep;
        if self.leaves.len() > keep {
            let t = self.leaves[keep - 1].lin + self.band;
            let mut i = 0;
            self.leaves.retain(|l| {
                i += 1;
                i <= keep || l.lin < t
            });
        }
        self.leaves.truncate(keep + MAX_BANDED);
    }
}
