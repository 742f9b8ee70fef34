//! Zero exclusion of a sub-box (steps 1–3 of the method in the module doc
//! of [`super`]): the vertex polynomials of a sub-box (mapping theorem), and
//! the vertex pair test that decides, for every ω ≥ 0 at once, whether 0 is
//! outside their convex hull — screened in floating point, decided exactly.

use super::certificate::{ProofCost, SubBox};
use super::family::MultilinearFamily;
use super::{TOL_DIRECTION, TOL_TANGENT};
use plant::exact::{ComplexExactPoly, ExactPoly};
use plant::{Complex64, PlantError, Poly};

/// Polynomial with complex coefficients, ascending powers.
pub(super) type CPoly = Vec<Complex64>;

/// Real and imaginary parts of p(jω) as real polynomials in ω (ascending).
pub(super) fn jw_parts(p: &CPoly) -> (Vec<f64>, Vec<f64>) {
    let mut re = vec![0.0; p.len()];
    let mut im = vec![0.0; p.len()];
    for (i, c) in p.iter().enumerate() {
        // c·jⁱ
        let (r, m) = match i % 4 {
            0 => (c.re, c.im),
            1 => (-c.im, c.re),
            2 => (-c.re, -c.im),
            _ => (c.im, -c.re),
        };
        re[i] = r;
        im[i] = m;
    }
    (re, im)
}

pub(super) fn mul_asc(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        if *x == 0.0 {
            continue;
        }
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

fn abs_vec(a: &[f64]) -> Vec<f64> {
    a.iter().map(|x| x.abs()).collect()
}

pub(super) fn eval_c(p: &CPoly, w: f64) -> (Complex64, f64) {
    let s = Complex64::new(0.0, w);
    let mut v = Complex64::new(0.0, 0.0);
    let mut m = 0.0;
    for c in p.iter().rev() {
        v = v * s + c;
        m = m * w.abs() + c.norm();
    }
    (v, m)
}

/// Outcome of the pair test.
pub(super) enum Pair {
    /// No ω ≥ 0 where the segment between p(jω) and q(jω) contains 0.
    Clear,
    /// Not shown (a crossing, or too close to call).
    NotClear,
}

/// Vertex values p(jω), q(jω) never point in opposite directions for ω ≥ 0.
pub(super) fn pair_clear(p: &CPoly, q: &CPoly, cost: &mut ProofCost) -> Pair {
    cost.pair_tests += 1;
    let (pr, pi) = jw_parts(p);
    let (qr, qi) = jw_parts(q);
    // f = Im(p conj q) = pi·qr − pr·qi, and a bound of its rounding.
    let a = mul_asc(&pi, &qr);
    let b = mul_asc(&pr, &qi);
    let f: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
    let bound: Vec<f64> = mul_asc(&abs_vec(&pi), &abs_vec(&qr))
        .iter()
        .zip(mul_asc(&abs_vec(&pr), &abs_vec(&qi)))
        .map(|(x, y)| x + y)
        .collect();
    if f.iter().any(|v| !v.is_finite()) {
        return Pair::NotClear;
    }
    let noise = 64.0 * f64::EPSILON;
    if f.iter().zip(&bound).all(|(v, m)| v.abs() <= noise * m) {
        // p ∥ q at every ω: the test cannot separate them.
        return Pair::NotClear;
    }
    let check = |w: f64, cost: &mut ProofCost| -> bool {
        cost.candidate_frequencies += 1;
        let (vp, mp) = eval_c(p, w);
        let (vq, mq) = eval_c(q, w);
        // Rounding moves p(jω) by at most ~nε·M_p: same direction beyond
        // TOL_DIRECTION of that.
        (vp * vq.conj()).re > TOL_DIRECTION * (mp * vq.norm() + vp.norm() * mq)
    };
    // ω = 0: a candidate when f(0) is at its rounding level.
    if (f[0].abs() <= TOL_TANGENT * bound[0].max(f64::MIN_POSITIVE) || f[0] == 0.0) && !check(0.0, cost) {
        return Pair::NotClear;
    }
    // Positive roots of f: strip the exact factor ωʳ, use x = ω² when f is odd/even.
    let lo = f.iter().position(|v| *v != 0.0).unwrap_or(0);
    let core = &f[lo..];
    let even = core.iter().skip(1).step_by(2).all(|v| *v == 0.0);
    let (desc, squared): (Vec<f64>, bool) = if even && core.len() > 2 {
        (core.iter().step_by(2).rev().copied().collect(), true)
    } else {
        (core.iter().rev().copied().collect(), false)
    };
    if desc.len() <= 1 {
        return Pair::Clear;
    }
    let roots = match plant::positive_real_roots(&desc, TOL_TANGENT) {
        Some(r) => r,
        None => return Pair::NotClear,
    };
    for x in roots {
        let w = if squared { x.sqrt() } else { x };
        if !check(w, cost) {
            return Pair::NotClear;
        }
    }
    Pair::Clear
}

/// 0 lies outside the convex hull of {p_v(jω)} for every ω ≥ 0, and the
/// leading coefficients lie in one open half-plane (degree invariance).
pub(super) fn hull_clear(polys: &[CPoly], cost: &mut ProofCost) -> bool {
    let n = polys[0].len();
    if polys.iter().any(|p| p.len() != n) {
        return false;
    }
    let l0 = polys[0][n - 1];
    if polys.iter().any(|p| (p[n - 1] * l0.conj()).re <= 1e-12 * p[n - 1].norm() * l0.norm()) {
        return false;
    }
    for i in 0..polys.len() {
        for j in i + 1..polys.len() {
            if let Pair::NotClear = pair_clear(&polys[i], &polys[j], cost) {
                return false;
            }
        }
    }
    true
}

/// The multiplier axis of an extended family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Multiplier {
    /// `D + N`.
    None,
    /// `D + τ·N`, τ on the extra axis.
    Gain,
    /// `D + e^(−jθ)·N`, θ (rad) on the extra axis.
    Phase,
}

