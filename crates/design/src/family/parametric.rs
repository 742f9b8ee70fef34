//! [`PlantFamily::parametric`]: a plant whose coefficients are expressions
//! in named parameters ([`CoeffExpr`]).

use super::{ExactPlantMember, FamilyParameter, ParameterEntry, PlantFamily, PlantMember, Signal};
use crate::expr::CoeffExpr;
use plant::exact::ExactPoly;
use plant::{PlantError, Poly};
use std::sync::Arc;

/// Most parameters whose box vertices are enumerated to check the sign of
/// the leading denominator coefficient (2^n vertices).
const MAX_VERTEX_PARAMETERS: usize = 16;

/// The plant's polynomials over its common denominator, coefficients
/// descending, over the family's parameters.
struct Polys {
    den: Vec<CoeffExpr>,
    num: Vec<CoeffExpr>,
    disturbance: Vec<CoeffExpr>,
}

impl PlantFamily {
    /// The plant `num(s; p)/den(s; p)` whose coefficients (descending
    /// powers) are expressions in the parameters `parameters` = (name,
    /// (lo, hi)) (in the order the members take their values), with the
    /// disturbance entering through `disturbance` = (numerator, denominator)
    /// of the open-loop transfer function from d to the output, or, without
    /// it, at the plant input (`Gd = G`). The expressions may be parsed
    /// over any list of names that contains every parameter they use.
    ///
    /// The members are written over one common denominator (module doc):
    /// when the disturbance's denominator is the plant's (the same
    /// polynomial in s and the parameters, however written) its numerator is
    /// used as is; otherwise the common denominator is `den·den_d`, the
    /// numerators `num·den_d` and `num_d·den`, multiplied out exactly. The
    /// poles of `den_d` then become poles of the plant, uncontrollable from
    /// u: they enter every closed loop's characteristic polynomial, so an
    /// unstable or marginal disturbance model makes every loop so.
    ///
    /// The entry ([`ParameterEntry`]) is `Fixed` without parameters,
    /// `Multilinear` when every coefficient of the common denominator and
    /// of both numerators (after any multiplication above) is of degree ≤ 1
    /// in each parameter, `General` otherwise.
    ///
    /// Checks, each error naming the field: every range finite with
    /// `lo ≤ hi`, the names distinct; the leading coefficients of `den` and
    /// `den_d` not identically zero; the numerators, without their
    /// identically zero leading coefficients, of degree at most their
    /// denominators' (for every parameter value, not only at one point);
    /// the member at the centre of the box computable; and, when it is
    /// multilinear, the leading coefficient of the common denominator of one
    /// strict sign over the whole box (checked exactly at its vertices, up
    /// to 16 parameters): the plant's degree never drops. A general leading
    /// coefficient is not checked between points: a member where it vanishes
    /// has a lower degree, or is refused as improper.
    pub fn parametric(
        num: &[CoeffExpr],
        den: &[CoeffExpr],
        disturbance: Option<(&[CoeffExpr], &[CoeffExpr])>,
        parameters: &[(String, (f64, f64))],
    ) -> Result<PlantFamily, PlantError> {
        let params = check_parameters(parameters)?;
        let names: Vec<&str> = parameters.iter().map(|(n, _)| n.as_str()).collect();
        let num = numerator(num, &names, "plant.num")?;
        let den = denominator(den, &names, "plant.den")?;
        check_proper(&num, &den, "plant")?;
        let polys = match disturbance {
            None => Polys { disturbance: num.clone(), num, den },
            Some((dn, dd)) => {
                let dn = numerator(dn, &names, "plant.disturbance.num")?;
                let dd = denominator(dd, &names, "plant.disturbance.den")?;
                check_proper(&dn, &dd, "plant.disturbance")?;
                if dd.len() == den.len() && dd.iter().zip(&den).all(|(a, b)| a.same_polynomial(b)) {
                    Polys { den, num, disturbance: dn }
                } else {
                    Polys {
                        den: product(&den, &dd, "plant.den·plant.disturbance.den", &names)?,
                        num: product(&num, &dd, "plant.num·plant.disturbance.den", &names)?,
                        disturbance: product(&dn, &den, "plant.disturbance.num·plant.den", &names)?,
                    }
                }
            }
        };
        // Multilinear in the varied parameters: a parameter held at one value
        // (a degenerate range) may enter with any degree.
        let varied: Vec<&str> =
            parameters.iter().filter(|(_, (a, b))| a < b).map(|(n, _)| n.as_str()).collect();
        let mut general = [&polys.den, &polys.num, &polys.disturbance]
            .iter()
            .flat_map(|l| l.iter())
            .find(|c| !c.is_multilinear_in(&varied))
            .map(|c| {
                let (name, degree) =
                    varied.iter().map(|n| (*n, c.degree_in(n))).max_by_key(|(_, d)| *d).unwrap_or(("", 0));
                format!("{} = {:?} is of degree {degree} in {name}", c.label(), c.source())
            });
        // The proof needs the plant's degree constant over the box: a
        // leading coefficient that vanishes somewhere in it (between listed
        // values, say) leaves the box to the grid, saying why.
        if general.is_none() && !params.is_empty() {
            if let Err(e) = check_leading_sign(&polys.den[0], &params) {
                general = Some(e.to_string());
            }
        }
        let entry = if params.is_empty() {
            ParameterEntry::Fixed
        } else if general.is_none() {
            ParameterEntry::Multilinear
        } else {
            ParameterEntry::General
        };
        let polys = Arc::new(polys);
        let (fp, ep) = (polys.clone(), polys.clone());
        let (fnames, enames) = (params.clone(), params.clone());
        let family = PlantFamily {
            input: Signal::new("plant input u", ""),
            outputs: vec![Signal::new("plant output y", "")],
            parameters: params,
            entry,
            general_reason: if entry == ParameterEntry::General { general } else { None },
            member_at: Arc::new(move |p: &[f64]| {
                check_values(&fnames, p)?;
                let at = |l: &[CoeffExpr], field: &str| {
                    Poly::new(field, &l.iter().map(|c| c.eval(p)).collect::<Vec<_>>())
                };
                PlantMember::new(
                    at(&fp.den, "plant.den")?,
                    vec![at(&fp.num, "plant.num")?],
                    vec![at(&fp.disturbance, "plant.disturbance.num")?],
                )
            }),
            exact_at: Arc::new(move |p: &[f64]| {
                check_values(&enames, p)?;
                Ok(ExactPlantMember { den: exact_at(&ep.den, p), measured: vec![exact_at(&ep.num, p)] })
            }),
        };
        let centre: Vec<f64> = family.parameters.iter().map(|q| q.range.0 / 2.0 + q.range.1 / 2.0).collect();
        family.member(&centre)?;
        Ok(family)
    }
}

