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

/// A continuous transfer function: num, den (descending powers of s) and zpk.
fn tf_json(tf: &plant::TransferFunction, z: &plant::Zpk) -> Value {
    json!({
        "num": tf.num().coeffs(),
        "den": tf.den().coeffs(),
        "variable": "s (descending powers)",
        "zpk": { "zeros": pairs(&z.zeros), "poles": pairs(&z.poles), "gain": z.gain },
    })
}

/// A discretized controller with its sections and checks.
fn discrete_json(d: &crate::DiscreteExport) -> Value {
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
}

/// How the law is implemented ([`crate::realization`]): `shared_integral`
/// with `law`, `K`, `R_r`, `R_link` (and with a sampling their sections and
/// the integrator's, on `r − qa`), or `separate` with a warning.
fn realization_json(m: &ExportModel) -> Value {
    use crate::realization::Realization;
    let sos =
        |s: &crate::sos::Sos| s.sections.iter().map(|s| json!({ "b": s.b, "a": s.a })).collect::<Vec<_>>();
    let tf = |t: &Option<plant::TransferFunction>| match t {
        Some(t) => json!({ "num": t.num().coeffs(), "den": t.den().coeffs() }),
        None => json!({ "num": [0.0], "den": [1.0] }),
    };
    match &m.realization {
        Realization::Channels => json!({ "kind": "channels" }),
        Realization::Separate(why) => json!({
            "kind": "separate",
            "warning": format!("C_r and C_link each carry their own integral action ({why}); with a constant reference both integrator states grow without bound"),
        }),
        Realization::Shared(sh) => {
            let mut v = json!({
                "kind": "shared_integral",
                "law": super::realized_law(m),
                "K": sh.gain,
                "R_r": tf(&sh.reference_rest),
                "R_link": tf(&sh.link_rest),
            });
            if let Some(d) = &sh.discrete {
                v["sos"] = json!({
                    "integrator": sos(&d.integrator),
                    "R_r": sos(&d.reference_rest),
                    "R_link": sos(&d.link_rest),
                });
                v["rest_max_rel_error"] = json!(d.rest_max_rel_error);
            }
            v
        }
    }
}

/// Render the model as pretty-printed JSON (with a final newline). A
/// controller with several channels also has `controller.law` (the control
/// law), `controller.inputs` (each input's meaning), `controller.link`,
/// `controller.motor` and `controller.reference` (each `{num, den, zpk}`;
/// `controller.num/den` are the link channel's, as in the result file),
/// `discrete.channels.{reference, link, motor}` (each channel's discrete
/// controller, sections and checks; `discrete` itself is the link
/// channel's), and per model `motor_plant` and `loop` (the margins are of
/// the loop broken at the plant input).
pub fn render(m: &ExportModel) -> String {
    let models: Vec<Value> = m
        .models
        .iter()
        .map(|x| {
            let mut v = json!({
                "label": x.label,
                "plant": { "num": x.plant.num().coeffs(), "den": x.plant.den().coeffs() },
                "continuous_margins": x.continuous,
                "sampled_margins": x.sampled.as_ref().map(|s| &s.margins),
                "sampled_margins_f32_coefficients": x.sampled_f32.as_ref().map(|s| &s.margins),
                "step_info": x.step,
            });
            if !m.channels.is_empty() {
                v["loop"] = json!(format!("at the plant input, L = {}", super::text::loop_formula(m)));
                v["motor_plant"] = match &x.motor_plant {
                    Some(g) => json!({ "num": g.num().coeffs(), "den": g.den().coeffs() }),
                    None => Value::Null,
                };
            }
            v
        })
        .collect();
    let mut discrete = m.discrete.as_ref().map(discrete_json);
    let mut controller = tf_json(&m.controller, &m.controller_zpk);
    if !m.channels.is_empty() {
        controller["law"] = json!(m.control_law());
        let mut inputs = serde_json::Map::new();
        for c in &m.channels {
            inputs.insert(c.input.to_string(), json!(c.input_doc));
            controller[c.role.key()] = tf_json(&c.tf, &c.zpk);
        }
        inputs.insert("u".into(), json!("control input (the motor torque of the arm, N·m)"));
        controller["inputs"] = Value::Object(inputs);
        if let Some(d) = discrete.as_mut() {
            let mut ch = serde_json::Map::new();
            for c in &m.channels {
                if let Some(cd) = &c.discrete {
                    ch.insert(c.role.key().to_string(), discrete_json(cd));
                }
            }
            d["channels"] = Value::Object(ch);
        }
        controller["realization"] = realization_json(m);
        if let Some(d) = discrete.as_mut() {
            d["law_precision_check"] = m
                .law_precision
                .iter()
                .map(|(what, p)| json!({ "input": what, "check": p }))
                .collect::<Vec<_>>()
                .into();
        }
    }
    let mut v = json!({
        "format": EXPORT_FORMAT,
        "version": 1,
        "source": m.source,
        "structure": m.structure,
        "formula": m.formula,
        "certified": m.certified,
        "parameters": m.parameters.iter().map(|(n, v, u)| json!({ "name": n, "value": v, "unit": u })).collect::<Vec<_>>(),
        "controller": controller,
        "models": models,
        "discrete": discrete,
    });
    if let Some(plan) = &m.motion {
        v["move"] = super::moves::json(plan);
    }
    let mut s = serde_json::to_string_pretty(&v).expect("JSON of finite and null values");
    s.push('\n');
    s
}
