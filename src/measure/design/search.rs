//! The planner's search: the candidate model, the exchange search over orientations
//! and repeats, and the best design over the fixture groups.

use super::*;

/// The prediction model of a session and its measurement (module docs, "Model").
pub(super) fn model(session: &Session, m: &Measurement, opts: &DesignOptions, sigma_s: f64) -> Model {
    // The measured (not fused) tensor and the session's mass and CoM.
    let e: [f64; 6] = match &m.prior {
        Some(p) => std::array::from_fn(|i| p.rows[i].measured),
        None => predictive_tensor(m),
    };
    let nf = session.fixtures.len();
    let mut shared_cov = DMatrix::zeros(nf + 5, nf + 5);
    shared_cov[(0, 0)] = m.stiffness_nm_per_rad.u.powi(2);
    let mut tare_t = Vec::new();
    for (fi, f) in session.fixtures.iter().enumerate() {
        let st = &session.sets[&f.tare_set];
        tare_t.push(st.mean_s);
        shared_cov[(1 + fi, 1 + fi)] = st.u_mean_s.powi(2);
    }
    shared_cov[(1 + nf, 1 + nf)] = session.mass_u_kg.powi(2);
    for i in 0..3 {
        for k in 0..3 {
            shared_cov[(2 + nf + i, 2 + nf + k)] = session.com.covariance_m2[(i, k)];
        }
    }
    Model {
        k: m.stiffness_nm_per_rad.value,
        j: tensor_from_elements(&e),
        mass: session.mass_kg,
        com: session.com.value_g_m,
        setup: m.setups.iter().map(|(_, u)| u.value).collect(),
        tare_t,
        shared_cov,
        sigma_s,
        prior: session.prior.clone().filter(Prior::fuses_any),
        w_poi: opts.poi_tolerance_kg_m2.powi(-2),
        w_diff: opts.ixx_minus_iyy_tolerance_kg_m2.powi(-2),
    }
}

/// Greedy then exchange (module docs, "Search") over the `allowed` candidates, from
/// `n` readings per candidate, up to `budget` readings. Returns the readings and φ.
pub(super) fn search(
    model: &Model,
    cands: &[Candidate],
    allowed: &[bool],
    mut n: Vec<usize>,
    budget: usize,
) -> (Vec<usize>, f64) {
    let mut used: usize = n.iter().sum();
    let mut phi = model.objective(cands, &n);
    while used < budget {
        let left = budget - used;
        // While the design does not determine the tensor (φ infinite), the key is the
        // rank it reaches; then φ's fall per reading.
        let mut best: Option<(usize, usize, (usize, f64))> = None;
        for c in (0..cands.len()).filter(|&c| allowed[c]) {
            let cost = if n[c] > 0 { 1 } else { MIN_REPEATS };
            if cost > left {
                continue;
            }
            let mut t = n.clone();
            t[c] += cost;
            let p = model.objective(cands, &t);
            let key = if phi.is_finite() {
                (6, (phi - p) / cost as f64)
            } else {
                (rank(cands, &t), -p)
            };
            if best.is_none_or(|(_, _, b)| key.0 > b.0 || (key.0 == b.0 && key.1 > b.1)) {
                best = Some((c, cost, key));
            }
        }
        let Some((c, cost, _)) = best else { break };
        n[c] += cost;
        used += cost;
        phi = model.objective(cands, &n);
    }
    // Exchange: move one reading (or a whole minimal orientation) elsewhere.
    for _ in 0..MAX_EXCHANGES {
        let mut best: Option<(Vec<usize>, f64)> = None;
        for i in (0..cands.len()).filter(|&i| n[i] > 0) {
            let freed = if n[i] > MIN_REPEATS { 1 } else { n[i] };
            for j in (0..cands.len()).filter(|&j| j != i && allowed[j]) {
                if n[j] == 0 && freed < MIN_REPEATS {
                    continue;
                }
                let mut t = n.clone();
                t[i] -= freed;
                t[j] += freed;
                let p = model.objective(cands, &t);
                if best.as_ref().is_none_or(|(_, b)| p < *b) {
                    best = Some((t, p));
                }
            }
        }
        // NOTE: a relative improvement below 1e-9 is round-off, not a better design.
        match best {
            Some((t, p)) if p < phi * (1.0 - 1e-9) => {
                n = t;
                phi = p;
            }
            _ => break,
        }
    }
    (n, phi)
}

