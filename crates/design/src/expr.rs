//! Coefficient expressions of a parametric plant ([`CoeffExpr`]): a number
//! or a string such as `"2*k"` or `"(k + 1)^2/4"`, read as a polynomial in
//! named parameters.
//!
//! Grammar (whitespace ignored):
//! ```text
//! expr    := term (("+" | "-") term)*
//! term    := unary (("*" | "/") unary)*
//! unary   := ("-" | "+") unary | power
//! power   := primary (("^" | "**") DIGITS)?
//! primary := NUMBER | NAME | "(" expr ")"
//! ```
//! NUMBER is `12`, `1.5`, `.5`, `5.`, `1e-3`; NAME is
//! `[A-Za-z_][A-Za-z0-9_]*` and must be one of the given parameters. `-k^2`
//! is `-(k^2)`; a power of a power (`k^2^3`) must be parenthesized; the
//! exponent is a non-negative integer literal (at most [`MAX_EXPONENT`]);
//! `/` divides by a constant expression only.
//!
//! Exactness: each number is the `f64` it parses to, and `+ − * ^` are
//! carried out exactly on those binary values (dyadic rationals,
//! [`ExactPoly`]), so the expansion's coefficients, its degrees and its
//! multilinearity are exact properties of what was written. A division by a
//! power of two is exact too; any other division `a/c` divides each
//! coefficient of `a`, rounded to `f64`, by `c`, rounded to `f64`, in one
//! `f64` division ([`CoeffExpr::divisions_rounded`] tells when that rounded
//! anything). The expression *is* the resulting polynomial: [`CoeffExpr::eval`]
//! evaluates it in floating point, [`CoeffExpr::eval_exact`] exactly.
//!
//! Errors ([`ExprError`]) name the coefficient (a label the caller gives,
//! e.g. `plant.den[2]`), quote the expression, and give the 1-based
//! character position and what was expected there. No input makes the
//! parser panic; sizes are bounded ([`MAX_FACTORS`], [`MAX_TERMS`],
//! [`MAX_DEPTH`]) so that none makes it run away either.

use plant::exact::ExactPoly;
use plant::PlantError;
use std::collections::BTreeMap;
use std::fmt;

mod parse;
use parse::Parser;

/// Largest exponent of `^`.
pub const MAX_EXPONENT: u32 = 64;
/// Largest number of factors (numbers and parameters) in one product of
/// the expansion, e.g. `(2*k)^3` has 6; bounds the degrees and the exact
/// coefficients' size.
pub const MAX_FACTORS: u32 = 256;
/// Largest number of monomials in an expansion.
pub const MAX_TERMS: usize = 4096;
/// Deepest nesting of parentheses and unary signs.
pub const MAX_DEPTH: usize = 100;

/// A coefficient expression that cannot be read (module doc).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExprError {
    /// The coefficient's label, e.g. `plant.den[2]`.
    pub coefficient: String,
    /// The expression as written.
    pub expression: String,
    /// 1-based character position of the problem (one past the last
    /// character when the expression ends too early).
    pub position: usize,
    /// What is wrong, and what was expected.
    pub message: String,
}

impl fmt::Display for ExprError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {:?} at character {}: {}",
            self.coefficient, self.expression, self.position, self.message
        )
    }
}

impl std::error::Error for ExprError {}

impl From<ExprError> for PlantError {
    fn from(e: ExprError) -> PlantError {
        PlantError::Invalid {
            field: e.coefficient,
            message: format!("{:?} at character {}: {}", e.expression, e.position, e.message),
        }
    }
}

/// One monomial `c·Πᵢ pᵢ^eᵢ`.
#[derive(Debug, Clone, PartialEq)]
struct Term {
    exponents: Vec<u32>,
    /// The exact coefficient (a constant, never zero).
    exact: ExactPoly,
    /// It rounded to `f64`.
    value: f64,
}

/// A coefficient: a polynomial in named parameters with exact dyadic
/// coefficients (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct CoeffExpr {
    label: String,
    source: String,
    parameters: Vec<String>,
    /// Sorted by exponents, no zero coefficient.
    terms: Vec<Term>,
    rounded: bool,
}

/// The sparse polynomial while it is built: exponents → exact coefficient.
type Map = BTreeMap<Vec<u32>, ExactPoly>;

/// `a = b` as numbers ([`ExactPoly`]'s `==` compares representations).
fn same(a: &ExactPoly, b: &ExactPoly) -> bool {
    a.sub(b).is_zero()
}

fn round(c: &ExactPoly) -> f64 {
    c.to_f64_desc().first().copied().unwrap_or(0.0)
}

