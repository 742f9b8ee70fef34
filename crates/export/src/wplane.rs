//! The two maps from export's own discrete types (a z-domain transfer
//! function and a cascade of second-order sections) into the w-plane of
//! [`plant::sampled::wplane`], where the sampled loop is analysed.

use plant::sampled::wplane::{z_polys_w, TPoly, WTf};

use crate::discrete::DiscreteTf;
use crate::sos::Sos;

/// A discrete transfer function with its f64 coefficients in the w-plane.
pub fn z_tf_w(tf: &DiscreteTf) -> WTf {
    z_polys_w(tf.num().coeffs(), tf.den().coeffs(), tf.ts_s())
}

/// A cascade of sections with its f64 coefficients in the w-plane: each
/// section `(b0 z² + b1 z + b2)/(z² + a1 z + a2)` exactly (a common factor z
/// of a first-order section is cancelled).
pub fn sos_w(sos: &Sos) -> WTf {
    let mut acc = WTf { num: TPoly::exact(&[1.0]), den: TPoly::exact(&[1.0]), ts_s: sos.ts_s };
    for s in &sos.sections {
        let (b, a): (Vec<f64>, Vec<f64>) = if s.b[2] == 0.0 && s.a[2] == 0.0 {
            (s.b[..2].to_vec(), s.a[..2].to_vec())
        } else {
            (s.b.to_vec(), s.a.to_vec())
        };
        acc = acc.series(&z_polys_w(&b, &a, sos.ts_s));
    }
    acc
}

/// `a + b` (two controllers on one input, in parallel): `(na·db + nb·da)/(da·db)`.
pub fn parallel(a: &WTf, b: &WTf) -> WTf {
    WTf { num: a.num.mul(&b.den).add(&b.num.mul(&a.den)), den: a.den.mul(&b.den), ts_s: a.ts_s }
}

#[cfg(test)]
mod tests {
    use plant::sampled::wplane::zoh_w;
    use plant::TransferFunction;

    fn tf(n: &[f64], d: &[f64]) -> TransferFunction {
        TransferFunction::new(n, d).unwrap()
    }

    #[test]
    fn zoh_matches_the_z_domain_route_at_moderate_ts() {
        let g = tf(&[31.0], &[0.00012, 0.0005, 1.05717844, 0.2, 24.63291]);
        let t = 0.005;
        let old = crate::discrete::zoh(&g, t).unwrap();
        let w = zoh_w(&g, t).unwrap();
        for k in 1..60 {
            let om = k as f64 / 60.0 * std::f64::consts::PI / t;
            let (a, b) = (w.freq_response(om), old.zpk.freq_response(om, t));
            assert!((a - b).norm() <= 1e-9 * b.norm(), "{om}: {a} vs {b}");
        }
    }
}
