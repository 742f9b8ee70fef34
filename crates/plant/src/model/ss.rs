//! State-space realization of a proper SISO transfer function and its exact
//! zero-order-hold discretization.
//!
//! The realization is the controllable canonical form of the monic
//! denominator, made numerically sound for widely scaled coefficients by three
//! diagonal similarity transformations (none of which changes `G(s)`):
//!
//! 1. **Frequency scaling.** With `ρ` the geometric mean of the pole
//!    magnitudes (`ρ = |a_m|^(1/m)` for the last non-zero monic coefficient
//!    `a_m`), the states `x_i = s^(n−i)·X(s)` of the canonical form are replaced
//!    by `z_i = x_i / ρ^(n−i)`. Then `A = ρ·companion(a_j/ρ^j)`: the scaled
//!    coefficients `a_j/ρ^j` are O(1) whenever the poles have comparable
//!    magnitudes, instead of spanning `ρ^n` (the flexible joint's
//!    `s⁴ + 8809.8 s² + 205274` becomes `ρ·companion(1, 0, 4.14, 0, 1)` with
//!    `ρ ≈ 21.3`).
//! 2. **Parlett–Reinsch balancing** of `A` (nalgebra's
//!    `balance_parlett_reinsch`, powers of two, hence exact), which equalizes
//!    row and column norms for the residual spread.
//! 3. **Input/output balancing**: one power-of-two scalar on all states so that
//!    `‖B‖ ≈ ‖C‖`.
//!
//! Because every step is a diagonal similarity, `C (sI − A)⁻¹ B + D` is exactly
//! the same rational function as `num/den` up to rounding.

use crate::model::error::{check_positive, PlantError};
use crate::model::tf::TransferFunction;
use nalgebra::{DMatrix, DVector, RowDVector};
use num_complex::Complex64;

/// A ZOH transition pair `(Φ, Γ)` for one sample time.
pub type ZohPair = (DMatrix<f64>, DVector<f64>);

/// A continuous-time SISO state-space model `ẋ = A x + B u`, `y = C x + D u`.
///
/// Time in seconds; `A` in 1/s. Built by [`StateSpace::from_tf`] (see the
/// module documentation for the realization used).
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// State matrix `A` (n × n), 1/s.
    pub a: DMatrix<f64>,
    /// Input vector `B` (n).
    pub b: DVector<f64>,
    /// Output row `C` (1 × n).
    pub c: RowDVector<f64>,
    /// Feedthrough `D = lim_{s→∞} G(s)` (zero for strictly proper systems).
    pub d: f64,
}

impl StateSpace {
    /// Minimal-order (n = deg den) realization of a proper transfer function:
    /// scaled and balanced controllable canonical form (module docs).
    /// Errors with [`PlantError::Improper`] (field `"g"`) for improper `g`.
    pub fn from_tf(g: &TransferFunction) -> Result<StateSpace, PlantError> {
        g.require_proper("g")?;
        let g = g.normalized();
        let den = g.den().coeffs();
        let n = den.len() - 1;
        // Numerator padded to degree n.
        let mut num = vec![0.0; n + 1];
        let nc = g.num().coeffs();
        num[n + 1 - nc.len()..].copy_from_slice(nc);
        let d = num[0];
        // Strictly proper residual numerator: c_j = b_j − D·a_j, j = 1..n.
        let c_res: Vec<f64> = (1..=n).map(|j| num[j] - d * den[j]).collect();

        let rho = characteristic_frequency(den);
        let mut a = DMatrix::<f64>::zeros(n, n);
        let mut b = DVector::<f64>::zeros(n);
        let mut c = RowDVector::<f64>::zeros(n);
        if n > 0 {
            for j in 0..n {
                // Top row: −a_{j+1}/ρ^j  (= ρ · (−a_{j+1}/ρ^{j+1})).
                a[(0, j)] = -den[j + 1] / rho.powi(j as i32);
                // Output: c_{j+1} ρ^{n−j−1}.
                c[j] = c_res[j] * rho.powi((n - j - 1) as i32);
            }
            for i in 1..n {
                a[(i, i - 1)] = rho;
            }
            b[0] = 1.0 / rho.powi(n as i32 - 1);

            // Parlett–Reinsch: A ← T⁻¹ A T, so B ← T⁻¹ B, C ← C T.
            let t = crate::numerics::roots::balance_guarded(&mut a)?;
            for i in 0..n {
                b[i] /= t[i];
                c[i] *= t[i];
            }
            // Input/output balancing with a power-of-two scalar.
            let (nb, ncn) = (b.norm(), c.norm());
            if nb > 0.0 && ncn > 0.0 {
                let kappa = (0.5 * (nb / ncn).log2()).round().exp2();
                b /= kappa;
                c *= kappa;
            }
        }
        Ok(StateSpace { a, b, c, d })
    }