/// Scaled evaluation context: the variable is s = w0·z and each polynomial is
/// divided by a common factor (directions, which are all the test needs, are
/// unchanged by positive scaling; D and N share the factor).
pub(super) struct Ctx<'f, 'a> {
    pub(super) fam: &'f MultilinearFamily<'a>,
    pub(super) w0: f64,
    pub(super) mult: Multiplier,
}

impl Ctx<'_, '_> {
    pub(super) fn scaled(&self, p: &Poly, len: usize) -> Vec<f64> {
        // Ascending, padded to len, coefficient i scaled by w0^i.
        let c = p.coeffs();
        let mut out = vec![0.0; len];
        let mut f = 1.0;
        for (i, o) in out.iter_mut().enumerate() {
            if i < c.len() {
                *o = c[c.len() - 1 - i] * f;
            }
            f *= self.w0;
        }
        out
    }

    /// Vertex polynomials of a sub-box (params + multiplier axis if any).
    pub(super) fn vertices(&self, b: &SubBox) -> Result<Vec<CPoly>, PlantError> {
        let np = self.fam.ranges.len();
        let free: Vec<usize> = (0..np).filter(|&i| b.lo[i] < b.hi[i]).collect();
        let mut out: Vec<CPoly> = Vec::new();
        let mults: Vec<Complex64> = match self.mult {
            Multiplier::None => vec![Complex64::new(1.0, 0.0)],
            Multiplier::Gain => {
                let (a, c) = (b.lo[np], b.hi[np]);
                if a < c {
                    vec![Complex64::new(a, 0.0), Complex64::new(c, 0.0)]
                } else {
                    vec![Complex64::new(a, 0.0)]
                }
            }
            Multiplier::Phase => {
                let (a, c) = (b.lo[np], b.hi[np]);
                if a < c {
                    let mid = 0.5 * (a + c);
                    let half = 0.5 * (c - a);
                    vec![
                        Complex64::from_polar(1.0, -a),
                        Complex64::from_polar(1.0, -c),
                        Complex64::from_polar(1.0 / half.cos(), -mid),
                    ]
                } else {
                    vec![Complex64::from_polar(1.0, -a)]
                }
            }
        };
        let mut point = b.lo[..np].to_vec();
        for corner in 0..(1usize << free.len()) {
            for (bit, &ax) in free.iter().enumerate() {
                point[ax] = if corner >> bit & 1 == 1 { b.hi[ax] } else { b.lo[ax] };
            }
            let (d, n) = (self.fam.loop_at)(&point)?;
            let len = d.coeffs().len().max(n.coeffs().len());
            let ds = self.scaled(&d, len);
            let ns = self.scaled(&n, len);
            let scale = ds.iter().chain(&ns).fold(0.0f64, |m, v| m.max(v.abs()));
            let scale = if scale > 0.0 { 1.0 / scale } else { 1.0 };
            for z in &mults {
                let mut p: CPoly =
                    ds.iter().zip(&ns).map(|(x, y)| (Complex64::new(*x, 0.0) + z * y) * scale).collect();
                while p.len() > 1 && p[p.len() - 1] == Complex64::new(0.0, 0.0) {
                    p.pop();
                }
                if !out.contains(&p) {
                    out.push(p);
                }
            }
        }
        Ok(out)
    }
}

