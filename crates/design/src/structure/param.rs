//! One compensator parameter: its name, report symbol, unit, box bounds, search
//! scale and starting value, with the constructors that place the bounds of
//! each kind of parameter (gain, frequency, damping, …) from the plant's
//! [`Scale`]; and the check of a parameter vector against its specs.

use super::Scale;
use plant::check_finite;
use plant::PlantError;
use serde::Serialize;

/// One parameter of a structure: its name, physical unit, box bounds and
/// whether the optimizer should search it on a logarithmic scale.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamSpec {
    /// Identifier, ASCII with unit suffix where it has one, e.g. `"kp"`,
    /// `"wf_rad_s"`; prefixed by the part in a series, e.g. `"notch.wn_rad_s"`.
    pub name: String,
    /// Symbol shown in reports, e.g. `"Kp"`, `"ωf"`; prefixed by the part in a
    /// series, e.g. `"notch.ωn"`.
    pub symbol: String,
    /// Physical unit (`"rad/s"`, `"s"`, `"1/s"`, or `""` for dimensionless /
    /// the plant's own gain units).
    pub unit: &'static str,
    /// Lower bound (inclusive), in `unit`.
    pub lower: f64,
    /// Upper bound (inclusive), in `unit`.
    pub upper: f64,
    /// Search on a log scale (the parameter is positive over decades).
    pub log_scale: bool,
    /// A physically sensible starting value inside the bounds, in `unit`.
    pub initial: f64,
}

impl ParamSpec {
    /// A parameter with explicit bounds and starting value.
    pub fn new(
        name: &str,
        symbol: &str,
        unit: &'static str,
        (lower, upper): (f64, f64),
        log_scale: bool,
        initial: f64,
    ) -> ParamSpec {
        ParamSpec {
            name: name.to_string(),
            symbol: symbol.to_string(),
            unit,
            lower,
            upper,
            log_scale,
            initial,
        }
    }

    /// A gain (Kp, K) in the plant's gain units: `gain_ref·[1e-3, 1e3]`,
    /// log-scaled, starting at `gain_ref`.
    pub fn gain(scale: &Scale, name: &str, symbol: &str) -> ParamSpec {
        let k = scale.gain_ref;
        ParamSpec::new(name, symbol, "", (k * 1e-3, k * 1e3), true, k)
    }

    /// The integral gain `ki` (1/s): `gain_ref·w_ref·[1e-4, 1e2]`, log-scaled,
    /// starting at `gain_ref·w_ref/10`.
    pub fn integral_gain(scale: &Scale) -> ParamSpec {
        let (w, k) = (scale.w_ref_rad_s, scale.gain_ref);
        ParamSpec::new("ki", "Ki", "1/s", (k * w * 1e-4, k * w * 1e2), true, k * w / 10.0)
    }

    /// The derivative gain `kd` (s): `(gain_ref/w_ref)·[1e-3, 1e3]`, log-scaled,
    /// starting at `gain_ref/w_ref`.
    pub fn derivative_gain(scale: &Scale) -> ParamSpec {
        let (w, k) = (scale.w_ref_rad_s, scale.gain_ref);
        ParamSpec::new("kd", "Kd", "s", (k / w * 1e-3, k / w * 1e3), true, k / w)
    }

    /// A frequency (rad/s): `[w_ref/100, 100·w_ref]`, log-scaled, starting at
    /// `guess·w_ref`.
    pub fn frequency(scale: &Scale, name: &str, symbol: &str, guess: f64) -> ParamSpec {
        let w = scale.w_ref_rad_s;
        ParamSpec::new(name, symbol, "rad/s", (w / 100.0, w * 100.0), true, guess * w)
    }

    /// A time (s) with bounds `[lower/w_ref, upper/w_ref]`, log-scaled, starting
    /// at `guess/w_ref`.
    pub fn time(
        scale: &Scale,
        name: &str,
        symbol: &str,
        (lower, upper): (f64, f64),
        guess: f64,
    ) -> ParamSpec {
        let w = scale.w_ref_rad_s;
        ParamSpec::new(name, symbol, "s", (lower / w, upper / w), true, guess / w)
    }