    /// Number of states n.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Transfer function value `C (sI − A)⁻¹ B + D` at a complex point s (rad/s).
    /// Returns a non-finite value at an eigenvalue of `A`.
    pub fn eval(&self, s: Complex64) -> Complex64 {
        let n = self.order();
        if n == 0 {
            return Complex64::new(self.d, 0.0);
        }
        let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
            let diag = if i == j { s } else { Complex64::new(0.0, 0.0) };
            diag - self.a[(i, j)]
        });
        let rhs = DVector::<Complex64>::from_fn(n, |i, _| Complex64::new(self.b[i], 0.0));
        match m.lu().solve(&rhs) {
            Some(x) => {
                let mut acc = Complex64::new(self.d, 0.0);
                for i in 0..n {
                    acc += x[i] * self.c[i];
                }
                acc
            }
            None => Complex64::new(f64::NAN, f64::NAN),
        }
    }

    /// Frequency response `C (jωI − A)⁻¹ B + D` at ω in rad/s.
    pub fn freq_response(&self, w_rad_s: f64) -> Complex64 {
        self.eval(Complex64::new(0.0, w_rad_s))
    }

    /// Exact zero-order-hold discretization with sample time `ts_s` (seconds):
    /// `Φ = e^{A·Ts}` and `Γ = ∫₀^Ts e^{Aτ} dτ · B`, read off the matrix
    /// exponential of the augmented matrix `[[A, B], [0, 0]]·Ts`
    /// (Van Loan). For a constant input over the step this is exact:
    /// `x((k+1)Ts) = Φ x(kTs) + Γ u_k`. Errors unless `ts_s` is finite and > 0.
    pub fn discretize_zoh(&self, ts_s: f64) -> Result<ZohPair, PlantError> {
        let mut all = self.discretize_zoh_halvings(ts_s)?;
        Ok(all.swap_remove(0))
    }

    /// The exact ZOH pairs `(Φ_j, Γ_j)` for the steps `ts_s/2^j`, `j = 0..=s`,
    /// that the scaling-and-squaring evaluation of `e^{[[A, B], [0, 0]]·Ts}`
    /// produces on the way (`s` = number of squarings, so that
    /// `‖[A B]‖₁·Ts/2^s ≤ 1/2`). Entry 0 is [`StateSpace::discretize_zoh`].
    /// Used to evaluate a response exactly at dyadic points inside a sample step.
    pub fn discretize_zoh_halvings(&self, ts_s: f64) -> Result<Vec<ZohPair>, PlantError> {
        check_positive("ts_s", ts_s)?;
        let n = self.order();
        let mut m = DMatrix::<f64>::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&(&self.a * ts_s));
        m.view_mut((0, n), (n, 1)).copy_from(&(&self.b * ts_s));
        // An overflowing ‖[A B]·Ts‖₁ would ask for ~2³¹ squarings (and their
        // stages' memory): an error, like an overflow on the way.
        if m.column_iter().any(|c| !c.iter().map(|v| v.abs()).sum::<f64>().is_finite()) {
            return Err(PlantError::Numerical {
                what: format!(
                    "matrix exponential overflows for ts_s = {ts_s} (‖A·Ts‖ beyond double precision)"
                ),
            });
        }
        let stages = expm_taylor_stages(&m);
        let mut out = Vec::with_capacity(stages.len());
        for e in stages.iter().rev() {
            if e.iter().any(|v| !v.is_finite()) {
                return Err(PlantError::Numerical {
                    what: format!("matrix exponential overflowed for ts_s = {ts_s}"),
                });
            }
            let phi = DMatrix::from_fn(n, n, |i, j| e[j * (n + 1) + i]);
            let gamma = DVector::from_fn(n, |i, _| e[n * (n + 1) + i]);
            out.push((phi, gamma));
        }
        Ok(out)
    }
}

/// Matrix exponential by scaling and squaring of the Taylor series:
/// `e^M = (T₁₂(M/2^s))^(2^s)` with `‖M/2^s‖₁ ≤ 1/4`, where the degree-12
/// Taylor polynomial has relative truncation error below
/// `e^{1/4}·0.25¹³/13! ≈ 3e-18`; T₁₂ is evaluated by Paterson–Stockmeyer
/// (5 matrix products). Written on flat buffers because it runs once per
/// step-response evaluation inside optimizers (nalgebra's `exp()` agrees to
/// rounding but allocates at every product and is several times slower here).
#[cfg(test)]
fn expm_taylor(m: &DMatrix<f64>) -> DMatrix<f64> {
    let n = m.nrows();
    DMatrix::from_vec(n, n, expm_taylor_stages(m).pop().unwrap())
}

