//! Warnings about a parameter the search left at a bound of its search
//! range (the optimum may lie beyond it), and their recognition among a
//! result's warnings.

use crate::structure::Structure;

/// What every warning of [`at_bound_warnings`] says, by which
/// [`is_at_bound_warning`] recognizes one among a result's warnings.
const AT_BOUND: &str = "of its search range: the optimum may lie beyond it";

/// Whether `warning` (of a result's `warnings`) is one of
/// [`at_bound_warnings`]: a parameter the search left at a bound.
pub fn is_at_bound_warning(warning: &str) -> bool {
    warning.contains(AT_BOUND)
}

/// The parameters that ended at (within 0.1 % of the search range, on the
/// parameter's search scale) a bound of their search box: the optimum may
/// lie beyond it.
pub fn at_bound_warnings(st: &dyn Structure, p: &[f64]) -> Vec<String> {
    let mut out = Vec::new();
    for (spec, &v) in st.params().iter().zip(p) {
        let (lo, hi, x) = if spec.log_scale && spec.lower > 0.0 && v > 0.0 {
            (spec.lower.ln(), spec.upper.ln(), v.ln())
        } else {
            (spec.lower, spec.upper, v)
        };
        let tol = 1e-3 * (hi - lo);
        let which = if x <= lo + tol {
            Some(("lower", spec.lower))
        } else if x >= hi - tol {
            Some(("upper", spec.upper))
        } else {
            None
        };
        if let Some((side, b)) = which {
            let unit = if spec.unit.is_empty() { String::new() } else { format!(" {}", spec.unit) };
            out.push(format!(
                "parameter {} = {}{unit} is at the {side} bound {}{unit} {AT_BOUND} (a structure with a wider range, or another structure, may do better)",
                spec.symbol,
                plant::fmt_g(v),
                plant::fmt_g(b)
            ));
        }
    }
    out
}
