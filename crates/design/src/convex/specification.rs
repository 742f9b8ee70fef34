//! The specification of the convex PID design: its settings and the forbidden
//! disk that turns a gain- and phase-margin requirement into one constraint.

/// Settings of the convex PID design.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexPidSettings {
    /// Upper bound on the sensitivity peak `‖S‖∞` (dimensionless, > 0,
    /// finite). Default 1.4.
    pub ms_max: f64,
    /// Upper bound on the complementary sensitivity peak `‖T‖∞`
    /// (dimensionless, > 0; `f64::INFINITY` disables it). Default 1.3.
    pub mt_max: f64,
    /// Gain-margin requirement g in dB (every phase crossover at least g dB
    /// from 0 dB), imposed through the forbidden disk of [`forbidden_disk`].
    /// Default None.
    pub gm_db: Option<f64>,
    /// Phase-margin requirement p in degrees (every gain crossover has
    /// |PM| ≥ p), imposed through the forbidden disk of [`forbidden_disk`].
    /// Default None.
    pub pm_deg: Option<f64>,
    /// Number of log-spaced grid frequencies (densification points around
    /// lightly damped plant poles come on top). Default 300.
    pub grid_points: usize,
    /// Maximum number of SOCP solves per design (phase 1 + phase 2, all
    /// refinement rounds together). Default 100.
    pub max_iterations: usize,
    /// Convergence tolerance: stop when Ki changes by less than `tol`
    /// relative between two iterations. Default 1e-6.
    pub tol: f64,
    /// Optional bound on the controller noise gain `Kd·ωf²` (the coefficient
    /// of the high-frequency asymptote `C(jω) ≈ Kd·ωf²/(jω)`; units of
    /// controller gain × rad/s). Default None.
    pub max_noise_gain: Option<f64>,
}

impl Default for ConvexPidSettings {
    fn default() -> Self {
        ConvexPidSettings {
            ms_max: 1.4,
            mt_max: 1.3,
            gm_db: None,
            pm_deg: None,
            grid_points: 300,
            max_iterations: 100,
            tol: 1e-6,
            max_noise_gain: None,
        }
    }
}

/// The forbidden disk for "GM ≥ g dB and PM ≥ p°": returns `(c, r)`, centre c
/// (a real number ≤ 0, on the negative real axis) and radius r > 0.
///
/// Geometry: with `A = 10^{g/20}` the disk must contain the real segment
/// `[−A, −1/A]` (a phase crossover there would have a gain margin below g dB,
/// upper or lower), and the unit-circle arc `e^{j(π±θ)}`, θ ∈ [0, p] (a gain
/// crossover there would have |PM| < p). For the centre `c = −c₀`, c₀ ≥ 0, the
/// segment needs `r ≥ max(A − c₀, c₀ − 1/A)`; the squared distance from −c₀ to
/// the arc point at angle θ is `c₀² − 2c₀ cos θ + 1`, increasing in θ, so the
/// arc needs `r ≥ √(c₀² − 2c₀ cos p + 1)`. The smallest disk minimizes the
/// maximum of these (a convex function of c₀), found by golden-section search.
/// With only a PM requirement the segment degenerates to the point −1 and, for
/// p ≤ 90°, the disk is the one with the arc's chord as diameter (c₀ = cos p,
/// r = sin p). With only a GM requirement it is the disk on the segment as
/// diameter. Note this single disk is conservative: for g = 20 dB it excludes
/// the unit circle within ±78.6° of −1 and implies |1 + L| ≥ 0.9.
/// Returns None when neither requirement is given.
pub fn forbidden_disk(gm_db: Option<f64>, pm_deg: Option<f64>) -> Option<(f64, f64)> {
    if gm_db.is_none() && pm_deg.is_none() {
        return None;
    }
    let a = 10f64.powf(gm_db.unwrap_or(0.0).max(0.0) / 20.0);
    let cp = pm_deg.map(|p| p.to_radians().cos());
    let phi = |c0: f64| -> f64 {
        let mut r = (a - c0).max(c0 - 1.0 / a);
        if let Some(cp) = cp {
            r = r.max((c0 * c0 - 2.0 * c0 * cp + 1.0).max(0.0).sqrt());
        }
        r
    };
    let (mut lo, mut hi) = (0.0, a + 2.0);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..200 {
        let m1 = hi - g * (hi - lo);
        let m2 = lo + g * (hi - lo);
        if phi(m1) <= phi(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    let c0 = 0.5 * (lo + hi);
    Some((-c0, phi(c0)))
}
