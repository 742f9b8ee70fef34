//! Second-order sections: a discrete transfer function as a cascade of
//! biquads `Hᵢ(z) = (b₀ + b₁z⁻¹ + b₂z⁻²)/(1 + a₁z⁻¹ + a₂z⁻²)`, each run in
//! transposed direct form II.
//!
//! Factorization (after the rules of scipy's `zpk2sos`, Mitra's *Digital
//! Signal Processing* §9):
//! - every complex pole pair is one section; real poles are paired with their
//!   nearest real neighbour; a pole at z = 1 (integral action) stays in a
//!   first-order section of its own, `a = [1, −1, 0]`, so the integrator is
//!   exact in any precision (−1 is representable);
//! - zeros go to the section with the nearest pole, complex pairs first (a
//!   pair needs both numerator slots), those nearest the unit circle first —
//!   a zero close to a pole partly cancels it inside one section, which keeps
//!   each section's gain and internal states moderate;
//! - sections are executed with the poles farthest from the unit circle
//!   first and the ones nearest it (most resonant, the integrator) last, and
//!   the overall gain sits in the first section's numerator;
//! - a strictly proper system gets its pure delays (`z⁻¹` factors) in the
//!   numerators of sections with free slots.

use crate::discrete::{DiscreteTf, DiscreteZpk};
use num_complex::Complex64;
use plant::{PlantError, Poly};
use serde::Serialize;

/// One biquad: `(b[0] + b[1] z⁻¹ + b[2] z⁻²)/(1 + a[1] z⁻¹ + a[2] z⁻²)`, `a[0] = 1`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Section {
    /// Numerator coefficients in ascending powers of z⁻¹.
    pub b: [f64; 3],
    /// Denominator coefficients in ascending powers of z⁻¹ (`a[0] = 1`).
    pub a: [f64; 3],
}

impl Section {
    /// Value at a complex point z.
    pub fn eval(&self, z: Complex64) -> Complex64 {
        let zi = 1.0 / z;
        let n = self.b[0] + zi * (self.b[1] + zi * self.b[2]);
        let d = self.a[0] + zi * (self.a[1] + zi * self.a[2]);
        n / d
    }
}

/// A cascade of sections, executed in order, with its sample time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sos {
    /// Sections in execution order.
    pub sections: Vec<Section>,
    /// Sample time, s.
    pub ts_s: f64,
}

/// A pole group of one section under construction.
struct Slot {
    poles: Vec<Complex64>,
    zeros: Vec<Complex64>,
    delays: usize,
}

/// The polynomial degree `roots` stand for: a complex root stands for its
/// conjugate pair (degree 2), a real root for itself.
fn degree(roots: &[Complex64]) -> usize {
    roots.iter().map(|r| if r.im != 0.0 { 2 } else { 1 }).sum()
}

impl Slot {
    /// Numerator slots left: a zero pair takes both (it is stored as one
    /// representative, like a pole pair).
    fn free(&self) -> usize {
        2 - degree(&self.zeros) - self.delays
    }
    fn distance(&self, z: Complex64) -> f64 {
        self.poles.iter().map(|p| (p - z).norm()).fold(f64::INFINITY, f64::min)
    }
    /// Largest distance of its poles from the unit circle is *smallest* for resonant sections.
    fn circle_distance(&self) -> f64 {
        self.poles.iter().map(|p| (1.0 - p.norm()).abs()).fold(f64::INFINITY, f64::min)
    }
}

/// Real-coefficient factor `Π(1 − rᵢ z⁻¹)` of one or two roots (a complex
/// root stands for its conjugate pair), ascending powers of z⁻¹.
fn factor(roots: &[Complex64]) -> [f64; 3] {
    match roots {
        [] => [1.0, 0.0, 0.0],
        [r] if r.im != 0.0 => [1.0, -2.0 * r.re, r.norm_sqr()],
        [r] => [1.0, -r.re, 0.0],
        [r1, r2] => [1.0, -(r1.re + r2.re), r1.re * r2.re],
        _ => unreachable!("a section holds at most two roots"),
    }
}

/// Split roots into representatives: complex pairs (Im > 0 member) and real roots.
fn split_roots(roots: &[Complex64]) -> (Vec<Complex64>, Vec<f64>) {
    let mut pairs = Vec::new();
    let mut reals = Vec::new();
    for r in roots {
        if r.im.abs() <= 1e-14 * r.norm() {
            reals.push(r.re);
        } else if r.im > 0.0 {
            pairs.push(*r);
        }
    }
    (pairs, reals)
}