/// The stages of [`expm_taylor`]: `e^{M/2^s}, e^{M/2^(s−1)}, …, e^M`
/// (column-major), `s` the number of squarings.
fn expm_taylor_stages(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    const THETA: f64 = 0.25;
    let n = m.nrows();
    let norm1 = m.column_iter().map(|c| c.iter().map(|v| v.abs()).sum::<f64>()).fold(0.0, f64::max);
    let squarings = if norm1 > THETA { (norm1 / THETA).log2().ceil() as i32 } else { 0 };
    let scale = (-(squarings as f64)).exp2();
    let x: Vec<f64> = m.as_slice().iter().map(|v| v * scale).collect();
    // Paterson–Stockmeyer: T₁₂(X) = B₀ + X⁴(B₁ + X⁴(B₂ + X⁴ B₃)) with
    // B_i = Σ_{j<4} X^j/(4i+j)!  (B₃ = I/12!).
    let mut x2 = vec![0.0; n * n];
    let mut x3 = vec![0.0; n * n];
    let mut x4 = vec![0.0; n * n];
    mat_mul(n, &x, &x, &mut x2);
    mat_mul(n, &x2, &x, &mut x3);
    mat_mul(n, &x2, &x2, &mut x4);
    let mut inv_fact = [1.0; 13];
    for k in 1..13 {
        inv_fact[k] = inv_fact[k - 1] / k as f64;
    }
    let block = |i: usize, out: &mut [f64]| {
        let c = |j: usize| {
            if 4 * i + j <= 12 {
                inv_fact[4 * i + j]
            } else {
                0.0
            }
        };
        for (idx, o) in out.iter_mut().enumerate() {
            *o = c(1) * x[idx] + c(2) * x2[idx] + c(3) * x3[idx];
        }
        for d in 0..n {
            out[d * n + d] += c(0);
        }
    };
    let mut e = vec![0.0; n * n];
    let mut tmp = vec![0.0; n * n];
    let mut b = vec![0.0; n * n];
    block(3, &mut e);
    for i in (0..3).rev() {
        mat_mul(n, &x4, &e, &mut tmp);
        block(i, &mut b);
        for ((ei, ti), bi) in e.iter_mut().zip(&tmp).zip(&b) {
            *ei = ti + bi;
        }
    }
    let mut stages = Vec::with_capacity(squarings as usize + 1);
    for _ in 0..squarings {
        mat_mul(n, &e, &e, &mut tmp);
        stages.push(std::mem::replace(&mut e, tmp.clone()));
    }
    stages.push(e);
    stages
}

/// `out = A B` for column-major n × n slices.
fn mat_mul(n: usize, a: &[f64], b: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for j in 0..n {
        let oj = &mut out[j * n..(j + 1) * n];
        for (k, &bkj) in b[j * n..(j + 1) * n].iter().enumerate() {
            for (o, &aik) in oj.iter_mut().zip(&a[k * n..(k + 1) * n]) {
                *o += aik * bkj;
            }
        }
    }
}

