use super::*;
use rand::{Rng, SeedableRng};

fn parse(src: &str) -> CoeffExpr {
    CoeffExpr::parse("c", src, &["k", "m"]).unwrap_or_else(|e| panic!("{e}"))
}

fn error(src: &str) -> ExprError {
    match CoeffExpr::parse("plant.den[2]", src, &["k", "m"]) {
        Ok(v) => panic!("{src:?} parsed as {v:?}"),
        Err(e) => e,
    }
}

#[test]
fn expressions_evaluate_to_their_hand_computed_values() {
    let at = [1.5, -2.0];
    for (src, want) in [
        ("2*k", 3.0),
        ("k*m", -3.0),
        ("1 + 2*3", 7.0),
        ("(1 + 2)*3", 9.0),
        ("-k^2", -2.25),
        ("(-k)^2", 2.25),
        ("k**3 - m", 3.375 + 2.0),
        ("1e-3*k", 1.5e-3),
        (".5 + 5.", 5.5),
        ("(k + 1)*(k - 1)", 1.25),
        ("k/2 + m/4", 0.25),
        ("2*-m", 4.0),
        ("k^0", 1.0),
        ("  k\t* m ", -3.0),
        ("3E2", 300.0),
        ("(k*m + 1)^2/8", 0.5),
    ] {
        let e = parse(src);
        assert_eq!(e.eval(&at), want, "{src}");
        assert!(same(&e.eval_exact(&at), &ExactPoly::constant(want)), "{src}");
    }
    let n = CoeffExpr::number("plant.num[0]", 0.25, &["k"]).unwrap();
    assert!(n.is_constant() && n.eval(&[7.0]) == 0.25);
    assert!(CoeffExpr::number("plant.num[0]", f64::NAN, &["k"])
        .unwrap_err()
        .to_string()
        .contains("plant.num[0]"));
}

#[test]
fn degrees_and_multilinearity_are_those_of_the_expansion() {
    for src in ["2*k", "k*m", "k*m + k - 3", "k*k - k^2 + m", "4"] {
        assert!(parse(src).is_multilinear(), "{src}");
    }
    for src in ["k^2", "(k+1)*(k-1)", "k*m*k"] {
        assert!(!parse(src).is_multilinear(), "{src}");
    }
    let e = parse("(k+1)^3*m");
    assert_eq!((e.degree_in("k"), e.degree_in("m"), e.degree_in("q")), (3, 1, 0));
    assert!(parse("k - k + 2").is_constant() && parse("k - k").is_zero());
    assert!(!parse("k").is_constant());
    // Exact cancellation only: 0.1*10 is not 1 in binary, so 0.1*10*k - k is not zero.
    assert!(!parse("0.1*10*k - k").is_zero());
    assert!(parse("0.5*2*k - k").is_zero());
    assert!(parse("2*k").same_polynomial(&parse("k + k")));
}

#[test]
fn numbers_are_their_binary_values_and_only_inexact_divisions_round() {
    // 0.1 + 0.2 is exact on the binary values: not the f64 sum.
    let e = parse("0.1 + 0.2");
    assert!(same(&e.eval_exact(&[0.0, 0.0]), &ExactPoly::constant(0.1).add(&ExactPoly::constant(0.2))));
    assert!(!e.divisions_rounded());
    assert!(!parse("k/4 + 6/3").divisions_rounded());
    assert!(same(&parse("k/4").eval_exact(&[1.0, 0.0]), &ExactPoly::constant(0.25)));
    let third = parse("k/3");
    assert!(third.divisions_rounded());
    assert!(same(&third.eval_exact(&[1.0, 0.0]), &ExactPoly::constant(1.0 / 3.0)));
}