    /// A damping ratio: `[0.05, 2]`, linear.
    pub fn damping(name: &str, symbol: &str, guess: f64) -> ParamSpec {
        ParamSpec::new(name, symbol, "", (0.05, 2.0), false, guess)
    }

    /// A lead or lag ratio r (pole over zero for a lead, zero over pole for a
    /// lag): `[1.05, 100]`, log-scaled.
    pub fn ratio(name: &str, symbol: &str, guess: f64) -> ParamSpec {
        ParamSpec::new(name, symbol, "", (1.05, 100.0), true, guess)
    }

    /// True when `v` lies within `[lower, upper]`.
    pub fn contains(&self, v: f64) -> bool {
        v >= self.lower && v <= self.upper
    }
}

/// Check that `p` has one finite value per spec; the error names the structure
/// (`structure`) and lists the expected parameters, or names the non-finite one.
pub fn check_values<'a>(structure: &str, specs: &[ParamSpec], p: &'a [f64]) -> Result<&'a [f64], PlantError> {
    if p.len() != specs.len() {
        let names: Vec<&str> = specs.iter().map(|s| s.name.as_str()).collect();
        return Err(PlantError::Invalid {
            field: structure.to_string(),
            message: format!("expected {} parameters ({}), got {}", specs.len(), names.join(", "), p.len()),
        });
    }
    for (s, &v) in specs.iter().zip(p) {
        check_finite(&s.name, v)?;
    }
    Ok(p)
}

/// The unit of a compensator parameter as shown — the one rule for every
/// output (result file, design/evaluate text, export in every format,
/// report). For the flexible-joint arm the controller maps link angle (rad)
/// to motor torque (N·m), so a gain (a parameter whose own name, after a
/// series' `part.` prefix, starts with K) carries N·m/rad times its stored
/// unit: Kp N·m/rad, Ki N·m/(rad·s), Kd N·m·s/rad. Other parameters and
/// other plants keep the stored unit (a gain of a general plant is in the
/// plant's input unit per output unit, `""`; `"1/s"` and `"s"` times that).
/// A unit already shown in N·m is returned as it is, so applying the rule to
/// a unit read back from a result file changes nothing.
pub fn parameter_unit(name: &str, unit: &str, arm: bool) -> String {
    let own = name.rsplit('.').next().unwrap_or(name);
    if !arm || !own.starts_with('K') || unit.starts_with("N·m") {
        return unit.to_string();
    }
    match unit {
        "" => "N·m/rad".into(),
        "1/s" => "N·m/(rad·s)".into(),
        "s" => "N·m·s/rad".into(),
        u => format!("N·m/rad × {u}"),
    }
}

#[cfg(test)]
mod tests {
    use super::parameter_unit;

    #[test]
    fn a_gain_of_the_arm_is_shown_in_torque_per_angle_and_the_rule_is_idempotent() {
        assert_eq!(parameter_unit("Kp", "", true), "N·m/rad");
        assert_eq!(parameter_unit("Ki", "1/s", true), "N·m/(rad·s)");
        assert_eq!(parameter_unit("Kd", "s", true), "N·m·s/rad");
        // A series part's gain, by its own name after the part prefix.
        assert_eq!(parameter_unit("pid2z.Kd", "s", true), "N·m·s/rad");
        // Not a gain, or not the arm: the stored unit.
        assert_eq!(parameter_unit("ωf", "rad/s", true), "rad/s");
        assert_eq!(parameter_unit("notch.ωn", "rad/s", true), "rad/s");
        assert_eq!(parameter_unit("Kd", "s", false), "s");
        // A unit already shown (read back from a result file) is kept.
        for u in ["N·m/rad", "N·m/(rad·s)", "N·m·s/rad"] {
            assert_eq!(parameter_unit("Kd", u, true), u);
        }
    }
}