/// Factor a discrete zero-pole-gain system (proper: no more zeros than poles)
/// into second-order sections (module docs).
pub fn from_zpk(zpk: &DiscreteZpk, ts_s: f64) -> Result<Sos, PlantError> {
    let n = zpk.poles.len();
    let m = zpk.zeros.len();
    if m > n {
        return Err(PlantError::Invalid {
            field: "discrete controller".into(),
            message: format!("{m} zeros and {n} poles: not causal"),
        });
    }
    if n == 0 {
        return Ok(Sos { sections: vec![Section { b: [zpk.gain, 0.0, 0.0], a: [1.0, 0.0, 0.0] }], ts_s });
    }
    let (pole_pairs, mut real_poles) = split_roots(&zpk.poles);
    let mut slots: Vec<Slot> =
        pole_pairs.iter().map(|&p| Slot { poles: vec![p], zeros: vec![], delays: 0 }).collect();
    // Integrators: their own first-order sections.
    let n_int = real_poles.iter().filter(|&&p| p == 1.0).count();
    real_poles.retain(|&p| p != 1.0);
    real_poles.sort_by(|a, b| a.total_cmp(b));
    for chunk in real_poles.chunks(2) {
        slots.push(Slot {
            poles: chunk.iter().map(|&p| Complex64::new(p, 0.0)).collect(),
            zeros: vec![],
            delays: 0,
        });
    }
    for _ in 0..n_int {
        slots.push(Slot { poles: vec![Complex64::new(1.0, 0.0)], zeros: vec![], delays: 0 });
    }

    // Zeros, nearest the unit circle first; complex pairs before real zeros.
    let (mut zero_pairs, mut real_zeros) = split_roots(&zpk.zeros);
    let circle = |z: Complex64| (1.0 - z.norm()).abs();
    zero_pairs.sort_by(|a, b| circle(*a).total_cmp(&circle(*b)));
    real_zeros.sort_by(|a, b| circle(Complex64::new(*a, 0.0)).total_cmp(&circle(Complex64::new(*b, 0.0))));
    let nearest = |slots: &[Slot], z: Complex64, need: usize| -> Option<usize> {
        (0..slots.len())
            .filter(|&i| slots[i].free() >= need)
            .min_by(|&i, &j| slots[i].distance(z).total_cmp(&slots[j].distance(z)))
    };
    for z in zero_pairs {
        let i = nearest(&slots, z, 2)
            .ok_or_else(|| PlantError::Numerical { what: "SOS: no section for a zero pair".into() })?;
        slots[i].zeros.push(z);
    }
    for z in real_zeros {
        let z = Complex64::new(z, 0.0);
        let i = nearest(&slots, z, 1)
            .ok_or_else(|| PlantError::Numerical { what: "SOS: no section for a zero".into() })?;
        slots[i].zeros.push(z);
    }
    // Pure delays: first where the numerator is shorter than the denominator.
    let mut delays = n - m;
    for pass in 0..2 {
        for s in slots.iter_mut() {
            let order = degree(&s.poles);
            while delays > 0 && s.free() > 0 && (pass == 1 || degree(&s.zeros) + s.delays < order) {
                s.delays += 1;
                delays -= 1;
            }
        }
    }
    debug_assert_eq!(delays, 0);

    // Execution order: farthest from the unit circle first, integrators last.
    slots.sort_by(|a, b| b.circle_distance().total_cmp(&a.circle_distance()));
    let mut sections: Vec<Section> = slots
        .iter()
        .map(|s| {
            let num = factor(&s.zeros);
            let mut b = [0.0; 3];
            for (k, &v) in num.iter().enumerate() {
                if k + s.delays < 3 {
                    b[k + s.delays] = v;
                }
            }
            Section { b, a: factor(&s.poles) }
        })
        .collect();
    for v in sections[0].b.iter_mut() {
        *v *= zpk.gain;
    }
    Ok(Sos { sections, ts_s })
}

impl Sos {
    /// Value of the cascade at a complex point z.
    pub fn eval(&self, z: Complex64) -> Complex64 {
        self.sections.iter().map(|s| s.eval(z)).product()
    }

    /// Frequency response `H(e^{jωT})`, ω in rad/s.
    pub fn freq_response(&self, w_rad_s: f64) -> Complex64 {
        self.eval(Complex64::from_polar(1.0, w_rad_s * self.ts_s))
    }