fn check_parameters(parameters: &[(String, (f64, f64))]) -> Result<Vec<FamilyParameter>, PlantError> {
    let mut out: Vec<FamilyParameter> = Vec::with_capacity(parameters.len());
    for (name, (a, b)) in parameters {
        if out.iter().any(|q| q.name == *name) {
            return Err(PlantError::Invalid {
                field: format!("models.{name}"),
                message: "given twice".into(),
            });
        }
        plant::check_finite(&format!("models.{name}.from"), *a)?;
        plant::check_finite(&format!("models.{name}.to"), *b)?;
        if a > b {
            return Err(PlantError::OutOfRange {
                field: format!("models.{name}.from"),
                value: *a,
                requirement: format!("must be <= models.{name}.to = {b}"),
            });
        }
        out.push(FamilyParameter { name: name.clone(), range: (*a, *b) });
    }
    Ok(out)
}

/// `list` over `names`, without its identically zero leading coefficients.
fn numerator(list: &[CoeffExpr], names: &[&str], field: &str) -> Result<Vec<CoeffExpr>, PlantError> {
    if list.is_empty() {
        return Err(PlantError::Empty { field: field.into() });
    }
    let first =
        list.iter().position(|c| !c.is_zero()).ok_or_else(|| PlantError::AllZero { field: field.into() })?;
    Ok(list[first..].iter().map(|c| c.with_parameters(names)).collect::<Result<_, _>>()?)
}

