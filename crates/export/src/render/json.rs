//! `--format json`: the controller for other programs — continuous num/den
//! (descending powers of s), zpk (complex values as `[re, im]`), the
//! structure's parameters, every model's loop margins, and with a sample time
//! the discrete controller, its sections and the sampled-loop margins. The
//! expanded `discrete.num`/`den` are `null` when their f64 coefficients do not
//! reproduce the controller to `coefficient_tolerance` (see
//! `coefficient_accuracy`; the zpk and the sections are then still accurate).
//! Non-finite numbers (e.g. Ms of a marginal loop) are written as `null`.

use crate::ExportModel;
use num_complex::Complex64;
use serde_json::{json, Value};

/// The export format marker.
pub const EXPORT_FORMAT: &str = "flexloop-controller-export";

fn pairs(v: &[Complex64]) -> Value {
    Value::Array(v.iter().map(|z| json!([z.re, z.im])).collect())
}

/// Render the model as pretty-printed JSON (with a final newline).
pub fn render(m: &ExportModel) -> String {
    let models: Vec<Value> = m
        .models
        .iter()
        .map(|x| {
            json!({
                "label": x.label,
                "plant": { "num": x.plant.num().coeffs(), "den": x.plant.den().coeffs() },
                "continuous_margins": x.continuous,
                "sampled_margins": x.sampled.as_ref().map(|s| &s.margins),
                "sampled_margins_f32_coefficients": x.sampled_f32.as_ref().map(|s| &s.margins),
                "step_info": x.step,
            })
        })
        .collect();
    let discrete = m.discrete.as_ref().map(|d| {
        let (method, prewarp) = match d.sampling.method {
            crate::discrete::Method::Tustin { prewarp_rad_s } => ("tustin", prewarp_rad_s),
            crate::discrete::Method::Zoh => ("zoh", None),
        };
        let tf = d.controller.tf.normalized();
        // Expanded polynomials whose f64 coefficients no longer reproduce the
        // controller (CoefficientAccuracy) are left out rather than printed wrong.
        let (num, den) = if d.accuracy.tf_ok() {
            (json!(tf.num().coeffs()), json!(tf.den().coeffs()))
        } else {
            (Value::Null, Value::Null)
        };
        json!({
            "ts_s": d.sampling.ts_s,
            "method": method,
            "prewarp_rad_s": prewarp,
            "num": num,
            "den": den,
            "variable": "z (descending powers)",
            "zpk": { "zeros": pairs(&d.controller.zpk.zeros), "poles": pairs(&d.controller.zpk.poles), "gain": d.controller.zpk.gain },
            "sos": d.sos.sections.iter().map(|s| json!({ "b": s.b, "a": s.a })).collect::<Vec<_>>(),
            "sos_form": "b0 + b1 z^-1 + b2 z^-2 over 1 + a1 z^-1 + a2 z^-2, executed in order, transposed direct form II",
            "precision_check": d.precision,
            "coefficient_accuracy": d.accuracy,
            "coefficient_tolerance": crate::COEFFICIENT_TOLERANCE,
            "ts_max_s": d.ts_max_s,
            "fastest_dynamics_rad_s": d.fastest_rad_s,
            "fastest_dynamics_in": d.fastest_in,
        })
    });
    let v = json!({
        "format": EXPORT_FORMAT,
        "version": 1,
        "source": m.source,
        "structure": m.structure,
        "formula": m.formula,
        "certified": m.certified,
        "parameters": m.parameters.iter().map(|(n, v, u)| json!({ "name": n, "value": v, "unit": u })).collect::<Vec<_>>(),
        "controller": {
            "num": m.controller.num().coeffs(),
            "den": m.controller.den().coeffs(),
            "variable": "s (descending powers)",
            "zpk": {
                "zeros": pairs(&m.controller_zpk.zeros),
                "poles": pairs(&m.controller_zpk.poles),
                "gain": m.controller_zpk.gain,
            },
        },
        "models": models,
        "discrete": discrete,
    });
    let mut s = serde_json::to_string_pretty(&v).expect("JSON of finite and null values");
    s.push('\n');
    s
}