    /// The cascade multiplied out: numerator and denominator in descending
    /// powers of z, both of degree 2·(number of sections) (common factors of z
    /// are kept).
    pub fn to_tf(&self) -> Result<DiscreteTf, PlantError> {
        let mut num = Poly::constant(1.0);
        let mut den = Poly::constant(1.0);
        for s in &self.sections {
            // b0 + b1 z⁻¹ + b2 z⁻² = z⁻²(b0 z² + b1 z + b2): same coefficients, descending in z.
            num = num.mul(&Poly::from_coeffs(s.b.to_vec()));
            den = den.mul(&Poly::from_coeffs(s.a.to_vec()));
        }
        DiscreteTf::new(num, den, self.ts_s)
    }

    /// Zero-pole-gain form of the cascade, section by section (each section
    /// `(b0 z² + b1 z + b2)/(z² + a1 z + a2)`; roots at z = 0 of first-order
    /// sections cancel between numerator and denominator; a zero `b0` lowers
    /// the numerator degree, which is the section's delay).
    pub fn to_zpk(&self) -> Result<DiscreteZpk, PlantError> {
        let mut zpk = DiscreteZpk { zeros: vec![], poles: vec![], gain: 1.0 };
        for s in &self.sections {
            let num = Poly::from_coeffs(s.b.to_vec());
            let den = Poly::from_coeffs(s.a.to_vec());
            if num.is_zero() {
                return Err(PlantError::AllZero { field: "section numerator".into() });
            }
            if num.degree() > 0 {
                zpk.zeros.extend(num.roots()?);
            }
            zpk.poles.extend(den.roots()?);
            zpk.gain *= num.lead() / den.lead();
        }
        Ok(zpk)
    }

    /// The same cascade with every coefficient rounded to single precision.
    pub fn rounded_to_f32(&self) -> Sos {
        let r = |v: [f64; 3]| v.map(|x| x as f32 as f64);
        Sos {
            sections: self.sections.iter().map(|s| Section { b: r(s.b), a: r(s.a) }).collect(),
            ts_s: self.ts_s,
        }
    }

    /// Run the cascade on `input` in precision `T` (f32 or f64), with exactly
    /// the operations and order of the generated C code.
    pub fn simulate<T: Real>(&self, input: &[f64]) -> Vec<T> {
        let mut state = SosState::<T>::new(self);
        input.iter().map(|&u| state.step(T::from_f64(u))).collect()
    }
}

/// The floating-point types the cascade can run in.
pub trait Real:
    Copy
    + PartialOrd
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
{
    /// Round from f64.
    fn from_f64(v: f64) -> Self;
    /// Widen to f64.
    fn to_f64(self) -> f64;
    /// Zero.
    fn zero() -> Self;
}

impl Real for f64 {
    fn from_f64(v: f64) -> Self {
        v
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn zero() -> Self {
        0.0
    }
}

impl Real for f32 {
    fn from_f64(v: f64) -> Self {
        v as f32
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
    fn zero() -> Self {
        0.0
    }
}

/// The running state of a cascade in precision `T`: two delay registers per
/// section (transposed direct form II).
#[derive(Debug, Clone)]
pub struct SosState<T: Real> {
    coeffs: Vec<[T; 5]>,
    s: Vec<[T; 2]>,
}

impl<T: Real> SosState<T> {
    /// Zero state, coefficients rounded to `T`.
    pub fn new(sos: &Sos) -> Self {
        let coeffs: Vec<[T; 5]> =
            sos.sections.iter().map(|s| [s.b[0], s.b[1], s.b[2], s.a[1], s.a[2]].map(T::from_f64)).collect();
        let s = vec![[T::zero(); 2]; coeffs.len()];
        SosState { coeffs, s }
    }