/// `list` over `names`; its leading coefficient must not be identically zero.
fn denominator(list: &[CoeffExpr], names: &[&str], field: &str) -> Result<Vec<CoeffExpr>, PlantError> {
    let out = numerator(list, names, field)?;
    if list[0].is_zero() {
        return Err(PlantError::Invalid {
            field: list[0].label().into(),
            message: format!("the leading coefficient {:?} is identically zero", list[0].source()),
        });
    }
    Ok(out)
}

fn check_proper(num: &[CoeffExpr], den: &[CoeffExpr], field: &str) -> Result<(), PlantError> {
    if num.len() > den.len() {
        return Err(PlantError::Improper {
            field: field.into(),
            num_degree: num.len() - 1,
            den_degree: den.len() - 1,
        });
    }
    Ok(())
}

/// The product of two polynomials in s, exactly, coefficient `[k]` labelled
/// `label[k]`.
fn product(
    a: &[CoeffExpr],
    b: &[CoeffExpr],
    label: &str,
    names: &[&str],
) -> Result<Vec<CoeffExpr>, PlantError> {
    let mut out = Vec::with_capacity(a.len() + b.len() - 1);
    for k in 0..a.len() + b.len() - 1 {
        let l = format!("{label}[{k}]");
        let mut sum = CoeffExpr::number(&l, 0.0, names)?;
        for i in k.saturating_sub(b.len() - 1)..=k.min(a.len() - 1) {
            sum = sum.plus(&a[i].times(&b[k - i], &l)?, &l)?;
        }
        out.push(sum);
    }
    Ok(out)
}

fn check_values(parameters: &[FamilyParameter], p: &[f64]) -> Result<(), PlantError> {
    for (q, &v) in parameters.iter().zip(p) {
        plant::check_finite(&q.name, v)?;
    }
    Ok(())
}

/// The polynomial in s with the coefficients `list` (descending) at `p`, exactly.
fn exact_at(list: &[CoeffExpr], p: &[f64]) -> ExactPoly {
    let n = list.len();
    list.iter()
        .enumerate()
        .fold(ExactPoly::zero(), |acc, (i, c)| acc.add(&c.eval_exact(p).shift_up(n - 1 - i)))
}

