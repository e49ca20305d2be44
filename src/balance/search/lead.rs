//! The lead of the exact search: the leftmost subtree of the incumbent's count, searched
//! before all counts so that what it finds prunes them.

use super::super::problem::{HoleOption, Problem};
use super::enumerate::{Budget, LEFTMOST_DEPTH, State};
use super::space::{Limits, Node, Space};
use std::time::Instant;

impl Problem<'_> {
    /// The lead: before the counts are searched in order of their root bounds, the
    /// subtree at the end of the leftmost path ([`LEFTMOST_DEPTH`] weights) of the count
    /// that holds the best configuration known (the incumbent's), so that what it finds
    /// prunes the counts searched before that count. Its subtree is searched again with
    /// its count (at a lower threshold: a fraction of the first search).
    ///
    /// It may take `lim.lead_share` of the node limit and of the time left. A lead that
    /// does not complete within that share is undone (the pool, the records and the node
    /// counts as before it), so the search then searches exactly the nodes it would
    /// without it (a search limited by time has lost the lead's time); its nodes are in
    /// no count. Whether a lead completes within its node share does not depend on the
    /// machine, except for a lead within about 64 nodes per thread of its share; the time
    /// share is the safety net of a search limited by time (160 holes in 10 s). A lead that
    /// the search's own limits stop is kept: it returns the open root.
    pub(super) fn lead(
        &self,
        opts: &[Vec<HoleOption>],
        sp: &Space,
        st: &mut State,
        roots: &[Node],
        lim: Limits,
        budget: &mut Budget,
    ) -> Option<Node> {
        use std::sync::atomic::Ordering::Relaxed;
        if !lim.parallel || lim.lead_share <= 0.0 {
            return None;
        }
        let k = st.pool.leaves.first()?.config.changed_holes.len();
        let root = roots.iter().find(|r| r.k == k && r.bound < st.pool.threshold())?;
        let tails = sp.tails_for(k)?;
        let share = lim.lead_share.min(1.0);
        let now = Instant::now();
        let saved = (st.clone(), budget.clone(), budget.shared.load(Relaxed));
        // NOTE: the node share rounded up, at least one node.
        let share_nodes = ((lim.max_nodes as f64 * share).ceil() as usize).max(1);
        let cap = saved.2.saturating_add(share_nodes).min(lim.max_nodes);
        budget.max_nodes = cap;
        budget.deadline = now + lim.deadline.saturating_duration_since(now).mul_f64(share);
        budget.next_look = budget.nodes + 1;
        budget.lead_levels = LEFTMOST_DEPTH;
        let open = self.search_count(opts, sp, st, tails, root, budget);
        (budget.max_nodes, budget.deadline, budget.lead_levels) = (lim.max_nodes, lim.deadline, 0);
        let open = open?;
        // The search's own node limit stopped the lead only if it was the lead's cap: the
        // threads may pass a smaller cap by up to 64 nodes each, and past the limit too.
        let by_search = (cap == lim.max_nodes && budget.shared.load(Relaxed) >= cap) || Instant::now() >= lim.deadline;
        if by_search {
            return Some(Node {
                bound: open,
                ..root.clone()
            });
        }
        let (st0, b0, shared) = saved;
        *st = st0;
        *budget = b0;
        budget.shared.store(shared, Relaxed);
        None
    }
}
