//! The search's result in words (`balance`, the report, `demo`): what was proven, for
//! which objective, and which limit stopped a search (src/balance/search/mod.rs,
//! "Invariants").

use crate::balance::design::{Limit, SearchStats};

/// "1 node", "N nodes".
pub(super) fn node_count(n: usize) -> String {
    plural(n, "node")
}

/// "1 hole", "N holes": a count and its noun.
pub fn plural(n: usize, noun: &str) -> String {
    counted(n, noun, &format!("{noun}s"))
}

/// "1 tail query", "N tail queries": a count with the noun's singular or plural.
pub fn counted(n: usize, one: &str, many: &str) -> String {
    if n == 1 {
        format!("1 {one}")
    } else {
        format!("{n} {many}")
    }
}

/// The limit that stopped a search, in words with the key that sets it (the warning's
/// and the report's): its time limit, its node limit, or beside a trim whose smallest
/// change meets every tolerance its share of the node limit ([`search_nodes`]).
pub fn stop_limit(check: &crate::balance::hardware::Check, search: &SearchStats, trimmed: bool) -> String {
    let max_nodes = search_nodes(check.max_nodes, trimmed);
    match search.stopped_by {
        Some(Limit::Time) => format!(
            "time limit ([check] max_search_s = {} s)",
            crate::format::value_text(check.max_search_s)
        ),
        _ if max_nodes < check.max_nodes => format!(
            "node limit beside a trim's proposal ({}, a fifth of [check] max_nodes = {})",
            node_count(max_nodes),
            check.max_nodes
        ),
        _ => format!("node limit ([check] max_nodes = {})", check.max_nodes),
    }
}

/// Under a trim that found a change meeting every tolerance: whose the candidates are
/// (one text for the complete and the stopped search).
macro_rules! trim_clause {
    () => {
        "the candidates are the trim's smallest changes that meet every tolerance, which do not depend on it"
    };
}

/// What a complete search has proven, in words (the terminal summary's and, under a
/// trim, the report's): the K best configurations, or under a trim whose smallest change
/// meets every tolerance the optimum the trim's candidates are compared with; for the
/// exact objective when the a-priori bound of the linearisation error closes the gap
/// ([`SearchStats::exact_proven`]), else for the linearised one with both numbers
/// ([`exact_clause`]). A linearisation error beyond half the band then adds that the
/// exact ranking is not guaranteed ([`SearchStats::within_half_band`]).
pub fn complete_search_proof(search: &SearchStats, trimmed: bool) -> String {
    if !trimmed {
        return format!("the candidates proven best{}", exact_clause(search));
    }
    let caveat = if search.exact_proven || search.within_half_band() {
        String::new()
    } else {
        format!(", but not guaranteed on the exact objective: {}", band_excess(search))
    };
    format!(
        concat!(
            "its lowest-objective configuration is the proven optimum{}{}{}; ",
            trim_clause!()
        ),
        objective_clause(search),
        caveat,
        bound_clause(search)
    )
}

/// " for the exact objective", or " for the linearised objective" with the caveat of
/// [`ranking_caveat`] and the a-priori bound that does not close the gap: what a
/// complete search's K best are proven for (terminal and report).
pub fn exact_clause(search: &SearchStats) -> String {
    format!(
        "{}{}{}",
        objective_clause(search),
        ranking_caveat(search),
        bound_clause(search)
    )
}

/// Which objective a complete search's ranking is proven for.
pub(super) fn objective_clause(search: &SearchStats) -> &'static str {
    if search.exact_proven {
        " for the exact objective"
    } else {
        " for the linearised objective"
    }
}

/// "; the a-priori linearisation bound X does not close the gap Y to the pruning
/// threshold" when the bound of the linearisation
/// error ([`SearchStats::linearisation_bound`]) exceeds what the pruning threshold
/// leaves above the K-th best exact objective ([`SearchStats::exact_margin`]).
pub(super) fn bound_clause(search: &SearchStats) -> String {
    match (search.exact_proven, search.exact_margin) {
        (false, Some(margin)) => format!(
            "; the a-priori linearisation bound {} does not close the gap {} to the pruning threshold",
            crate::format::sig(search.linearisation_bound, 2),
            crate::format::sig(margin, 2)
        ),
        _ => String::new(),
    }
}

/// ", but their exact ranking is not guaranteed: …" when the linearisation error exceeds
/// half the re-evaluation band and the a-priori bound does not prove the ranking, else
/// nothing.
pub(super) fn ranking_caveat(search: &SearchStats) -> String {
    if search.exact_proven || search.within_half_band() {
        return String::new();
    }
    format!(", but their exact ranking is not guaranteed: {}", band_excess(search))
}

/// "linearisation error E exceeds half the re-evaluation band (H of B)": the warning's and
/// the complete search's statement of it.
pub(super) fn band_excess(search: &SearchStats) -> String {
    format!(
        "linearisation error {} exceeds half the re-evaluation band ({} of {})",
        crate::format::sig(search.linearisation_error, 2),
        crate::format::sig(0.5 * search.band, 2),
        crate::format::sig(search.band, 2)
    )
}

/// What a search stopped by a limit has proven, in words: the one statement of the
/// warning, the terminal summary and the report. The subject is the lowest-objective
/// candidate, or under a trim whose smallest change meets every tolerance the search's
/// lowest-objective configuration (the candidates are then the trim's). With nothing
/// left open below it (`SearchStats::best_proven`) it is the optimum of the linearised
/// objective; the exact re-ranking within the band and the ranking below it are not.
pub fn stopped_search_proof(search: &SearchStats, trimmed: bool) -> String {
    let subject = if trimmed {
        "its lowest-objective configuration"
    } else {
        "the lowest-objective candidate"
    };
    let proof = if search.best_proven() {
        format!(
            "nothing it left open can beat {subject} on the linearised objective (proven gap 0); the ranking below it is not proven"
        )
    } else {
        format!(
            "{subject} is proven within {} of the optimum, not proven best",
            crate::format::sig(search.proven_gap, 3)
        )
    };
    if trimmed {
        format!("{proof}; {}", trim_clause!())
    } else {
        proof
    }
}

/// The node limit of the exact search: `[check] max_nodes`, or a fifth of it beside a
/// trim whose smallest change meets every tolerance (the candidates do not depend on the
/// search then).
pub(super) fn search_nodes(max_nodes: usize, trimmed: bool) -> usize {
    // NOTE: a fifth: beside such a trim the whole limit only spends time reaching the
    // same proposal, and a fifth of it still states the optimum's gap.
    if trimmed { (max_nodes / 5).max(1) } else { max_nodes }
}