/// A multilinear `lead` takes its extremes over the box at vertices: one
/// strict sign at all of them is one over the box.
fn check_leading_sign(lead: &CoeffExpr, parameters: &[FamilyParameter]) -> Result<(), PlantError> {
    let n = parameters.len();
    if n > MAX_VERTEX_PARAMETERS || lead.is_constant() {
        return Ok(());
    }
    let vertex = |bits: usize| -> Vec<f64> {
        parameters
            .iter()
            .enumerate()
            .map(|(i, q)| if bits >> i & 1 == 1 { q.range.1 } else { q.range.0 })
            .collect()
    };
    let first = lead.eval_exact(&vertex(0)).coeff_sign(0);
    for bits in 0..1usize << n {
        let v = vertex(bits);
        let s = lead.eval_exact(&v).coeff_sign(0);
        if s == 0 || s != first {
            let at: Vec<String> =
                parameters.iter().zip(&v).map(|(q, x)| format!("{} = {x}", q.name)).collect();
            return Err(PlantError::Invalid {
                field: lead.label().into(),
                message: format!(
                    "the leading coefficient of the denominator, {:?}, is {} at {} and {} at the first vertex: it vanishes in the parameter box, where the plant's degree would drop",
                    lead.source(),
                    lead.eval(&v),
                    at.join(", "),
                    lead.eval(&vertex(0))
                ),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant::TransferFunction;

    fn list(field: &str, items: &[&str], names: &[&str]) -> Vec<CoeffExpr> {
        let one = |i: usize, s: &str| CoeffExpr::parse(&format!("{field}[{i}]"), s, names).unwrap();
        items.iter().enumerate().map(|(i, s)| one(i, s)).collect()
    }

    fn k_range(lo: f64, hi: f64) -> Vec<(String, (f64, f64))> {
        vec![("k".to_string(), (lo, hi))]
    }

    /// The ACC two-mass benchmark P = k/(s²(s² + 2k)), Pd = (s² + k)/(s²(s² + 2k)).
    fn acc() -> PlantFamily {
        let names = ["k"];
        let mut den = list("plant.den", &["1", "0", "2*k"], &names);
        den.extend([
            CoeffExpr::number("plant.den[3]", 0.0, &names).unwrap(),
            CoeffExpr::number("plant.den[4]", 0.0, &names).unwrap(),
        ]);
        let dden = list("plant.disturbance.den", &["1", "0", "k + k", "0", "0"], &names);
        let dnum = list("plant.disturbance.num", &["1", "0", "k"], &names);
        let num = list("plant.num", &["k"], &names);
        PlantFamily::parametric(&num, &den, Some((&dnum, &dden)), &k_range(0.5, 2.0)).unwrap()
    }

    fn same(a: &ExactPoly, b: &ExactPoly) -> bool {
        a.sub(b).is_zero()
    }

    #[test]
    fn the_acc_benchmark_family_is_its_transfer_functions_at_each_k_and_exact_members_agree() {
        let fam = acc();
        assert_eq!(fam.entry, ParameterEntry::Multilinear);
        assert_eq!(fam.ranges(), vec![(0.5, 2.0)]);
        for k in [0.5, 1.0, 2.0] {
            let m = fam.member(&[k]).unwrap();
            let den = [1.0, 0.0, 2.0 * k, 0.0, 0.0];
            assert_eq!(m.controlled().unwrap(), TransferFunction::new(&[k], &den).unwrap());
            assert_eq!(m.disturbance(), [Poly::from_coeffs(vec![1.0, 0.0, k])]);
            let e = fam.exact_member(&[k]).unwrap();
            assert_eq!(e.den.to_f64_desc(), m.den().coeffs());
            assert_eq!(e.measured[0].to_f64_desc(), m.measured()[0].coeffs());
            assert!(same(&e.den, &ExactPoly::from_f64_desc("d", &den).unwrap()));
            assert!(same(&e.measured[0], &ExactPoly::constant(k)));
        }
        let e = fam.member(&[f64::NAN]).unwrap_err().to_string();
        assert!(e.starts_with("k:"), "{e}");
    }

    #[test]
    fn the_entry_is_fixed_multilinear_or_general_as_the_common_denominators_coefficients_are() {
        let names = ["k"];
        let num = list("plant.num", &["k"], &names);
        // No parameter: fixed, disturbance at the input.
        let fixed = PlantFamily::parametric(&list("n", &["2"], &[]), &list("d", &["1", "3"], &[]), None, &[])
            .unwrap();
        assert_eq!(fixed.entry, ParameterEntry::Fixed);
        let m = fixed.member(&[]).unwrap();
        assert_eq!(m.controlled().unwrap(), TransferFunction::new(&[2.0], &[1.0, 3.0]).unwrap());
        assert_eq!(m.disturbance(), m.measured());
        // A square in the denominator: general.
        let den = list("plant.den", &["1", "k^2"], &names);
        assert_eq!(
            PlantFamily::parametric(&num, &den, None, &k_range(1.0, 2.0)).unwrap().entry,
            ParameterEntry::General
        );
        // Another disturbance denominator: multiplied out over the common one.
        let den = list("plant.den", &["1", "0", "2*k", "0", "0"], &names);
        let dnum = list("plant.disturbance.num", &["1"], &names);
        let fam = |dden: &[&str]| {
            let dden = list("plant.disturbance.den", dden, &names);
            PlantFamily::parametric(&num, &den, Some((&dnum, &dden)), &k_range(0.5, 2.0)).unwrap()
        };
        let f = fam(&["1", "3"]);
        assert_eq!(f.entry, ParameterEntry::Multilinear);
        let m = f.member(&[2.0]).unwrap();
        assert_eq!(m.den(), &Poly::from_coeffs(vec![1.0, 3.0, 4.0, 12.0, 0.0, 0.0]));
        assert_eq!(m.measured(), [Poly::from_coeffs(vec![2.0, 6.0])]);
        assert_eq!(m.disturbance(), [Poly::from_coeffs(vec![1.0, 0.0, 4.0, 0.0, 0.0])]);
        let f = fam(&["1", "k"]);
        assert_eq!(f.entry, ParameterEntry::General, "2k² in s²");
        assert_eq!(f.member(&[2.0]).unwrap().den(), &Poly::from_coeffs(vec![1.0, 2.0, 4.0, 8.0, 0.0, 0.0]));
        let e = f.exact_member(&[2.0]).unwrap();
        assert_eq!(e.den.to_f64_desc(), [1.0, 2.0, 4.0, 8.0, 0.0, 0.0]);
    }

    #[test]
    fn bad_families_are_refused_naming_the_field() {
        let names = ["k"];
        let num = list("plant.num", &["k"], &names);
        let den = list("plant.den", &["1", "k"], &names);
        let err = |n: &[CoeffExpr], d: &[CoeffExpr], p: &[(String, (f64, f64))]| {
            PlantFamily::parametric(n, d, None, p).unwrap_err().to_string()
        };
        let e = err(&num, &den, &k_range(2.0, 1.0));
        assert!(e.starts_with("models.k.from: value 2 is invalid (must be <= models.k.to = 1)"), "{e}");
        assert!(err(&num, &den, &k_range(1.0, f64::INFINITY)).starts_with("models.k.to:"));
        let twice = [("k".to_string(), (1.0, 2.0)), ("k".to_string(), (1.0, 2.0))];
        assert!(err(&num, &den, &twice).contains("models.k: given twice"));
        let e = err(&num, &list("plant.den", &["k - k", "1"], &names), &k_range(1.0, 2.0));
        assert!(e.starts_with("plant.den[0]: the leading coefficient \"k - k\" is identically zero"), "{e}");
        let e = err(&list("plant.num", &["0", "1", "k", "1"], &names), &den, &k_range(1.0, 2.0));
        assert!(
            e.contains("plant: improper") && e.contains("numerator degree 2 > denominator degree 1"),
            "{e}"
        );
        assert!(err(&list("plant.num", &["k - k"], &names), &den, &k_range(1.0, 2.0))
            .contains("plant.num: all coefficients are zero"));
        let other = list("plant.num", &["q"], &["k", "q"]);
        let e = err(&other, &den, &k_range(1.0, 2.0));
        assert!(
            e.starts_with("plant.num[0]: \"q\"")
                && e.contains("uses the parameter q, which is not among (k)"),
            "{e}"
        );
        // A leading coefficient that changes sign in the box: the family is
        // built (its members at the listed or grid points are plants) but
        // the proof does not apply, and says why.
        let f = PlantFamily::parametric(
            &num,
            &list("plant.den", &["k - 1", "1"], &names),
            None,
            &k_range(0.5, 2.0),
        )
        .unwrap();
        assert_eq!(f.entry, ParameterEntry::General);
        let why = f.general_reason.as_deref().unwrap_or("");
        assert!(
            why.starts_with(
                "plant.den[0]: the leading coefficient of the denominator, \"k - 1\", is 1 at k = 2"
            ),
            "{why}"
        );
        // Named after their own field: the disturbance's.
        let dnum = list("plant.disturbance.num", &["1", "1", "1"], &names);
        let e = PlantFamily::parametric(&num, &den, Some((&dnum, &den)), &k_range(1.0, 2.0))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("plant.disturbance: improper"), "{e}");
    }
}