#[test]
fn errors_name_the_coefficient_quote_the_expression_and_give_the_position() {
    for (src, position, what) in [
        ("2*", 3, "expected a number, a parameter name or \"(\", found the end of the expression"),
        ("k^-1", 3, "expected a non-negative integer exponent, found \"-\""),
        ("k^2.5", 3, "expected a non-negative integer exponent, found \"2.5\""),
        ("1/k", 3, "division by \"k\", which depends on k: only division by a constant is allowed"),
        ("1/(k*m+1)", 3, "which depends on k, m"),
        ("(k", 3, "expected \")\" to close the \"(\" at character 1, found the end of the expression"),
        ("q", 1, "unknown name \"q\": the parameters are k, m"),
        ("k k", 3, "expected an operator (+ - * / ^) or the end of the expression, found \"k\""),
        ("2k", 2, "found \"k\""),
        ("k)", 2, "unmatched \")\""),
        ("", 1, "found the end of the expression"),
        ("k $ 2", 3, "found \"$\""),
        ("1/(k-k)", 3, "division by \"(k-k)\", which is zero"),
        ("k^2^3", 4, "a power of a power is ambiguous"),
        ("k^65", 3, "exponent 65 is above the largest allowed, 64"),
        ("2e", 3, "malformed number \"2e\""),
        ("1e999", 1, "number 1e999 is out of the range of f64"),
        ("1e300*1e300", 6, "overflows the range of f64"),
        ("(k+m)^64^1", 9, "a power of a power"),
        ("(2*k)^200", 7, "exponent 200"),
        ("(2*k*m*k*m)^60", 12, "too large to expand"),
        ("é", 1, "found \"é\""),
    ] {
        let e = error(src);
        assert_eq!(
            (e.coefficient.as_str(), e.expression.as_str(), e.position),
            ("plant.den[2]", src, position),
            "{e}"
        );
        assert!(e.message.contains(what), "{src:?}: {e}");
    }
    let shown = error("2*").to_string();
    assert_eq!(
        shown,
        "plant.den[2]: \"2*\" at character 3: expected a number, a parameter name or \"(\", found the end of the expression"
    );
    assert!(PlantError::from(error("q"))
        .to_string()
        .starts_with("plant.den[2]: \"q\" at character 1: unknown name"));
    let deep = format!("{}k{}", "(".repeat(500), ")".repeat(500));
    assert!(error(&deep).message.contains("nested more than"));
    assert!(error(&"-".repeat(500)).message.contains("nested more than"));
    let none: [&str; 0] = [];
    assert!(CoeffExpr::parse("x", "k", &none).unwrap_err().message.contains("there are no parameters"));
}

#[test]
fn parameters_can_be_reordered_and_products_are_exact() {
    let e = parse("2*k + 3*m*k");
    let r = e.with_parameters(&["m", "z", "k"]).unwrap();
    assert_eq!(r.eval(&[5.0, 9.0, 2.0]), e.eval(&[2.0, 5.0]));
    assert_eq!(r.degree_in("k"), 1);
    assert!(e.with_parameters(&["k"]).unwrap_err().message.contains("uses the parameter m"));
    let p = parse("k + 1").times(&parse("k - 1"), "d").unwrap();
    assert!(p.same_polynomial(&parse("k^2 - 1")) && p.label() == "d");
    assert!(parse("k").plus(&parse("m"), "s").unwrap().same_polynomial(&parse("m + k")));
    let other = CoeffExpr::parse("o", "k", &["k"]).unwrap();
    assert!(parse("k").times(&other, "x").is_err());
}

#[test]
fn no_string_makes_the_parser_panic() {
    let alphabet: Vec<char> = "km q0123456789.eE+-*/^()_ \t$é".chars().collect();
    let mut rng = rand::rngs::StdRng::seed_from_u64(26);
    let mut parsed = 0;
    for _ in 0..20_000 {
        let len = rng.random_range(0..14);
        let s: String = (0..len).map(|_| alphabet[rng.random_range(0..alphabet.len())]).collect();
        match CoeffExpr::parse("c", &s, &["k", "m"]) {
            Ok(e) => {
                parsed += 1;
                let _ = (e.eval(&[0.5, -3.0]), e.eval_exact(&[0.5, -3.0]), e.is_multilinear());
            }
            Err(e) => {
                assert!(e.position >= 1 && e.position <= s.chars().count() + 1, "{s:?}: {e}");
                assert!(!e.message.is_empty());
            }
        }
    }
    assert!(parsed > 100, "{parsed}");
}
