//! Checks, on reading, that what a result file claims agrees with its
//! controller: every output prints the named parameters beside the
//! coefficients, so a file whose parameters were edited (or whose
//! coefficients were) must be refused rather than exported with two
//! different controllers in it. The certification flag is not checked here
//! but recomputed by [`crate::ExportModel::build`].

use design::controller::ReferencePath;
use design::result_file::ResultFile;

/// Relative agreement required between a stored value and the one rebuilt
/// from the parameters (the file stores doubles with every digit, so a
/// genuine result agrees to rounding; an edit is far outside this).
pub const PARAMETER_REL_TOL: f64 = 1e-9;

/// Check that `parameters` (the structure's own parameters and the derived
/// quantities, as `flexloop design` writes them with
/// [`design::result_file::parameter_section`]) rebuild exactly the stored
/// controller coefficients and the stored derived values. The parameters
/// are read by name ([`ResultFile::stored_parameters`]), not by position: a
/// series writes each part's derived quantities after that part's
/// parameters. The error names the disagreeing parameter or the
/// coefficients, with both values. A structure flexloop does not know, or a
/// list that does not name every parameter of the structure, is not
/// checked: it cannot rebuild the controller.
pub fn check_parameters(r: &ResultFile) -> Result<(), String> {
    let Some(stored) = r.stored_parameters().map_err(|e| e.to_string())? else { return Ok(()) };
    let (st, p) = (&stored.structure, &stored.values);
    let shown = |i: usize| {
        let e = &r.parameters[i];
        let unit = if e.unit.is_empty() { String::new() } else { format!(" {}", e.unit) };
        format!("parameters[{i}] ({} = {}{unit})", e.name, fmt(e.value))
    };
    let list = || stored.positions.iter().map(|&i| shown(i)).collect::<Vec<_>>().join(", ");
    let rebuilt = st.controller(p).map_err(|e| {
        format!("parameters: {} do not describe a valid {} controller: {e}", list(), r.structure)
    })?;
    let stored_k = r.controller().map_err(|e| e.to_string())?;
    // Compare monic forms: the same controller whatever the normalization.
    let monic = |t: &plant::TransferFunction| -> (Vec<f64>, Vec<f64>) {
        let d0 = t.den().lead();
        (t.num().coeffs().iter().map(|v| v / d0).collect(), t.den().coeffs().iter().map(|v| v / d0).collect())
    };
    let close = |x: &[f64], y: &[f64]| {
        let scale = x.iter().chain(y).fold(0.0_f64, |m, v| m.max(v.abs()));
        x.len() == y.len() && x.iter().zip(y).all(|(u, v)| (u - v).abs() <= PARAMETER_REL_TOL * scale)
    };
    let same = |c: &plant::TransferFunction, d: &plant::TransferFunction| {
        let (a, b) = (monic(c), monic(d));
        close(&a.0, &b.0) && close(&a.1, &b.1)
    };
    let reference = |k: &design::controller::Controller| match k.reference() {
        ReferencePath::Error => k.feedback()[0].clone(),
        ReferencePath::Filter(cr) => (**cr).clone(),
    };
    let names = ["controller.num/den", "controller.motor"];
    if rebuilt.feedback().len() != stored_k.feedback().len() {
        return Err(format!(
            "parameters and controller disagree: {} give {} feedback channel(s), the controller has {}",
            list(),
            rebuilt.feedback().len(),
            stored_k.feedback().len()
        ));
    }
    for (i, (c, d)) in rebuilt.feedback().iter().zip(stored_k.feedback()).enumerate() {
        if !same(c, d) {
            return Err(format!(
                "parameters and controller disagree: {} give {} = {}, but {} is {}",
                list(),
                if i == 0 { "C(s)" } else { "C_motor(s)" },
                c.normalized(),
                names.get(i).unwrap_or(&"a channel"),
                d.normalized()
            ));
        }
    }
    let (cr, dr) = (reference(&rebuilt), reference(&stored_k));
    if !same(&cr, &dr) {
        return Err(format!(
            "parameters and controller disagree: {} give C_r(s) = {}, but controller.reference is {}",
            list(),
            cr.normalized(),
            dr.normalized()
        ));
    }
    // The derived quantities (parallel gains, a lead's phase, …): every
    // other entry that names one.
    let derived = st.describe(p);
    for (i, e) in r.parameters.iter().enumerate().filter(|(i, _)| !stored.positions.contains(i)) {
        let Some((name, v, unit)) = derived.iter().find(|d| d.0 == e.name) else { continue };
        if (v - e.value).abs() > PARAMETER_REL_TOL * v.abs().max(e.value.abs()) {
            return Err(format!(
                "{}: disagrees with the controller, whose parameters give {name} = {} {unit}",
                shown(i),
                fmt(*v)
            ));
        }
    }
    Ok(())
}

fn fmt(v: f64) -> String {
    plant::fmt_input(v)
}