impl CoeffExpr {
    /// The coefficient `source` (module doc for the grammar), labelled
    /// `label` in errors, over `parameters` (the names it may use; values
    /// are later given in this order).
    pub fn parse<S: AsRef<str>>(label: &str, source: &str, parameters: &[S]) -> Result<CoeffExpr, ExprError> {
        let names: Vec<String> = parameters.iter().map(|s| s.as_ref().to_string()).collect();
        let chars: Vec<char> = source.chars().collect();
        let mut p = Parser { label, source, chars: &chars, pos: 0, names: &names, depth: 0, rounded: false };
        let v = p.expr()?;
        p.skip_ws();
        if p.pos < chars.len() {
            let msg = if chars[p.pos] == ')' {
                "unmatched \")\"".to_string()
            } else {
                format!(
                    "expected an operator (+ - * / ^) or the end of the expression, found {}",
                    p.describe_here()
                )
            };
            return Err(p.err_at(p.pos, msg));
        }
        let rounded = p.rounded;
        Ok(CoeffExpr::from_map(label, source, names, v.map, rounded))
    }

    /// The constant coefficient `v` (a number in the file), over
    /// `parameters`; `v` must be finite.
    pub fn number<S: AsRef<str>>(label: &str, v: f64, parameters: &[S]) -> Result<CoeffExpr, ExprError> {
        let names: Vec<String> = parameters.iter().map(|s| s.as_ref().to_string()).collect();
        if !v.is_finite() {
            return Err(ExprError {
                coefficient: label.into(),
                expression: v.to_string(),
                position: 1,
                message: "expected a finite number".into(),
            });
        }
        let n = names.len();
        Ok(CoeffExpr::from_map(label, &v.to_string(), names, constant(n, v), false))
    }

    fn from_map(label: &str, source: &str, parameters: Vec<String>, map: Map, rounded: bool) -> CoeffExpr {
        let terms = map
            .into_iter()
            .filter(|(_, c)| !c.is_zero())
            .map(|(exponents, exact)| Term { value: round(&exact), exponents, exact })
            .collect();
        CoeffExpr { label: label.into(), source: source.into(), parameters, terms, rounded }
    }

    fn map(&self) -> Map {
        self.terms.iter().map(|t| (t.exponents.clone(), t.exact.clone())).collect()
    }

    /// The label errors name, e.g. `plant.den[2]`.
    pub fn label(&self) -> &str {
        &self.label
    }

    /// The expression as written (a number's shortest decimal form).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The parameters, in the order [`CoeffExpr::eval`] takes their values.
    pub fn parameters(&self) -> &[String] {
        &self.parameters
    }

    /// True when some division rounded (module doc): the polynomial is then
    /// the one with the rounded quotients.
    pub fn divisions_rounded(&self) -> bool {
        self.rounded
    }

    /// The value at `values` (one per parameter, in order; a missing value
    /// gives NaN), in floating point: `Σ c·Π pᵢ^eᵢ` with each coefficient
    /// rounded to `f64`.
    pub fn eval(&self, values: &[f64]) -> f64 {
        let mut sum = 0.0;
        for t in &self.terms {
            let mut v = t.value;
            for (i, &e) in t.exponents.iter().enumerate() {
                if e > 0 {
                    v *= values.get(i).copied().unwrap_or(f64::NAN).powi(e as i32);
                }
            }
            sum += v;
        }
        sum
    }

    /// The value at `values`, exactly, as a constant [`ExactPoly`]. The
    /// values must be finite, one per parameter ([`ExactPoly::constant`]
    /// takes anything else as 0).
    pub fn eval_exact(&self, values: &[f64]) -> ExactPoly {
        let xs: Vec<ExactPoly> = (0..self.parameters.len())
            .map(|i| ExactPoly::constant(values.get(i).copied().unwrap_or(0.0)))
            .collect();
        let mut sum = ExactPoly::zero();
        for t in &self.terms {
            let mut v = t.exact.clone();
            for (x, &e) in xs.iter().zip(&t.exponents) {
                for _ in 0..e {
                    v = v.mul(x);
                }
            }
            sum = sum.add(&v);
        }
        sum
    }

    /// The degree in the parameter `param` (0 for a name it does not use).
    pub fn degree_in(&self, param: &str) -> u32 {
        match self.parameters.iter().position(|p| p == param) {
            Some(i) => self.terms.iter().map(|t| t.exponents[i]).max().unwrap_or(0),
            None => 0,
        }
    }

    /// True when every monomial has degree ≤ 1 in each parameter (affine in
    /// each separately, e.g. `2*k + k*m`).
    pub fn is_multilinear(&self) -> bool {
        self.terms.iter().all(|t| t.exponents.iter().all(|&e| e <= 1))
    }

    /// True when it is of degree ≤ 1 in each of the parameters `names` (the
    /// others may enter with any degree): multilinear in those.
    pub fn is_multilinear_in(&self, names: &[&str]) -> bool {
        names.iter().all(|n| self.degree_in(n) <= 1)
    }

