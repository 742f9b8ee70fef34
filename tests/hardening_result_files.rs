//! Hardening, bad RESULT.json files: malformed, foreign, truncated or
//! mistyped results and extreme values in them, through compare, export and
//! report (and sweep), with the harness of `hardening_inputs`.

use crate::hardening_inputs::{case, check_all, extreme, result_cases, result_json, result_with};

// ---------------------------------------------------------------- RESULT.json

#[test]
fn result_json_fails_cleanly() {
    let good = result_json();
    let mut cases = Vec::new();
    cases.extend(result_cases("empty file", "", &["r.json", "JSON"]));
    cases.extend(result_cases("foreign JSON", "{\"name\": \"not ours\"}", &["r.json", "format"]));
    cases.extend(result_cases("JSON array", "[1, 2, 3]", &["r.json", "format"]));
    cases.extend(result_cases(
        "other format marker",
        &result_with(|v| v["format"] = "matlab-session".into()),
        &["format", "matlab-session"],
    ));
    cases.extend(result_cases("truncated", &good[..good.len() / 2], &["r.json", "JSON"]));
    cases.extend(result_cases("version 4", &result_with(|v| v["version"] = 4.into()), &["version", "4"]));
    cases.extend(result_cases("version 0", &result_with(|v| v["version"] = 0.into()), &["version", "0"]));
    cases.extend(result_cases(
        "NaN literal in controller",
        &good.replacen("176.32059631685408", "NaN", 1),
        &["r.json", "JSON"],
    ));
    cases.extend(result_cases(
        "Infinity literal in controller",
        &good.replacen("176.32059631685408", "Infinity", 1),
        &["r.json", "JSON"],
    ));
    cases.extend(result_cases(
        "1e999 in controller",
        &good.replacen("176.32059631685408", "1e999", 1),
        &["r.json"],
    ));
    cases.extend(result_cases(
        "controller den all zero",
        &result_with(|v| v["controller"]["den"] = serde_json::json!([0.0, 0.0])),
        &["controller", "den"],
    ));
    cases.extend(result_cases(
        "controller num empty",
        &result_with(|v| v["controller"]["num"] = serde_json::json!([])),
        &["controller", "num"],
    ));
    cases.extend(result_cases(
        "controller improper",
        &result_with(|v| v["controller"]["num"] = serde_json::json!([1, 2, 3, 4, 5])),
        &["controller", "improper"],
    ));
    cases.extend(result_cases(
        "no models",
        &result_with(|v| v["models"] = serde_json::json!([])),
        &["models"],
    ));
    cases.extend(result_cases(
        "model plant den empty",
        &result_with(|v| v["models"][0]["plant"]["den"] = serde_json::json!([])),
        &["models[0]", "den"],
    ));
    cases.extend(result_cases(
        "model plant num zero",
        &result_with(|v| v["models"][0]["plant"]["num"] = serde_json::json!([0.0])),
        &["models[0]", "num"],
    ));
    cases.extend(result_cases(
        "missing controller",
        &result_with(|v| {
            v.as_object_mut().unwrap().remove("controller");
        }),
        &["controller"],
    ));
    cases.extend(result_cases(
        "missing models",
        &result_with(|v| {
            v.as_object_mut().unwrap().remove("models");
        }),
        &["models"],
    ));
    cases.extend(result_cases(
        "unknown plant type",
        &result_with(|v| v["plant"]["type"] = "rigid".into()),
        &["rigid"],
    ));
    cases.extend(result_cases(
        "unknown objective",
        &result_with(|v| v["objective"] = "speed".into()),
        &["speed"],
    ));
    check_all("result", &cases);
}

// ---------------------------------------------------------------- extreme inputs

/// Fixed: reading the result checks that every loop can be analysed and names
/// the file, the model and the most extreme coefficient with its value.
#[test]
fn extreme_hang_result_huge_controller() {
    let r = result_with(|v| v["controller"]["num"] = serde_json::json!([1e308, 1e308, 1e308]));
    let mut cases =
        result_cases("huge controller", &r, &["r.json", "models[0]", "controller.num[0] = 1e308"]);
    cases.push(
        case("sweep: huge controller", &["sweep", "r.json", "--points", "3"])
            .file("r.json", &r)
            .names(&["r.json", "controller.num[0] = 1e308"]),
    );
    for c in cases {
        extreme(c);
    }
}

#[test]
fn extreme_hang_result_fast_plant_pole() {
    let r = result_with(|v| v["models"][0]["plant"]["den"] = serde_json::json!([1e-200, 1.0]));
    for c in
        result_cases("plant pole at -1e200", &r, &["r.json", "models[0]", "models[0].plant.den[0] = 1e-200"])
    {
        extreme(c);
    }
}

/// Fixed: type errors name the JSON path and the value
/// (`r.json: controller.num[0]: invalid type: null, expected f64`).
#[test]
fn extreme_result_type_errors_do_not_name_the_field() {
    let mut cases = result_cases(
        "controller num null",
        &result_with(|v| v["controller"]["num"][0] = serde_json::Value::Null),
        &["r.json", "controller.num[0]", "null"],
    );
    cases.extend(result_cases(
        "model plant den entry a string",
        &result_with(|v| v["models"][0]["plant"]["den"][1] = "zero".into()),
        &["r.json", "models[0].plant.den[1]", "zero"],
    ));
    cases.extend(result_cases(
        "requirements gm a boolean",
        &result_with(|v| v["requirements"]["gain_margin_db"] = true.into()),
        &["r.json", "requirements.gain_margin_db", "true"],
    ));
    cases.extend(result_cases(
        "version -1",
        &result_with(|v| v["version"] = (-1).into()),
        &["r.json", "version", "-1"],
    ));
    cases.extend(result_cases(
        "version \"1\"",
        &result_with(|v| v["version"] = "1".into()),
        &["r.json", "version", "\"1\""],
    ));
    cases.extend(result_cases(
        "version missing",
        &result_with(|v| {
            v.as_object_mut().unwrap().remove("version");
        }),
        &["r.json", "version", "missing"],
    ));
    check_all("extreme-type", &cases);
}

#[test]
fn extreme_result_physical_values_not_validated() {
    let mut cases = result_cases(
        "plant k = -5",
        &result_with(|v| v["plant"]["k_nm_per_rad"] = (-5.0).into()),
        &["k_nm_per_rad", "-5"],
    );
    cases.extend(result_cases(
        "requirements gm = -5",
        &result_with(|v| v["requirements"]["gain_margin_db"] = (-5.0).into()),
        &["gain_margin_db", "-5"],
    ));
    check_all("extreme-validate", &cases);
}
