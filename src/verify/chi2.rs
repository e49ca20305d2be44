//! The joint test (V7) and the element-wise En (V6) of a prediction against a
//! re-measurement, and the non-central χ² tail of a mistake's detectability.

use super::*;

/// The joint test's settings: α and the derived thresholds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Test {
    pub alpha: f64,
    /// Degrees of freedom (rank of Σ_d).
    pub dof: usize,
    /// χ²₁₋α(dof).
    pub chi2_threshold: f64,
    /// Number of elements the per-element limit is corrected for.
    pub elements: usize,
    /// Šidák-corrected per-element limit on |En|.
    pub en_limit: f64,
}

impl Test {
    pub(super) fn new(alpha: f64, dof: usize, elements: usize) -> Self {
        let chi2_threshold = ChiSquared::new(dof.max(1) as f64).map_or(f64::INFINITY, |d| d.inverse_cdf(1.0 - alpha));
        let alpha_1 = 1.0 - (1.0 - alpha).powf(1.0 / elements.max(1) as f64);
        Self {
            alpha,
            dof,
            chi2_threshold,
            elements,
            en_limit: crate::stats::normal_quantile(1.0 - alpha_1 / 2.0),
        }
    }

    /// The test in words, for the output.
    pub fn describe(&self) -> String {
        format!(
            "joint χ² of the {} differences against their covariance (shared errors accounted for): consistent when χ² ≤ {:.2} (χ² at {:.0} %, {} degrees of freedom) and every |En| ≤ {:.2} (Šidák-corrected for {} elements at α = {})",
            self.elements,
            self.chi2_threshold,
            (1.0 - self.alpha) * 100.0,
            self.dof,
            self.en_limit,
            self.elements,
            self.alpha
        )
    }
}

/// The comparison of the re-measurement with one predicted after-state.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub predicted: Estimate,
    /// d = measured − predicted (V2).
    pub difference: DVector<f64>,
    /// Σ_d (V5).
    pub covariance: DMatrix<f64>,
    /// Cov(measured_i, predicted_i) from the shared inputs, (C J_Bᵀ)_ii.
    pub cov_shared: Vec<f64>,
    /// En_i (V6).
    pub en: Vec<f64>,
    /// χ² (V7) and its degrees of freedom.
    pub chi2: f64,
    pub dof: usize,
}

impl Comparison {
    /// max |En|.
    pub fn max_abs_en(&self) -> f64 {
        self.en.iter().fold(0.0, |m, e| m.max(e.abs()))
    }

    /// The quadratic form vᵀ Σ_d⁻¹ v on the correlation scale (pseudo-inverse over the
    /// eigenvalues kept), and the number kept.
    pub(super) fn quadratic(&self, v: &DVector<f64>) -> (f64, usize) {
        quadratic(&self.covariance, v)
    }
}

/// vᵀ Σ⁺ v and the rank of Σ, computed on the correlation scale so that kg·m², kg and
/// m mix without round-off trouble.
pub(super) fn quadratic(cov: &DMatrix<f64>, v: &DVector<f64>) -> (f64, usize) {
    let n = v.len();
    let s: Vec<f64> = (0..n).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
    let r = DMatrix::from_fn(n, n, |i, j| cov[(i, j)] / (s[i] * s[j]));
    let z = DVector::from_fn(n, |i, _| v[i] / s[i]);
    let eig = (0.5 * (&r + r.transpose())).symmetric_eigen();
    // NOTE: eigenvalues below 1e-10 of the largest (a correlation matrix's is ≤ n) are
    // directions the data cannot test (rank deficiency); they are dropped and the
    // degrees of freedom reduced accordingly.
    let lmax = eig.eigenvalues.max();
    let mut q = 0.0;
    let mut rank = 0;
    for k in 0..n {
        let l = eig.eigenvalues[k];
        if l > 1e-10 * lmax {
            q += eig.eigenvectors.column(k).dot(&z).powi(2) / l;
            rank += 1;
        }
    }
    (q, rank)
}

/// Compares the measured after-state with the prediction from `before` and `changes`.
pub(super) fn compare(
    hw: &Hardware,
    changes: &[Change],
    before: &Estimate,
    after: &Estimate,
    cross: &DMatrix<f64>,
) -> Result<Comparison, VerifyError> {
    let lin = propagate_changes(hw, changes, before);
    let predicted = Estimate::from_entries(&lin.value, &lin.covariance);
    if !predicted.is_finite() {
        return Err(VerifyError::NotFinite {
            what: "the predicted after-state".into(),
        });
    }
    let jb = lin.jacobian.columns(0, N_ENTRIES).into_owned();
    let c_ap = cross * jb.transpose();
    let covariance = after.covariance.to_dmatrix() + &lin.covariance - &c_ap - c_ap.transpose();
    let difference = after.mean_entries() - &lin.value;
    let mut en = Vec::with_capacity(N_ENTRIES);
    for i in 0..N_ENTRIES {
        let v = covariance[(i, i)];
        if v.is_nan() || v <= 0.0 {
            return Err(VerifyError::ZeroUncertainty {
                element: ENTRY_NAMES[i].into(),
            });
        }
        en.push(difference[i] / v.sqrt());
    }
    let (chi2, dof) = quadratic(&covariance, &difference);
    Ok(Comparison {
        predicted,
        cov_shared: (0..N_ENTRIES).map(|i| c_ap[(i, i)]).collect(),
        difference,
        covariance,
        en,
        chi2,
        dof,
    })
}

/// P(χ²(k, λ) > c): the noncentral χ² survival function as a Poisson mixture of
/// central ones, Σ_j e^(−λ/2) (λ/2)^j / j! · Q(k + 2j, c).
///
/// NOTE: terms are summed until the Poisson weight left is below 1e-12; beyond
/// λ = 1e4 the probability is 1 to double precision for any threshold used here.
pub fn noncentral_chi2_sf(k: usize, lambda: f64, c: f64) -> f64 {
    if lambda <= 0.0 {
        return ChiSquared::new(k.max(1) as f64).map_or(0.0, |d| d.sf(c));
    }
    if lambda > 1e4 {
        return 1.0;
    }
    let half = 0.5 * lambda;
    let (mut sum, mut weight_sum) = (0.0, 0.0);
    let jmax = (half + 12.0 * half.sqrt() + 60.0) as usize;
    let mut ln_fact = 0.0;
    for j in 0..=jmax {
        if j > 0 {
            ln_fact += (j as f64).ln();
        }
        let w = (-half + j as f64 * half.ln() - ln_fact).exp();
        let q = ChiSquared::new((k + 2 * j) as f64).map_or(0.0, |d| d.sf(c));
        sum += w * q;
        weight_sum += w;
        if 1.0 - weight_sum < 1e-12 && j as f64 > half {
            break;
        }
    }
    sum.clamp(0.0, 1.0)
}
