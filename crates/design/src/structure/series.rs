//! The series combination `C(s) = C1(s)·C2(s)·…` of any structures.

use super::{LoopGain, ParamSpec, PidGains, Structure};
use plant::{PlantError, TransferFunction};

/// Factors of the starting frequencies of a series' shaping parts in
/// [`Series::start_variants`] (the starting value itself is the first start).
pub const SHAPING_FREQUENCY_FACTORS: [f64; 2] = [0.1, 0.3];

/// The series (product) combination `C(s) = C1(s)·C2(s)·…` of any structures.
/// The parameter vector is the concatenation of the parts'; parameter names are
/// prefixed by the part name (`"notch.wn_rad_s"`), with `_1`, `_2`, … appended
/// to a part name that occurs more than once (`"notch_2.wn_rad_s"`).
#[derive(Debug)]
pub struct Series {
    name: String,
    parts: Vec<(String, Box<dyn Structure>)>,
}

impl Series {
    /// The product of `parts` (in order). The name is the parts' names joined by `+`.
    pub fn new(parts: Vec<Box<dyn Structure>>) -> Series {
        let names: Vec<String> = parts.iter().map(|p| p.name()).collect();
        let prefixes: Vec<String> = names
            .iter()
            .enumerate()
            .map(|(i, n)| {
                if names.iter().filter(|m| *m == n).count() > 1 {
                    let k = names[..=i].iter().filter(|m| *m == n).count();
                    format!("{n}_{k}")
                } else {
                    n.clone()
                }
            })
            .collect();
        Series { name: names.join("+"), parts: prefixes.into_iter().zip(parts).collect() }
    }

    /// Split `p` into the parts' slices; error on a wrong total length.
    fn split<'a>(&self, p: &'a [f64]) -> Result<Vec<&'a [f64]>, PlantError> {
        let sizes: Vec<usize> = self.parts.iter().map(|(_, s)| s.n_params()).collect();
        let total: usize = sizes.iter().sum();
        if p.len() != total {
            return Err(PlantError::Invalid {
                field: self.name.clone(),
                message: format!("expected {total} parameters, got {}", p.len()),
            });
        }
        let mut out = Vec::with_capacity(sizes.len());
        let mut at = 0;
        for n in sizes {
            out.push(&p[at..at + n]);
            at += n;
        }
        Ok(out)
    }
}

/// Prefix the field named in a part's error with the part, e.g. `notch.wn_rad_s`.
fn prefix_error(prefix: &str, e: PlantError) -> PlantError {
    let pre = |f: String| format!("{prefix}.{f}");
    match e {
        PlantError::Empty { field } => PlantError::Empty { field: pre(field) },
        PlantError::AllZero { field } => PlantError::AllZero { field: pre(field) },
        PlantError::NonFinite { field, value } => PlantError::NonFinite { field: pre(field), value },
        PlantError::OutOfRange { field, value, requirement } => {
            PlantError::OutOfRange { field: pre(field), value, requirement }
        }
        PlantError::Improper { field, num_degree, den_degree } => {
            PlantError::Improper { field: pre(field), num_degree, den_degree }
        }
        PlantError::Invalid { field, message } => PlantError::Invalid { field: pre(field), message },
        other => other,
    }
}

impl Structure for Series {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn params(&self) -> Vec<ParamSpec> {
        self.parts
            .iter()
            .flat_map(|(pre, s)| {
                s.params().into_iter().map(move |mut spec| {
                    spec.name = format!("{pre}.{}", spec.name);
                    spec.symbol = format!("{pre}.{}", spec.symbol);
                    spec
                })
            })
            .collect()
    }

    fn transfer_function(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let slices = self.split(p)?;
        let mut c = TransferFunction::gain(1.0)?;
        for ((pre, s), q) in self.parts.iter().zip(slices) {
            c = c.series(&s.transfer_function(q).map_err(|e| prefix_error(pre, e))?);
        }
        Ok(c)
    }

    fn formula(&self) -> String {
        let product: Vec<String> = self.parts.iter().map(|(pre, _)| format!("C_{pre}(s)")).collect();
        let defs: Vec<String> =
            self.parts.iter().map(|(pre, s)| format!("C_{pre}(s) = {}", s.formula())).collect();
        format!("{}; {}", product.join("·"), defs.join("; "))
    }