/// Geometric mean of the pole magnitudes of the monic polynomial `den`
/// (descending, `den[0] = 1`), ignoring poles at the origin: `|a_m|^(1/m)` for
/// the last non-zero coefficient `a_m`. 1 when there is none.
fn characteristic_frequency(den: &[f64]) -> f64 {
    let m = (1..den.len()).rev().find(|&j| den[j] != 0.0);
    match m {
        Some(m) => {
            let r = den[m].abs().powf(1.0 / m as f64);
            if r.is_finite() && r > 0.0 {
                r
            } else {
                1.0
            }
        }
        None => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_realizes(g: &TransferFunction, freqs: &[f64], tol: f64) {
        let ss = StateSpace::from_tf(g).unwrap();
        assert_eq!(ss.order(), g.order());
        for &w in freqs {
            let want = g.freq_response(w);
            let got = ss.freq_response(w);
            assert!((got - want).norm() <= tol * want.norm().max(1e-300), "w = {w}: {got} vs {want}");
        }
    }

    #[test]
    fn second_order_realization() {
        let g = TransferFunction::new(&[4.0], &[1.0, 2.0, 4.0]).unwrap();
        assert_realizes(&g, &[0.0, 0.1, 1.0, 2.0, 7.0, 100.0], 1e-13);
    }

    #[test]
    fn flexible_joint_realization() {
        // Paper eq. (7) with the Table 1 constant: undamped modes at 4.83 and 93.7 rad/s.
        let g = TransferFunction::new(&[258333.33], &[1.0, 0.0, 8809.8, 0.0, 205274.0]).unwrap();
        assert_realizes(&g, &[0.0, 1.0, 4.0, 10.0, 50.0, 90.0, 100.0, 1e3, 1e4], 1e-11);
        let ss = StateSpace::from_tf(&g).unwrap();
        // Scaled realization: entries are O(ρ), not O(ρ^4).
        assert!(ss.a.amax() < 1e3, "{}", ss.a);
    }

    #[test]
    fn biproper_realization() {
        // (2s² + 3s + 1)/(s² + 0.5s + 10): D = 2.
        let g = TransferFunction::new(&[2.0, 3.0, 1.0], &[1.0, 0.5, 10.0]).unwrap();
        assert_realizes(&g, &[0.0, 0.3, 3.0, 3.2, 30.0, 1e4], 1e-12);
        assert_eq!(StateSpace::from_tf(&g).unwrap().d, 2.0);
        // Non-monic denominator and a pole at the origin.
        let g = TransferFunction::new(&[1.0, 0.0, 5.0], &[2.0, 6.0, 0.0]).unwrap();
        assert_realizes(&g, &[0.01, 1.0, 10.0], 1e-12);
    }

    #[test]
    fn widely_scaled_butterworth() {
        // 6th-order Butterworth at 1000 rad/s: coefficients span 1e18.
        let poles: Vec<Complex64> = (0..6)
            .map(|k| {
                let th = std::f64::consts::PI * (0.5 + (2 * k + 1) as f64 / 12.0);
                Complex64::from_polar(1000.0, th)
            })
            .collect();
        let den = crate::model::poly::Poly::from_roots(&poles);
        let g = TransferFunction::from_polys(crate::model::poly::Poly::constant(1e18), den).unwrap();
        assert_realizes(&g, &[0.0, 100.0, 900.0, 1000.0, 1100.0, 1e4], 1e-11);
    }

    #[test]
    fn rejects_improper() {
        let g = TransferFunction::new(&[1.0, 0.0, 0.0], &[1.0, 1.0]).unwrap();
        assert!(matches!(StateSpace::from_tf(&g), Err(PlantError::Improper { .. })));
    }

    #[test]
    fn zoh_matches_first_order_by_hand() {
        // G = 1/(s + 2): Φ = e^{−2T}, Γ·C = (1 − e^{−2T})/2 (step response at T).
        let g = TransferFunction::new(&[1.0], &[1.0, 2.0]).unwrap();
        let ss = StateSpace::from_tf(&g).unwrap();
        let t = 0.3;
        let (phi, gamma) = ss.discretize_zoh(t).unwrap();
        assert!((phi[(0, 0)] - (-2.0 * t).exp()).abs() < 1e-15);
        let y = ss.c[0] * gamma[0];
        assert!((y - (1.0 - (-2.0 * t).exp()) / 2.0).abs() < 1e-15);
        assert!(ss.discretize_zoh(0.0).is_err());
        // Same as nalgebra's Padé-based exp() on a lightly damped 4th-order plant.
        let g = TransferFunction::new(&[258333.33], &[1.0, 0.4, 8809.8, 3.0, 205274.0]).unwrap();
        let ss = StateSpace::from_tf(&g).unwrap();
        let n = ss.order();
        let mut m = DMatrix::<f64>::zeros(n + 1, n + 1);
        m.view_mut((0, 0), (n, n)).copy_from(&(&ss.a * 0.7));
        m.view_mut((0, n), (n, 1)).copy_from(&(&ss.b * 0.7));
        let diff = (expm_taylor(&m) - m.exp()).amax();
        assert!(diff < 1e-11 * m.exp().amax(), "{diff}");
    }

    #[test]
    fn halvings_are_dyadic_steps() {
        let g = TransferFunction::new(&[4.0], &[1.0, 2.0, 4.0]).unwrap();
        let ss = StateSpace::from_tf(&g).unwrap();
        let all = ss.discretize_zoh_halvings(3.0).unwrap();
        assert!(all.len() > 3);
        for (j, (phi, gamma)) in all.iter().enumerate() {
            // Step response at Ts/2^j from the pair vs. a direct exponential.
            let t = 3.0 / (j as f64).exp2();
            let (p2, g2) = ss.discretize_zoh(t).unwrap();
            assert!((phi - &p2).amax() < 1e-13 && (gamma - &g2).amax() < 1e-13, "j = {j}");
        }
    }

    #[test]
    fn static_gain_has_no_states() {
        let g = TransferFunction::gain(3.0).unwrap();
        let ss = StateSpace::from_tf(&g).unwrap();
        assert_eq!(ss.order(), 0);
        assert_eq!(ss.freq_response(5.0), Complex64::new(3.0, 0.0));
        let (phi, gamma) = ss.discretize_zoh(0.1).unwrap();
        assert_eq!((phi.nrows(), gamma.len()), (0, 0));
    }
}
