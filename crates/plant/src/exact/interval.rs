//! A validated interval Routh array: the fast exact path of [`super::stability`].
//!
//! Each entry of the Routh array is enclosed in an interval `[lo, hi]` whose
//! ends are rounded outward (one ulp past the rounded-to-nearest result of
//! every operation, which encloses the exact result). When no interval of the
//! first column contains 0, the true first column has those signs and Routh's
//! theorem gives the exact number of right-half-plane roots (none on the
//! axis); otherwise the caller decides in big integers. Written by hand: four
//! operations with outward rounding are all that is needed, and the
//! interval crate of the field (`inari`) builds GMP/MPFR from C.

#[derive(Debug, Clone, Copy)]
struct Iv {
    lo: f64,
    hi: f64,
}

impl Iv {
    fn point(v: f64) -> Iv {
        Iv { lo: v, hi: v }
    }
    fn out(lo: f64, hi: f64) -> Iv {
        Iv { lo: lo.next_down(), hi: hi.next_up() }
    }
    fn sub(self, o: Iv) -> Iv {
        Iv::out(self.lo - o.hi, self.hi - o.lo)
    }
    fn mul(self, o: Iv) -> Iv {
        let p = [self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi];
        Iv::out(
            p.iter().copied().fold(f64::INFINITY, f64::min),
            p.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    }
    fn div(self, o: Iv) -> Iv {
        // o excludes 0 (checked by the caller).
        let p = [self.lo / o.lo, self.lo / o.hi, self.hi / o.lo, self.hi / o.hi];
        Iv::out(
            p.iter().copied().fold(f64::INFINITY, f64::min),
            p.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    }
    /// −1 or 1 when the interval is finite and excludes 0, else 0.
    fn sign(self) -> i32 {
        if !(self.lo.is_finite() && self.hi.is_finite()) {
            0
        } else if self.lo > 0.0 {
            1
        } else if self.hi < 0.0 {
            -1
        } else {
            0
        }
    }
}

/// Number of roots in the open right half-plane of the polynomial whose
/// descending coefficients lie in the intervals `a` (finite ends, ideally
/// scaled to magnitudes near 1), when the interval Routh array proves it
/// for every polynomial with coefficients in them (and that none has a root
/// on the jω axis); `None` otherwise.
pub(crate) fn routh_rhp(a: &[(f64, f64)]) -> Option<usize> {
    let n = a.len() - 1;
    if n == 0 {
        return Some(0);
    }
    let iv = |&(lo, hi): &(f64, f64)| Iv { lo, hi };
    let mut prev: Vec<Iv> = a.iter().step_by(2).map(iv).collect();
    let mut cur: Vec<Iv> = a.iter().skip(1).step_by(2).map(iv).collect();
    let mut first = vec![prev[0].sign()];
    for _ in 0..n {
        let s = cur.first().map_or(0, |v| v.sign());
        if s == 0 {
            return None;
        }
        first.push(s);
        // next[j] = prev[j+1] − prev[0]·cur[j+1]/cur[0].
        let next: Vec<Iv> = (0..prev.len().saturating_sub(1))
            .map(|j| {
                let c = cur.get(j + 1).copied().unwrap_or(Iv::point(0.0));
                prev[j + 1].sub(prev[0].mul(c).div(cur[0]))
            })
            .collect();
        prev = cur;
        cur = next;
        if first.len() == n + 1 {
            break;
        }
    }
    if first.len() != n + 1 || first.contains(&0) {
        return None;
    }
    Some(first.windows(2).filter(|w| w[0] != w[1]).count())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(a: &[f64]) -> Vec<(f64, f64)> {
        a.iter().map(|&v| (v, v)).collect()
    }

    #[test]
    fn routh_counts() {
        assert_eq!(routh_rhp(&pts(&[1.0, 3.0, 3.0, 1.0])), Some(0));
        assert_eq!(routh_rhp(&pts(&[1.0, 3.0, 3.0, 11.0])), Some(2));
        assert_eq!(routh_rhp(&pts(&[1.0, -1.0])), Some(1));
        // (s + 3)(s² + 3): a root on the axis, a zero row: left to the exact path.
        assert_eq!(routh_rhp(&pts(&[1.0, 3.0, 3.0, 9.0])), None);
        // s³ + s² + s + (1 ± 1e-8): decided by the intervals.
        assert_eq!(routh_rhp(&pts(&[1.0, 1.0, 1.0, 1.00000001])), Some(2));
        assert_eq!(routh_rhp(&pts(&[1.0, 1.0, 1.0, 0.99999999])), Some(0));
        // An interval coefficient straddling the boundary c = 1: undecided.
        assert_eq!(routh_rhp(&[(1.0, 1.0), (1.0, 1.0), (1.0, 1.0), (0.999, 1.001)]), None);
    }
}