    fn has_integrator(&self) -> bool {
        self.parts.iter().any(|(_, s)| s.has_integrator())
    }

    /// The strongest role among the parts: it carries the gain when a part does.
    fn loop_gain(&self) -> LoopGain {
        let roles: Vec<LoopGain> = self.parts.iter().map(|(_, s)| s.loop_gain()).collect();
        [LoopGain::Carries, LoopGain::Optional]
            .into_iter()
            .find(|r| roles.contains(r))
            .unwrap_or(LoopGain::Absent)
    }

    /// The first part's PID gains.
    fn pid_gains(&self, p: &[f64]) -> Option<PidGains> {
        let slices = self.split(p).ok()?;
        let ((_, first), q) = self.parts.iter().zip(slices).next()?;
        first.pid_gains(q)
    }

    /// The first part's parameters for `g`, followed by the other parts' starting values.
    fn pid_warm_start(&self, g: &PidGains) -> Option<Vec<f64>> {
        let ((_, first), rest) = self.parts.split_first()?;
        let mut p = first.pid_warm_start(g)?;
        p.extend(rest.iter().flat_map(|(_, s)| s.initial_guess()));
        Some(p)
    }

    fn initial_guess(&self) -> Vec<f64> {
        self.parts.iter().flat_map(|(_, s)| s.initial_guess()).collect()
    }

    /// `p` with the frequencies (rad/s) of one shaping part — a part after
    /// the first, e.g. the notch of `pid2+notch` — moved together to
    /// [`SHAPING_FREQUENCY_FACTORS`] times their starting values (within
    /// their bounds), one variant per part and factor. Where a notch or a
    /// lead works depends on the model set (a notch a decade below the
    /// plant's characteristic frequency shapes the loop gain around a
    /// pendulum mode that moves with the payload and the arm angle; one near
    /// it damps it), and a local search started at one placement stays in
    /// that basin.
    fn start_variants(&self, p: &[f64]) -> Vec<Vec<f64>> {
        let mut out = Vec::new();
        let mut at = self.parts.first().map_or(0, |(_, s)| s.n_params());
        for (_, part) in self.parts.iter().skip(1) {
            let specs = part.params();
            if specs.iter().any(|s| s.unit == "rad/s") && p.len() >= at + specs.len() {
                for f in SHAPING_FREQUENCY_FACTORS {
                    let mut v = p.to_vec();
                    for (i, s) in specs.iter().enumerate().filter(|(_, s)| s.unit == "rad/s") {
                        v[at + i] = (s.initial * f).clamp(s.lower, s.upper);
                    }
                    out.push(v);
                }
            }
            at += specs.len();
        }
        out
    }