/// Chooses orientations and repeats for `budget` body readings (default: the
/// session's) on at most `budget_changes + 1` fixtures, minimising φ (module docs).
pub fn design(session: &Session, m: &Measurement, opts: &DesignOptions) -> Result<Design, DesignError> {
    let path = session.path.display().to_string();
    for (flag, t) in [
        ("--poi", opts.poi_tolerance_kg_m2),
        ("--ixx-iyy", opts.ixx_minus_iyy_tolerance_kg_m2),
    ] {
        if !(t.is_finite() && t > 0.0) {
            return Err(DesignError::Tolerance { flag, value: t });
        }
    }
    let budget = opts
        .budget_readings
        .unwrap_or_else(|| session.orientations.iter().map(|o| session.sets[&o.name].n).sum());
    let need = 6 * MIN_REPEATS;
    if budget < need {
        return Err(DesignError::Budget { path, budget, need });
    }
    if budget > MAX_BUDGET_READINGS {
        return Err(DesignError::TooLarge { path, budget });
    }
    let noise = reading_noise(session);
    let model = model(session, m, opts, noise.sigma_s);
    let cands = candidates(session);
    let current = scaled_current(session, &cands, budget);
    // A partial session's own design has no covariance of the full tensor: its
    // `current_u` is undetermined (NaN, null in JSON).
    let current_v = match model.covariance(&cands, &current, true) {
        Some(v) => v,
        None if !m.determination.full() => DMatrix::from_element(6, 6, f64::NAN),
        None => return Err(DesignError::Singular { path: path.clone() }),
    };
    let best = best_over_fixture_groups(session, &model, &cands, &current, budget, opts.budget_changes);
    let n = best.ok_or_else(|| match opts.budget_changes {
        Some(budget) => DesignError::Changes {
            path: path.clone(),
            budget,
        },
        None => DesignError::Singular { path: path.clone() },
    })?;
    let v = model
        .covariance(&cands, &n, true)
        .ok_or(DesignError::Singular { path: path.clone() })?;
    let predicted_u = ElementU::from_cov(&v);
    let current_u = ElementU::from_cov(&current_v);
    let without = |n: &[usize]| model.covariance(&cands, n, false).map(|v| ElementU::from_cov(&v));
    let prior = PriorUse {
        used: model.prior.is_some(),
        fused: model.prior.as_ref().map_or(Vec::new(), |p| {
            p.used_indices().iter().map(|&i| STATE_NAMES[i].to_string()).collect()
        }),
        predicted_u_without: model.prior.as_ref().and_then(|_| without(&n)),
        current_u_without: model.prior.as_ref().and_then(|_| without(&current)),
    };
    // NOTE: the candidates are generated fixture by fixture, so this keeps the
    // orientations grouped by fixture — the order `fixture_changes` counts.
    let orientations: Vec<DesignOrientation> = (0..cands.len())
        .filter(|&c| n[c] > 0)
        .map(|c| DesignOrientation {
            name: cands[c].name.clone(),
            fixture: session.fixtures[cands[c].fixture].name.clone(),
            axis: cands[c].axis.into(),
            repeats: n[c],
            through_m: cands[c].through.into(),
            in_session: cands[c].in_session,
        })
        .collect();
    let changes = fixture_changes(&cands, &n);
    let current_changes = fixture_changes(&cands, &current);
    let summary = summary_sentences(&SummaryInputs {
        budget,
        budget_changes: opts.budget_changes,
        orientations: &orientations,
        cands: &cands,
        n: &n,
        changes,
        current_changes,
        predicted_u: &predicted_u,
        current_u: &current_u,
        noise: &noise,
        prior: &prior,
    });
    Ok(Design {
        orientations,
        predicted_u,
        current_u,
        readings: n.iter().sum(),
        fixture_changes: changes,
        current_fixture_changes: current_changes,
        budget_changes: opts.budget_changes,
        noise,
        prior,
        summary,
    })
}

/// The best design over every group of fixtures the change budget allows (one search
/// per group, lowest φ wins); `None` when no group determines the tensor.
pub(super) fn best_over_fixture_groups(
    session: &Session,
    model: &Model,
    cands: &[Candidate],
    current: &[usize],
    budget: usize,
    budget_changes: Option<usize>,
) -> Option<Vec<usize>> {
    // One search per group of fixtures the change budget allows; the best φ wins.
    let mut best: Option<(Vec<usize>, f64)> = None;
    for group in fixture_groups(session.fixtures.len(), budget_changes) {
        let allowed: Vec<bool> = cands.iter().map(|c| group[c.fixture]).collect();
        if rank(cands, &allowed.iter().map(|&a| a as usize).collect::<Vec<_>>()) < 6 {
            continue;
        }
        // Start: the session's axes in the group at the minimum; when the budget
        // cannot hold them, the session's design scaled (the exchange still improves it).
        let mut start: Vec<usize> = cands
            .iter()
            .zip(&allowed)
            .map(|(c, &a)| if c.in_session && a { MIN_REPEATS } else { 0 })
            .collect();
        if start.iter().sum::<usize>() > budget {
            start = current
                .iter()
                .zip(&allowed)
                .map(|(&n, &a)| if a { n } else { 0 })
                .collect();
        }
        // The scaled design keeps every orientation at the minimum and can still
        // exceed the budget (9 orientations × 3 > 24): then the search builds the
        // design from nothing, three readings per new axis, while the rank rises.
        if start.iter().sum::<usize>() > budget {
            start = vec![0; cands.len()];
        }
        let (n, phi) = search(model, cands, &allowed, start, budget);
        debug_assert!(n.iter().sum::<usize>() <= budget);
        if phi.is_finite() && n.iter().sum::<usize>() <= budget && best.as_ref().is_none_or(|(_, b)| phi < *b) {
            best = Some((n, phi));
        }
    }
    best.map(|(n, _)| n)
}