    /// One sample: `y = b0 x + s0; s0 = b1 x − a1 y + s1; s1 = b2 x − a2 y`, section by section.
    pub fn step(&mut self, mut x: T) -> T {
        for (c, s) in self.coeffs.iter().zip(self.s.iter_mut()) {
            let y = c[0] * x + s[0];
            s[0] = c[1] * x - c[3] * y + s[1];
            s[1] = c[2] * x - c[4] * y;
            x = y;
        }
        x
    }
}

/// Agreement of the single- and double-precision cascades on a unit step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrecisionCheck {
    /// Number of samples run.
    pub samples: usize,
    /// Largest |y_f32 − y_f64| over the run.
    pub max_abs_diff: f64,
    /// That difference relative to the largest |y_f64| over the run.
    pub max_rel_diff: f64,
}

/// Run a unit step of `samples` samples through the cascade in f32 and f64.
pub fn precision_check(sos: &Sos, samples: usize) -> PrecisionCheck {
    let u = vec![1.0; samples];
    let yd = sos.simulate::<f64>(&u);
    let yf = sos.simulate::<f32>(&u);
    let max_abs_diff = yd.iter().zip(&yf).map(|(d, f)| (d - f.to_f64()).abs()).fold(0.0, f64::max);
    let scale = yd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    PrecisionCheck {
        samples,
        max_abs_diff,
        max_rel_diff: if scale > 0.0 { max_abs_diff / scale } else { 0.0 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discrete::{tustin, zoh};
    use plant::TransferFunction;

    /// The cascade equals the zero-pole-gain form it was built from (evaluated
    /// in product form, the accurate reference near z = 1).
    fn check_product(sos: &Sos, d: &crate::discrete::Discretized, tol: f64) {
        let ts = sos.ts_s;
        let d = &d.zpk;
        for k in 1..200 {
            let w = k as f64 / 200.0 * std::f64::consts::PI / ts;
            let a = sos.freq_response(w);
            let b = d.freq_response(w, ts);
            assert!((a - b).norm() <= tol * b.norm(), "w = {w}: {a} vs {b}");
        }
        // Off the unit circle too.
        for z in [Complex64::new(0.3, 0.4), Complex64::new(-2.0, 1.0), Complex64::new(1.5, 0.0)] {
            let (a, b) = (sos.eval(z), d.eval(z));
            assert!((a - b).norm() <= tol * b.norm(), "z = {z}: {a} vs {b}");
        }
    }

    #[test]
    fn pid2_tustin_sections_multiply_back() {
        let c = TransferFunction::new(
            &[220.53513857270832, 23.83468288071025, 5078.241748195495],
            &[1.0, 87.41055053689185, 1718.1934781890925, 0.0],
        )
        .unwrap();
        let d = tustin(&c, 0.002, None).unwrap();
        let sos = from_zpk(&d.zpk, 0.002).unwrap();
        assert_eq!(sos.sections.len(), 2);
        // The integrator is last and exact.
        assert_eq!(sos.sections.last().unwrap().a, [1.0, -1.0, 0.0]);
        check_product(&sos, &d, 1e-12);
        // Multiplied-out coefficients equal the discretized TF (up to the common z factor).
        let p = sos.to_tf().unwrap();
        let (pn, pd) = (p.num().coeffs(), p.den().coeffs());
        let (dn, dd) = (d.tf.normalized().num().coeffs().to_vec(), d.tf.normalized().den().coeffs().to_vec());
        for (i, v) in dd.iter().enumerate() {
            assert!((pd[i] - v).abs() < 1e-13 * 4.0, "den[{i}]: {} vs {v}", pd[i]);
        }
        for (i, v) in dn.iter().enumerate() {
            assert!((pn[i] - v).abs() < 1e-13 * dn.iter().fold(0.0f64, |m, x| m.max(x.abs())), "num[{i}]");
        }
        assert!(pd[dd.len()..].iter().all(|&v| v == 0.0));
    }

    #[test]
    fn a_section_holding_a_zero_pair_takes_no_real_zero() {
        // pi+notch from a fast `flexloop design` (issue 24's round trip):
        // Kp = 7.759, Ki = 43.44 (real zero at 5.6 rad/s), notch at 5.31 rad/s
        // with ζp = 0.555 (its poles), ζz = 0.0458 (its zeros). Under Tustin at
        // 1 ms the real zero lies nearer the notch's pole pair than the
        // integrator, but that section's numerator is full with the zero pair.
        let c = TransferFunction::new(
            &[7.7591819253417125, 47.21369245954478, 240.0120242922562, 1225.4886677452846],
            &[1.0, 5.891348773360327, 28.21043262969536, 0.0],
        )
        .unwrap();
        let d = tustin(&c, 0.001, None).unwrap();
        let sos = from_zpk(&d.zpk, 0.001).unwrap();
        assert_eq!(sos.sections.len(), 2);
        check_product(&sos, &d, 1e-9);
    }

    #[test]
    fn a_section_holding_a_zero_pair_takes_no_delay() {
        // A complex pole pair with a zero pair beside it and a real pole: the
        // one delay (2 zeros, 3 poles) belongs to the real pole's section, not
        // after the zero pair, where it would push a coefficient out.
        let c = |re: f64, im: f64| Complex64::new(re, im);
        let zpk = DiscreteZpk {
            zeros: vec![c(0.9, 0.3), c(0.9, -0.3)],
            poles: vec![c(0.85, 0.35), c(0.85, -0.35), c(0.2, 0.0)],
            gain: 2.0,
        };
        let sos = from_zpk(&zpk, 0.01).unwrap();
        for z in [c(0.3, 0.4), c(-2.0, 1.0), c(1.5, 0.0), Complex64::from_polar(1.0, 0.7)] {
            let (a, b) = (sos.eval(z), zpk.eval(z));
            assert!((a - b).norm() <= 1e-12 * b.norm(), "z = {z}: {a} vs {b}");
        }
    }

    #[test]
    fn strictly_proper_zoh_with_complex_poles_and_delay() {
        // 4th-order lightly damped plant (ZOH: 3 zeros, 4 poles → one delay).
        let g = TransferFunction::new(&[31.0], &[0.00012, 0.0005, 1.05717844, 0.2, 24.63291]).unwrap();
        let d = zoh(&g, 0.005).unwrap();
        let sos = from_zpk(&d.zpk, 0.005).unwrap();
        assert_eq!(sos.sections.len(), 2);
        check_product(&sos, &d, 1e-9);
        // Complex conjugate pairs of poles → one section each.
        for s in &sos.sections {
            assert!(s.a[2] > 0.0 && s.a[1] * s.a[1] < 4.0 * s.a[2]);
        }
    }

    #[test]
    fn odd_orders_and_double_integrator() {
        // (s+1)(s+3)/(s²(s+2)(s²+s+4)) and 1/(s+5): integrators separate, odd real pole alone.
        let c = TransferFunction::new(&[1.0, 4.0, 3.0], &[1.0, 3.0, 6.0, 8.0, 0.0, 0.0]).unwrap();
        for d in [tustin(&c, 0.01, None).unwrap(), zoh(&c, 0.01).unwrap()] {
            let sos = from_zpk(&d.zpk, 0.01).unwrap();
            let n_int = sos.sections.iter().filter(|s| s.a == [1.0, -1.0, 0.0]).count();
            assert_eq!(n_int, 2);
            check_product(&sos, &d, 1e-10);
        }
        let c = TransferFunction::new(&[2.0], &[1.0, 5.0]).unwrap();
        let d = tustin(&c, 0.01, None).unwrap();
        let sos = from_zpk(&d.zpk, 0.01).unwrap();
        assert_eq!(sos.sections.len(), 1);
        check_product(&sos, &d, 1e-14);
    }

    #[test]
    fn zpk_of_sections_round_trips() {
        let c = TransferFunction::new(&[1.0, 4.0, 3.0], &[1.0, 3.0, 6.0, 8.0, 0.0, 0.0]).unwrap();
        let d = zoh(&c, 0.01).unwrap();
        let sos = from_zpk(&d.zpk, 0.01).unwrap();
        let back = sos.to_zpk().unwrap();
        for z in [Complex64::new(0.3, 0.4), Complex64::from_polar(1.0, 0.3), Complex64::new(-2.0, 0.1)] {
            let (a, b) = (back.eval(z), d.zpk.eval(z));
            assert!((a - b).norm() < 1e-10 * b.norm(), "{a} vs {b}");
        }
    }

    #[test]
    fn step_simulation_matches_difference_equation() {
        let c = TransferFunction::new(&[220.5, 23.8, 5078.2], &[1.0, 87.4, 1718.2, 0.0]).unwrap();
        let d = tustin(&c, 0.001, None).unwrap();
        let sos = from_zpk(&d.zpk, 0.001).unwrap();
        let n = 3000;
        let y = sos.simulate::<f64>(&vec![1.0; n]);
        // Direct form of the whole TF.
        let t = d.tf.normalized();
        let (b, a) = (t.num().coeffs(), t.den().coeffs());
        let deg = a.len() - 1;
        let mut bb = vec![0.0; deg + 1 - b.len()];
        bb.extend_from_slice(b);
        let mut yd = vec![0.0; n];
        for k in 0..n {
            let mut acc = 0.0;
            for j in 0..=deg.min(k) {
                acc += bb[j];
                if j > 0 {
                    acc -= a[j] * yd[k - j];
                }
            }
            yd[k] = acc;
        }
        let scale = yd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = y.iter().zip(&yd).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
        assert!(err < 1e-10 * scale, "{err} vs scale {scale}");
        // Float vs double: dominated by the rounding of the numerator whose zeros sit
        // within 0.005 of z = 1 (relative error ≈ 6e-8/|N(1)| ≈ 3e-3 at Ts = 1 ms).
        let pc = precision_check(&sos, n);
        assert!(pc.max_rel_diff < 1e-2, "{pc:?}");
    }
}