    fn describe(&self, p: &[f64]) -> Vec<(String, f64, &'static str)> {
        let Ok(slices) = self.split(p) else {
            return vec![];
        };
        self.parts
            .iter()
            .zip(slices)
            .flat_map(|((pre, s), q)| {
                s.describe(q).into_iter().map(move |(n, v, u)| (format!("{pre}.{n}"), v, u))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::structure::test_util::{assert_coeffs, build};
    use crate::structure::PidGains;

    #[test]
    fn start_variants_move_the_shaping_frequencies_only() {
        // pid2+notch on the unit scale: the notch starts at ωn = 1 rad/s (its
        // guess times w_ref = 1); the variants put it at 0.1 and 0.3 rad/s and
        // leave every other parameter where the start has it.
        let s = build("pid2+notch");
        let mut p = s.initial_guess();
        p[0] = 7.0; // a warm start's Kp, say
        let v = s.start_variants(&p);
        assert_eq!(v.len(), 2);
        let wn = s.params().iter().position(|q| q.name == "notch.wn_rad_s").unwrap();
        for (vi, f) in v.iter().zip([0.1, 0.3]) {
            for (i, (&a, &b)) in vi.iter().zip(&p).enumerate() {
                if i == wn {
                    assert!((a - f).abs() < 1e-15, "ωn {a} vs {f}");
                } else {
                    assert_eq!(a, b, "parameter {i}");
                }
            }
        }
        // The first part is not a shaping part; two shaping parts give two each.
        assert!(build("pid2").start_variants(&build("pid2").initial_guess()).is_empty());
        let three = build("pid2+notch+lead");
        assert_eq!(three.start_variants(&three.initial_guess()).len(), 4);
    }

    #[test]
    fn series_is_the_product_with_prefixed_names() {
        let s = build("pid2+notch");
        let names: Vec<String> = s.params().into_iter().map(|p| p.name).collect();
        assert_eq!(
            names,
            [
                "pid2.kp",
                "pid2.ki",
                "pid2.kd",
                "pid2.wf_rad_s",
                "pid2.zf",
                "notch.wn_rad_s",
                "notch.width",
                "notch.depth"
            ]
        );
        let c = s.transfer_function(&[2.0, 3.0, 0.5, 10.0, 0.7, 10.0, 0.5, 0.2]).unwrap();
        // (50 s² + 200 s + 300)(s² + 2 s + 100) / ((s³ + 14 s² + 100 s)(s² + 10 s + 100))
        assert_coeffs(c.num().coeffs(), &[50.0, 300.0, 5700.0, 20600.0, 30000.0]);
        assert_coeffs(c.den().coeffs(), &[1.0, 24.0, 340.0, 2400.0, 10000.0, 0.0]);
        let a = build("pid2").transfer_function(&[2.0, 3.0, 0.5, 10.0, 0.7]).unwrap();
        let b = build("notch").transfer_function(&[10.0, 0.5, 0.2]).unwrap();
        assert_eq!(c, a.series(&b));
        assert!(s.has_integrator());
        assert!(s.formula().contains("C_pid2(s)·C_notch(s)"));
        let d = s.describe(&[2.0, 3.0, 0.5, 10.0, 0.7, 10.0, 0.5, 0.2]);
        assert_eq!(d[0], ("pid2.Kp".to_string(), 2.0, ""));
        assert!(d.iter().any(|(n, v, _)| n == "notch.ζz" && (v - 0.1).abs() < 1e-15));
    }

    #[test]
    fn series_gain_rules_and_repeated_parts() {
        // lead after a PID is gain-free; the first lead-family part keeps the gain otherwise.
        let s = build("pid2+lead");
        assert_eq!(s.n_params(), 7);
        assert_eq!(s.params()[5].name, "lead.wc_rad_s");
        let c = s.transfer_function(&[2.0, 3.0, 0.5, 10.0, 0.7, 2.0, 4.0]).unwrap();
        let lead = build("lead").transfer_function(&[1.0, 2.0, 4.0]).unwrap();
        let pid = build("pid2").transfer_function(&[2.0, 3.0, 0.5, 10.0, 0.7]).unwrap();
        assert_eq!(c, pid.series(&lead));
        let ll = build("lag+lead");
        let names: Vec<String> = ll.params().into_iter().map(|p| p.name).collect();
        assert_eq!(names, ["lag.k", "lag.wc_rad_s", "lag.ratio", "lead.wc_rad_s", "lead.ratio"]);
        assert!(!ll.has_integrator());
        let nn = build("pid2 + Notch + notch");
        assert_eq!(nn.name(), "pid2+notch+notch");
        assert_eq!(nn.params()[5].name, "notch_1.wn_rad_s");
        assert_eq!(nn.params()[8].name, "notch_2.wn_rad_s");
        let p = nn.initial_guess();
        let c = nn.transfer_function(&p).unwrap();
        assert_eq!(c.num().degree(), 6);
        assert_eq!(c.den().degree(), 7);
    }

    #[test]
    fn pid_form_comes_from_the_first_part() {
        let s = build("pid2z+notch");
        assert!(s.has_pid_form());
        let p = [0.5, 2.0, 0.25, 10.0, 0.7, 10.0, 0.5, 0.2];
        let g = s.pid_gains(&p).unwrap();
        assert_eq!(g, PidGains { kp: 0.5, ki: 2.0, kd: 0.5, wf_rad_s: 10.0, zf: 0.7 });
        // the notch takes its starting values (ωn = w_ref, ζp = 0.5, depth 0.1)
        assert_eq!(s.pid_warm_start(&g).unwrap(), [0.5, 2.0, 0.25, 10.0, 0.7, 1.0, 0.5, 0.1]);
        assert!(s.pid_gains(&p[..5]).is_none());
        for name in ["notch+pid2", "pid2-std+notch", "leadlag+notch", "pid1"] {
            assert!(!build(name).has_pid_form(), "{name}");
        }
    }
}