impl Ctx<'_, '_> {
    /// The vertex polynomials of a sub-box, exactly, each up to a positive
    /// factor (which changes no direction). The phase multiplier `e^(−jθ)`
    /// is parametrized by `t = tan(θ/2)` (an f64, hence exact):
    /// `e^(−jθ) = ((1 − t²) − 2jt)/(1 + t²)`, a rational point of the unit
    /// circle, and the third vertex of the triangle over the arc between
    /// `z₁` and `z₂` is the tangents' intersection `(z₁ + z₂)/(1 + Re(z₁·conj z₂))`:
    /// the triangle contains the exact arc between two exact points, and
    /// adjacent sub-boxes share their end points.
    pub(super) fn exact_vertices(&self, b: &SubBox) -> Result<Vec<ComplexExactPoly>, PlantError> {
        let np = self.fam.ranges.len();
        let c = ExactPoly::constant;
        let mut out: Vec<ComplexExactPoly> = Vec::new();
        for point in corners(b, np) {
            let (d, n) = (self.fam.exact_at)(&point)?;
            let mut push = |p: ComplexExactPoly| {
                if !out.contains(&p) {
                    out.push(p);
                }
            };
            match self.mult {
                Multiplier::None => push(ComplexExactPoly::real(d.add(&n))),
                Multiplier::Gain => {
                    push(ComplexExactPoly::real(d.add(&n.scale(b.lo[np]))));
                    if b.lo[np] < b.hi[np] {
                        push(ComplexExactPoly::real(d.add(&n.scale(b.hi[np]))));
                    }
                }
                Multiplier::Phase => {
                    let t1 = (0.5 * b.lo[np]).tan();
                    let t2 = (0.5 * b.hi[np]).tan();
                    // (1 + t²)·(D + z(t)·N) = (1 + t²)D + (1 − t²)N − 2jt·N.
                    let at = |t: f64| {
                        let t2 = c(t).mul(&c(t));
                        ComplexExactPoly {
                            re: d.mul(&c(1.0).add(&t2)).add(&n.mul(&c(1.0).sub(&t2))),
                            im: n.mul(&c(t)).scale(-2.0),
                        }
                    };
                    push(at(t1));
                    if b.lo[np] < b.hi[np] {
                        push(at(t2));
                        // With uᵢ = (1 − tᵢ²) − 2jtᵢ, nᵢ = 1 + tᵢ²: the tangents'
                        // intersection times (n₁n₂ + Re(u₁·conj u₂)) > 0 is
                        // (n₁n₂ + Re(u₁ ū₂))·D + (u₁n₂ + u₂n₁)·N.
                        let (s1, s2) = (c(t1).mul(&c(t1)), c(t2).mul(&c(t2)));
                        let (n1, n2) = (c(1.0).add(&s1), c(1.0).add(&s2));
                        let (r1, r2) = (c(1.0).sub(&s1), c(1.0).sub(&s2));
                        let re_u = r1.mul(&r2).add(&c(t1).mul(&c(t2)).scale(4.0));
                        let den = n1.mul(&n2).add(&re_u);
                        let zr = r1.mul(&n2).add(&r2.mul(&n1));
                        let zi = c(t1).mul(&n2).add(&c(t2).mul(&n1)).scale(-2.0);
                        push(ComplexExactPoly { re: d.mul(&den).add(&n.mul(&zr)), im: n.mul(&zi) });
                    }
                }
            }
        }
        Ok(out)
    }
}

/// The exact form of [`hull_clear`]: degree invariance and every vertex pair
/// decided in big-integer arithmetic ([`plant::exact`]); undecided counts as
/// not clear.
pub(super) fn exact_hull_clear(polys: &[ComplexExactPoly], cost: &mut ProofCost) -> bool {
    if !plant::exact::leading_in_open_half_plane(polys) {
        return false;
    }
    for i in 0..polys.len() {
        for j in i + 1..polys.len() {
            cost.exact_pair_tests += 1;
            if plant::exact::never_opposite_on_axis(&polys[i], &polys[j]) != Some(true) {
                return false;
            }
        }
    }
    true
}

pub(super) fn corners(b: &SubBox, np: usize) -> Vec<Vec<f64>> {
    let free: Vec<usize> = (0..np).filter(|&i| b.lo[i] < b.hi[i]).collect();
    (0..(1usize << free.len()))
        .map(|corner| {
            let mut p = b.lo[..np].to_vec();
            for (bit, &ax) in free.iter().enumerate() {
                if corner >> bit & 1 == 1 {
                    p[ax] = b.hi[ax];
                }
            }
            p
        })
        .collect()
}

pub(super) fn characteristic_frequency(fam: &MultilinearFamily) -> Result<(f64, usize), PlantError> {
    let mid: Vec<f64> = fam.ranges.iter().map(|(a, b)| 0.5 * (a + b)).collect();
    let (d, n) = (fam.loop_at)(&mid)?;
    let p = d.add(&n);
    let c = p.coeffs();
    let deg = p.degree();
    let last = c.iter().rposition(|v| *v != 0.0).unwrap_or(0);
    let low_power = deg - last;
    let w0 = if deg > low_power { (c[last] / c[0]).abs().powf(1.0 / (deg - low_power) as f64) } else { 1.0 };
    Ok((if w0.is_finite() && w0 > 0.0 { w0 } else { 1.0 }, deg))
}