    /// True when it uses no parameter.
    pub fn is_constant(&self) -> bool {
        self.terms.iter().all(|t| t.exponents.iter().all(|&e| e == 0))
    }

    /// True when it is identically zero (e.g. `k - k`).
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// True when `self` and `other` are the same polynomial over the same
    /// parameters (whatever their labels and how they are written).
    pub fn same_polynomial(&self, other: &CoeffExpr) -> bool {
        self.parameters == other.parameters
            && self.terms.len() == other.terms.len()
            && self
                .terms
                .iter()
                .zip(&other.terms)
                .all(|(a, b)| a.exponents == b.exponents && same(&a.exact, &b.exact))
    }

    /// The same polynomial over the parameters `names` (in their order),
    /// which must include every parameter it uses; the error names the one
    /// missing.
    pub fn with_parameters<S: AsRef<str>>(&self, names: &[S]) -> Result<CoeffExpr, ExprError> {
        let names: Vec<String> = names.iter().map(|s| s.as_ref().to_string()).collect();
        let mut index = Vec::with_capacity(self.parameters.len());
        for p in &self.parameters {
            let at = names.iter().position(|n| n == p);
            if at.is_none() && self.degree_in(p) > 0 {
                return Err(
                    self.whole(format!("uses the parameter {p}, which is not among ({})", names.join(", ")))
                );
            }
            index.push(at);
        }
        let map = self
            .terms
            .iter()
            .map(|t| {
                let mut e = vec![0; names.len()];
                for (i, at) in index.iter().enumerate() {
                    if let Some(j) = *at {
                        e[j] = t.exponents[i];
                    }
                }
                (e, t.exact.clone())
            })
            .collect();
        Ok(CoeffExpr::from_map(&self.label, &self.source, names, map, self.rounded))
    }

    /// `self · other`, exactly, labelled `label` (over the same parameters;
    /// errors when the expansion is too large or they differ).
    pub fn times(&self, other: &CoeffExpr, label: &str) -> Result<CoeffExpr, ExprError> {
        self.check_same_parameters(other)?;
        let source = format!("({})*({})", self.source, other.source);
        let map = mul(&self.map(), &other.map()).map_err(|m| self.whole(m))?;
        Ok(CoeffExpr::from_map(label, &source, self.parameters.clone(), map, self.rounded || other.rounded))
    }

    /// `self + other`, exactly, labelled `label` (over the same parameters).
    pub fn plus(&self, other: &CoeffExpr, label: &str) -> Result<CoeffExpr, ExprError> {
        self.check_same_parameters(other)?;
        let source = format!("{} + {}", self.source, other.source);
        let map = add(self.map(), &other.map(), false);
        Ok(CoeffExpr::from_map(label, &source, self.parameters.clone(), map, self.rounded || other.rounded))
    }

    fn check_same_parameters(&self, other: &CoeffExpr) -> Result<(), ExprError> {
        if self.parameters != other.parameters {
            return Err(self.whole(format!(
                "combined with {} over other parameters: ({}) against ({})",
                other.label,
                self.parameters.join(", "),
                other.parameters.join(", ")
            )));
        }
        Ok(())
    }

    fn whole(&self, message: String) -> ExprError {
        ExprError { coefficient: self.label.clone(), expression: self.source.clone(), position: 1, message }
    }
}

impl fmt::Display for CoeffExpr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.source)
    }
}

fn constant(n: usize, v: f64) -> Map {
    let mut m = Map::new();
    if v != 0.0 {
        m.insert(vec![0; n], ExactPoly::constant(v));
    }
    m
}

fn add(mut a: Map, b: &Map, negate: bool) -> Map {
    for (e, c) in b {
        let c = if negate { c.neg() } else { c.clone() };
        let s = match a.remove(e) {
            Some(x) => x.add(&c),
            None => c,
        };
        if !s.is_zero() {
            a.insert(e.clone(), s);
        }
    }
    a
}

fn mul(a: &Map, b: &Map) -> Result<Map, String> {
    if a.len().saturating_mul(b.len()) > MAX_TERMS * 64 {
        return Err(format!("the expansion is too large ({} by {} monomials)", a.len(), b.len()));
    }
    let mut out = Map::new();
    for (ea, ca) in a {
        for (eb, cb) in b {
            let e: Vec<u32> = ea.iter().zip(eb).map(|(x, y)| x + y).collect();
            let c = ca.mul(cb);
            let s = match out.remove(&e) {
                Some(x) => x.add(&c),
                None => c,
            };
            if !s.is_zero() {
                out.insert(e, s);
            }
        }
    }
    if out.len() > MAX_TERMS {
        return Err(format!("the expansion has {} monomials, more than {MAX_TERMS}", out.len()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
