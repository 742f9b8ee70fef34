//! The parser of [`CoeffExpr`] (the grammar is in the parent module's
//! doc): recursive descent over the characters, expanding each
//! subexpression as it goes.

use super::{add, constant, mul, round, same, ExprError, Map, MAX_DEPTH, MAX_EXPONENT, MAX_FACTORS};
use plant::exact::ExactPoly;

/// A parsed subexpression: its expansion, the number of factors in its
/// largest product, and where it starts and ends (character indices).
pub(super) struct Value {
    pub(super) map: Map,
    factors: u32,
    start: usize,
    end: usize,
}

pub(super) struct Parser<'a> {
    pub(super) label: &'a str,
    pub(super) source: &'a str,
    pub(super) chars: &'a [char],
    pub(super) pos: usize,
    pub(super) names: &'a [String],
    pub(super) depth: usize,
    pub(super) rounded: bool,
}

impl Parser<'_> {
    pub(super) fn err_at(&self, at: usize, message: String) -> ExprError {
        ExprError {
            coefficient: self.label.into(),
            expression: self.source.into(),
            position: at + 1,
            message,
        }
    }

    pub(super) fn skip_ws(&mut self) {
        while self.pos < self.chars.len() && self.chars[self.pos].is_whitespace() {
            self.pos += 1;
        }
    }

    fn peek(&mut self) -> Option<char> {
        self.skip_ws();
        self.chars.get(self.pos).copied()
    }

    fn text(&self, start: usize, end: usize) -> String {
        self.chars[start..end].iter().collect()
    }

    /// The token at the cursor, quoted, for "found …".
    pub(super) fn describe_here(&self) -> String {
        match self.chars.get(self.pos) {
            None => "the end of the expression".into(),
            Some(&c) if is_name_start(c) || c.is_ascii_digit() || c == '.' => {
                let end = (self.pos..self.chars.len())
                    .find(|&i| {
                        !(self.chars[i].is_ascii_alphanumeric()
                            || self.chars[i] == '_'
                            || self.chars[i] == '.')
                    })
                    .unwrap_or(self.chars.len());
                format!("{:?}", self.text(self.pos, end))
            }
            Some(&c) => format!("{:?}", c.to_string()),
        }
    }

    fn n(&self) -> usize {
        self.names.len()
    }

    fn enter(&mut self) -> Result<(), ExprError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.err_at(self.pos, format!("nested more than {MAX_DEPTH} levels deep")));
        }
        Ok(())
    }

    fn check_factors(&self, factors: u32, at: usize) -> Result<(), ExprError> {
        if factors > MAX_FACTORS {
            return Err(
                self.err_at(at, format!("too large to expand: a product of more than {MAX_FACTORS} factors"))
            );
        }
        Ok(())
    }

    /// Every coefficient rounds to a finite `f64`.
    fn check_finite(&self, map: &Map, at: usize) -> Result<(), ExprError> {
        if map.values().any(|c| !round(c).is_finite()) {
            return Err(self.err_at(at, "a coefficient overflows the range of f64".into()));
        }
        Ok(())
    }

    pub(super) fn expr(&mut self) -> Result<Value, ExprError> {
        let mut a = self.term()?;
        while let Some(op @ ('+' | '-')) = self.peek() {
            let at = self.pos;
            self.pos += 1;
            let b = self.term()?;
            let map = add(a.map, &b.map, op == '-');
            self.check_finite(&map, at)?;
            a = Value { map, factors: a.factors.max(b.factors), start: a.start, end: b.end };
        }
        Ok(a)
    }

    fn term(&mut self) -> Result<Value, ExprError> {
        let mut a = self.unary()?;
        loop {
            let op = match self.peek() {
                Some('*') if self.chars.get(self.pos + 1) != Some(&'*') => '*',
                Some('/') => '/',
                _ => break,
            };
            let at = self.pos;
            self.pos += 1;
            let b = self.unary()?;
            a = if op == '*' {
                let factors = a.factors + b.factors;
                self.check_factors(factors, at)?;
                let map = mul(&a.map, &b.map).map_err(|m| self.err_at(at, m))?;
                self.check_finite(&map, at)?;
                Value { map, factors, start: a.start, end: b.end }
            } else {
                self.divide(a, b)?
            };
        }
        Ok(a)
    }

    fn divide(&mut self, a: Value, b: Value) -> Result<Value, ExprError> {
        let quoted = self.text(b.start, b.end);
        if let Some(e) = b.map.keys().find(|e| e.iter().any(|&x| x > 0)) {
            let used: Vec<&str> =
                self.names.iter().zip(e).filter(|(_, &x)| x > 0).map(|(n, _)| n.as_str()).collect();
            return Err(self.err_at(
                b.start,
                format!(
                    "division by {quoted:?}, which depends on {}: only division by a constant is allowed",
                    used.join(", ")
                ),
            ));
        }
        let exact = b.map.values().next().cloned().unwrap_or_else(ExactPoly::zero);
        let c = round(&exact);
        if exact.is_zero() || c == 0.0 {
            return Err(self.err_at(b.start, format!("division by {quoted:?}, which is zero")));
        }
        let pow2 =
            c.is_normal() && c.to_bits() & ((1u64 << 52) - 1) == 0 && same(&ExactPoly::constant(c), &exact);
        let map = if pow2 && (1.0 / c).is_normal() {
            let r = ExactPoly::constant(1.0 / c);
            a.map.into_iter().map(|(e, x)| (e, x.mul(&r))).collect()
        } else {
            let mut out = Map::new();
            for (e, x) in a.map {
                let q = round(&x) / c;
                if !q.is_finite() {
                    return Err(self.err_at(b.start, "the quotient overflows the range of f64".into()));
                }
                let qx = ExactPoly::constant(q);
                if !same(&qx.mul(&exact), &x) {
                    self.rounded = true;
                }
                if q != 0.0 {
                    out.insert(e, qx);
                }
            }
            out
        };
        self.check_finite(&map, b.start)?;
        let factors = a.factors + 1;
        self.check_factors(factors, b.start)?;
        Ok(Value { map, factors, start: a.start, end: b.end })
    }

    fn unary(&mut self) -> Result<Value, ExprError> {
        match self.peek() {
            Some(c @ ('-' | '+')) => {
                let start = self.pos;
                self.pos += 1;
                self.enter()?;
                let v = self.unary()?;
                self.depth -= 1;
                let map =
                    if c == '-' { v.map.into_iter().map(|(e, x)| (e, x.neg())).collect() } else { v.map };
                Ok(Value { map, factors: v.factors, start, end: v.end })
            }
            _ => self.power(),
        }
    }

    fn power(&mut self) -> Result<Value, ExprError> {
        let base = self.primary()?;
        let Some(at) = self.power_op() else { return Ok(base) };
        self.skip_ws();
        let start = self.pos;
        let end =
            (start..self.chars.len()).find(|&i| !self.chars[i].is_ascii_digit()).unwrap_or(self.chars.len());
        if end == start || self.chars.get(end).is_some_and(|&c| c == '.' || is_name_start(c)) {
            return Err(self.err_at(
                start,
                format!("expected a non-negative integer exponent, found {}", self.describe_here()),
            ));
        }
        let digits = self.text(start, end);
        let n = match digits.parse::<u32>() {
            Ok(n) if n <= MAX_EXPONENT => n,
            _ => {
                return Err(self.err_at(
                    start,
                    format!("exponent {digits} is above the largest allowed, {MAX_EXPONENT}"),
                ))
            }
        };
        self.pos = end;
        if let Some(again) = self.power_op() {
            return Err(self
                .err_at(again, "a power of a power is ambiguous: write (a^b)^c or a^(b*c) expanded".into()));
        }
        let factors = base.factors.saturating_mul(n);
        self.check_factors(factors, at)?;
        let mut map = constant(self.n(), 1.0);
        for _ in 0..n {
            map = mul(&map, &base.map).map_err(|m| self.err_at(at, m))?;
            self.check_finite(&map, at)?;
        }
        Ok(Value { map, factors, start: base.start, end })
    }

    /// Consumes `^` or `**` and returns its position.
    fn power_op(&mut self) -> Option<usize> {
        match self.peek() {
            Some('^') => {
                self.pos += 1;
                Some(self.pos - 1)
            }
            Some('*') if self.chars.get(self.pos + 1) == Some(&'*') => {
                self.pos += 2;
                Some(self.pos - 2)
            }
            _ => None,
        }
    }

    fn primary(&mut self) -> Result<Value, ExprError> {
        let Some(c) = self.peek() else {
            return Err(self.err_at(
                self.pos,
                "expected a number, a parameter name or \"(\", found the end of the expression".into(),
            ));
        };
        let start = self.pos;
        if c == '(' {
            self.pos += 1;
            self.enter()?;
            let v = self.expr()?;
            self.depth -= 1;
            if self.peek() != Some(')') {
                return Err(self.err_at(
                    self.pos,
                    format!(
                        "expected \")\" to close the \"(\" at character {}, found {}",
                        start + 1,
                        self.describe_here()
                    ),
                ));
            }
            self.pos += 1;
            return Ok(Value { end: self.pos, start, ..v });
        }
        if c.is_ascii_digit()
            || (c == '.' && self.chars.get(self.pos + 1).is_some_and(|d| d.is_ascii_digit()))
        {
            return self.number();
        }
        if is_name_start(c) {
            let end = (start..self.chars.len())
                .find(|&i| !(self.chars[i].is_ascii_alphanumeric() || self.chars[i] == '_'))
                .unwrap_or(self.chars.len());
            let name = self.text(start, end);
            let Some(i) = self.names.iter().position(|n| *n == name) else {
                let known = if self.names.is_empty() {
                    "there are no parameters".to_string()
                } else {
                    format!("the parameters are {}", self.names.join(", "))
                };
                return Err(self.err_at(start, format!("unknown name {name:?}: {known}")));
            };
            self.pos = end;
            let mut e = vec![0; self.n()];
            e[i] = 1;
            let map = Map::from([(e, ExactPoly::constant(1.0))]);
            return Ok(Value { map, factors: 1, start, end });
        }
        Err(self.err_at(
            start,
            format!("expected a number, a parameter name or \"(\", found {}", self.describe_here()),
        ))
    }

    fn number(&mut self) -> Result<Value, ExprError> {
        let start = self.pos;
        let digits = |p: &Self, i: usize| {
            (i..p.chars.len()).find(|&j| !p.chars[j].is_ascii_digit()).unwrap_or(p.chars.len())
        };
        let mut end = digits(self, start);
        if self.chars.get(end) == Some(&'.') {
            end = digits(self, end + 1);
        }
        if matches!(self.chars.get(end), Some('e' | 'E')) {
            let mut k = end + 1;
            if matches!(self.chars.get(k), Some('+' | '-')) {
                k += 1;
            }
            let after = digits(self, k);
            if after == k {
                return Err(self.err_at(
                    k,
                    format!("malformed number {:?}: expected the exponent's digits", self.text(start, k)),
                ));
            }
            end = after;
        }
        let text = self.text(start, end);
        let v: f64 = match text.parse() {
            Ok(v) if f64::is_finite(v) => v,
            _ => return Err(self.err_at(start, format!("number {text} is out of the range of f64"))),
        };
        self.pos = end;
        Ok(Value { map: constant(self.n(), v), factors: 1, start, end })
    }
}

fn is_name_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}
