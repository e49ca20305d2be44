//! Trim after re-measurement: the smallest change to the installed weights (fewest holes
//! touched) that meets every tolerance (docs/balancing.md, "Trim").

use super::problem::{Configuration, Problem, meets_targets};

impl Problem<'_> {
    /// Trim after re-measurement: the smallest change (fewest holes touched) that
    /// meets every tolerance, K best by objective at that number of changes.
    ///
    /// Changes are searched by increasing count: none; every single move; every pair
    /// of moves (exhaustive: ~40 000 exact evaluations for 40 holes); then a beam of
    /// the 64 best configurations extended one move at a time. Returns `None` when no
    /// configuration within `max_weights` changes meets the tolerances.
    pub fn trim(&self, k: usize) -> Option<Vec<Configuration>> {
        let opts = self.options();
        let n = self.n();
        let current = vec![0usize; n];
        let moves: Vec<(usize, usize)> = (0..n).flat_map(|h| (1..opts[h].len()).map(move |o| (h, o))).collect();
        let finish = |mut v: Vec<Configuration>| {
            v.sort_by(|a, b| a.objective.total_cmp(&b.objective));
            v.dedup_by(|a, b| a.choice == b.choice);
            v.truncate(k);
            v
        };
        if let Some(c) = self.evaluate(&opts, &current)
            && meets_targets(&c)
        {
            return Some(vec![c]);
        }
        // One and two changes, exhaustively.
        let mut level: Vec<Configuration> = Vec::new();
        for &(h, o) in &moves {
            let mut ch = current.clone();
            ch[h] = o;
            if let Some(c) = self.evaluate(&opts, &ch) {
                level.push(c);
            }
        }
        let ok: Vec<Configuration> = level.iter().filter(|c| meets_targets(c)).cloned().collect();
        if !ok.is_empty() {
            return Some(finish(ok));
        }
        let mut pairs: Vec<Configuration> = Vec::new();
        for (i, &(h1, o1)) in moves.iter().enumerate() {
            for &(h2, o2) in &moves[i + 1..] {
                if h1 == h2 {
                    continue;
                }
                let mut ch = current.clone();
                ch[h1] = o1;
                ch[h2] = o2;
                if let Some(c) = self.evaluate(&opts, &ch) {
                    pairs.push(c);
                }
            }
        }
        let ok: Vec<Configuration> = pairs.iter().filter(|c| meets_targets(c)).cloned().collect();
        if !ok.is_empty() {
            return Some(finish(ok));
        }
        // Beam: extend the best configurations one move at a time.
        // NOTE: a beam of 64 keeps each level at ~64 × 240 evaluations (milliseconds).
        let mut beam = finish(pairs);
        beam.truncate(64);
        for _ in 3..=self.hw.targets.max_weights.max(3) {
            let mut next: Vec<Configuration> = Vec::new();
            for b in &beam {
                for &(h, o) in &moves {
                    if b.choice[h] != 0 {
                        continue;
                    }
                    let mut ch = b.choice.clone();
                    ch[h] = o;
                    if let Some(c) = self.evaluate(&opts, &ch) {
                        next.push(c);
                    }
                }
            }
            let ok: Vec<Configuration> = next.iter().filter(|c| meets_targets(c)).cloned().collect();
            if !ok.is_empty() {
                return Some(finish(ok));
            }
            next.sort_by(|a, b| a.objective.total_cmp(&b.objective));
            next.dedup_by(|a, b| a.choice == b.choice);
            next.truncate(64);
            if next.is_empty() {
                break;
            }
            beam = next;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::base;
    use super::super::hardware::Hardware;
    use super::*;
    use nalgebra::Vector3;

    /// Trim: the payload re-measured with a good configuration installed, except one
    /// weight in the wrong hole. The smallest change fixes it in a few moves.
    #[test]
    fn trim_moves_the_misplaced_weight() {
        let hw = Hardware::load(std::path::Path::new("data/example/payload.toml")).unwrap();
        let bare = base();
        let plain = Problem {
            base: bare,
            hw: &hw,
            installed: vec![None; hw.holes.len()],
        };
        let cont = plain.continuous().unwrap();
        let (cands, _) = plain.discrete(&cont, 1, 200_000).unwrap();
        let good = &cands[0];
        // Install it with the first weight one station further round.
        let mut installed = vec![None; hw.holes.len()];
        for (k, &(h, p)) in good.weights.iter().enumerate() {
            let hole = if k == 0 { (h + 1) % 20 + (h / 20) * 20 } else { h };
            installed[hole] = Some(p);
        }
        let masses: Vec<(f64, Vector3<f64>)> = installed
            .iter()
            .enumerate()
            .filter_map(|(h, p)| p.map(|p| (hw.parts[p].mass_kg, hw.holes[h].position_g_m)))
            .collect();
        let remeasured = bare.with_masses(&masses);
        let trim = Problem {
            base: remeasured,
            hw: &hw,
            installed,
        };
        let t = trim.trim(3).expect("a trim exists");
        assert!(t[0].changed_holes.len() <= 3, "changes: {:?}", t[0].changed_holes);
        assert!(meets_targets(&t[0]), "{:?}", t[0].residuals);
    }
}
