//! `flexloop certify`: prove that a controller keeps the arm stable, with
//! GM ≥ g dB and PM ≥ p°, at every point of a continuous (k, mass, angle)
//! box — or show where it does not.

use crate::args::CertifyArgs;
use crate::layout::{Align, Kind, Table};
use crate::{files, CliError, EXIT_INFEASIBLE};
use design::box_certify::{self, ArmBox, BoxCertificate, RequirementResult, Verdict};
use design::controller::Controller;
use design::model_set::{BoxPlant, ParametricPlant, PlantSpec};
use plant::FlexibleJoint;
use plant::TransferFunction;

/// Default stiffness range, N·m/rad (the paper's k values span it).
const DEFAULT_K: (f64, f64) = (10.0, 55.0);

pub fn run(a: &CertifyArgs) -> Result<(), CliError> {
    let k_flag = a.k.as_deref().map(|s| parse_range("--k", s)).transpose()?;
    let mass_flag = a.mass.as_deref().map(|s| parse_range("--mass", s)).transpose()?;
    if let Some(q) = a.angle {
        if !(q.is_finite() && (0.0..std::f64::consts::FRAC_PI_2).contains(&q)) {
            return Err(CliError::input(format!("--angle: value {q} must be in [0, pi/2) rad")));
        }
    }
    for (flag, v) in [("--gm", a.gm), ("--pm", a.pm)] {
        if let Some(v) = v {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CliError::input(format!("{flag}: value {v} must be a finite number >= 0")));
            }
        }
    }
    if let Some(pm) = a.pm {
        if pm > 179.0 {
            return Err(CliError::input(format!("--pm: value {pm} must be at most 179 degrees")));
        }
    }
    if let Some(gm) = a.gm {
        if gm > 100.0 {
            return Err(CliError::input(format!("--gm: value {gm} must be at most 100 dB")));
        }
    }

    // Controller, plant, the box from the result and the requirement defaults.
    // A parametric plant's box: the result's, or the design file's [models].
    let mut parametric_box = None;
    let (c, plant_spec, file_box, req) = match (&a.result, &a.num, &a.den) {
        (Some(path), None, None) => {
            let r = files::read_result(path)?;
            let c = r.controller().map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
            let text = files::read_text(path)?;
            let v: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| CliError::input(format!("{}: not valid JSON: {e}", path.display())))?;
            let fb = if matches!(r.plant, PlantSpec::Parametric(_)) {
                parametric_box =
                    r.uncertainty_box().map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
                FileBox::default()
            } else {
                uncertainty_box(&v).map_err(|e| CliError::input(format!("{}: {e}", path.display())))?
            };
            (c, r.plant.clone(), fb, Some((r.requirements.gain_margin_db, r.requirements.phase_margin_deg)))
        }
        (None, Some(n), Some(d)) => {
            let num = files::parse_coefficients("--num", n)?;
            let den = files::parse_coefficients("--den", d)?;
            let c = TransferFunction::new(&num, &den)?;
            c.require_proper("--num/--den")?;
            let c = Controller::single(c);
            let (spec, req) = match &a.plant {
                Some(p) => {
                    let f = files::read_design_file(p)?;
                    let r = (f.requirements.gain_margin_db, f.requirements.phase_margin_deg);
                    if matches!(f.plant, PlantSpec::Parametric(_)) {
                        parametric_box = f
                            .models
                            .uncertainty_box(&f.plant)
                            .map_err(|e| CliError::input(format!("{}: {e}", p.display())))?;
                    }
                    (f.plant, Some(r))
                }
                None => (PlantSpec::FlexibleJoint(FlexibleJoint::table1()), None),
            };
            (c, spec, FileBox::default(), req)
        }
        _ => return Err(CliError::input("give RESULT.json or --num/--den (not both)")),
    };
    let gm = a.gm.or(req.map(|r| r.0)).unwrap_or(20.0);
    let pm = a.pm.or(req.map(|r| r.1)).unwrap_or(40.0);

    let interval_plant = match (&a.plant_num, &a.plant_den) {
        (Some(n), Some(d)) => {
            if k_flag.is_some() || mass_flag.is_some() || a.angle.is_some() {
                return Err(CliError::input(
                    "--k/--mass/--angle apply to the flexible-joint arm, not to --plant-num/--plant-den",
                ));
            }
            Some((
                parse_interval_coefficients("--plant-num", n)?,
                parse_interval_coefficients("--plant-den", d)?,
            ))
        }
        _ => None,
    };
    let cert = match (plant_spec, interval_plant) {
        (_, Some((num, den))) => {
            let fam = box_certify::interval_plant_family(one_channel(&c, "an interval plant")?, &num, &den)?;
            box_certify::certify_family(&fam, gm, pm)?
        }
        (PlantSpec::FlexibleJoint(fj), None) => {
            let bx = ArmBox {
                k_nm_per_rad: k_flag.or(file_box.k).unwrap_or(DEFAULT_K),
                mass_kg: mass_flag.or(file_box.mass).unwrap_or((fj.mass_kg, fj.mass_kg)),
                angle_max_rad: a.angle.or(file_box.angle).unwrap_or(0.0),
                base: fj,
            };
            bx.validate().map_err(|e| CliError::input(format!("box: {e}")))?;
            box_certify::certify_arm_box_controller(&c, &bx, gm, pm, Default::default())?
        }
        (PlantSpec::Parametric(spec), None) => {
            if k_flag.is_some() || mass_flag.is_some() || a.angle.is_some() {
                return Err(CliError::input(
                    "--k/--mass/--angle apply only to a flexible_joint plant (this plant is parametric: its box is its [models] ranges)",
                ));
            }
            let pp = match parametric_box.map(|b| b.base) {
                Some(BoxPlant::Parametric(pp)) => pp,
                _ => std::sync::Arc::new(ParametricPlant::new(spec, Default::default())?),
            };
            if let Some(why) = pp.proof_obstacle() {
                return Err(CliError {
                    message: format!(
                        "not proved: {why}, so the box proof does not apply; `flexloop design` checks such a box on its refined grid"
                    ),
                    code: EXIT_INFEASIBLE,
                });
            }
            let fam = box_certify::MultilinearFamily::of(pp.proof_family(), c.clone())?;
            box_certify::certify_family(&fam, gm, pm)?
        }
        (PlantSpec::TransferFunction(t), None) => {
            if k_flag.is_some() || mass_flag.is_some() || a.angle.is_some() {
                return Err(CliError::input(
                    "--k/--mass/--angle apply only to a flexible_joint plant (this plant is a fixed transfer function)",
                ));
            }
            let g = PlantSpec::TransferFunction(t).transfer_function()?;
            let c = one_channel(&c, "a transfer-function plant")?;
            let fam = box_certify::MultilinearFamily {
                names: vec![],
                ranges: vec![],
                loop_at: Box::new(|_p: &[f64]| Ok((c.den().mul(g.den()), c.num().mul(g.num())))),
                exact_at: Box::new(|_p: &[f64]| {
                    use plant::exact::ExactPoly;
                    let (dc, nc) = (ExactPoly::from_poly(c.den()), ExactPoly::from_poly(c.num()));
                    Ok((dc.mul(&ExactPoly::from_poly(g.den())), nc.mul(&ExactPoly::from_poly(g.num()))))
                }),
            };
            box_certify::certify_family(&fam, gm, pm)?
        }
    };
    if a.json {
        let json = serde_json::to_string_pretty(&cert).map_err(|e| CliError::input(e.to_string()))?;
        crate::outln!("{json}");
    } else {
        print_certificate(&cert);
    }
    if cert.certified {
        Ok(())
    } else {
        Err(CliError { message: cert.summary.clone(), code: EXIT_INFEASIBLE })
    }
}

/// The feedback channel of a controller on one signal (the margins do not
/// depend on its reference path), or an error saying that `plant` measures
/// one signal.
fn one_channel<'a>(k: &'a Controller, plant: &str) -> Result<&'a TransferFunction, CliError> {
    match k.feedback() {
        [c] => Ok(c),
        f => Err(CliError::input(format!(
            "the controller has {} feedback channels; {plant} measures one signal",
            f.len()
        ))),
    }
}

/// Coefficients each given as a number or an interval `LO:HI`, descending
/// powers of s; the error names the flag and the token.
fn parse_interval_coefficients(flag: &str, s: &str) -> Result<Vec<(f64, f64)>, CliError> {
    let cleaned = s.trim().trim_start_matches('[').trim_end_matches(']');
    let mut out = Vec::new();
    for tok in cleaned.split(|c: char| c == ',' || c.is_whitespace()).filter(|t| !t.is_empty()) {
        let num = |t: &str| -> Result<f64, CliError> {
            match t.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(CliError::input(format!("{flag}: \"{tok}\" is not a number or an interval LO:HI"))),
            }
        };
        let (lo, hi) = match tok.split_once(':') {
            Some((a, b)) => (num(a)?, num(b)?),
            None => {
                let v = num(tok)?;
                (v, v)
            }
        };
        if lo > hi {
            return Err(CliError::input(format!("{flag}: interval \"{tok}\" is reversed (LO must be ≤ HI)")));
        }
        out.push((lo, hi));
    }
    if out.is_empty() {
        return Err(CliError::input(format!("{flag}: no coefficients given")));
    }
    Ok(out)
}

/// The optional `uncertainty_box` of a result file.
#[derive(Default)]
struct FileBox {
    k: Option<(f64, f64)>,
    mass: Option<(f64, f64)>,
    angle: Option<f64>,
}

fn uncertainty_box(v: &serde_json::Value) -> Result<FileBox, String> {
    let Some(b) = v.get("uncertainty_box").filter(|b| !b.is_null()) else {
        return Ok(FileBox::default());
    };
    let range = |name: &str| -> Result<Option<(f64, f64)>, String> {
        match b.get(name) {
            None | Some(serde_json::Value::Null) => Ok(None),
            Some(r) => {
                let get = |end: &str| {
                    r.get(end)
                        .and_then(|x| x.as_f64())
                        .ok_or_else(|| format!("uncertainty_box.{name}.{end}: missing or not a number"))
                };
                let (lo, hi) = (get("from")?, get("to")?);
                check_range(&format!("uncertainty_box.{name}"), lo, hi)?;
                Ok(Some((lo, hi)))
            }
        }
    };
    let angle = match b.get("angle_max_rad") {
        None | Some(serde_json::Value::Null) => None,
        Some(x) => {
            let q = x.as_f64().ok_or("uncertainty_box.angle_max_rad: not a number")?;
            if !(0.0..std::f64::consts::FRAC_PI_2).contains(&q) {
                return Err(format!("uncertainty_box.angle_max_rad: value {q} must be in [0, pi/2) rad"));
            }
            Some(q)
        }
    };
    Ok(FileBox { k: range("k_nm_per_rad")?, mass: range("mass_kg")?, angle })
}

fn check_range(name: &str, lo: f64, hi: f64) -> Result<(), String> {
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(format!("{name}: {lo}:{hi} is not a pair of finite numbers"));
    }
    if lo <= 0.0 {
        return Err(format!("{name}: value {lo} must be > 0"));
    }
    if lo > hi {
        return Err(format!("{name}: {lo}:{hi} is empty (FROM must not exceed TO)"));
    }
    Ok(())
}

/// Parse "FROM:TO" (finite, 0 < FROM ≤ TO; FROM = TO is a single value).
fn parse_range(flag: &str, s: &str) -> Result<(f64, f64), CliError> {
    let bad = || {
        CliError::input(format!("{flag}: \"{s}\" is not FROM:TO (two numbers separated by ':', e.g. 10:55)"))
    };
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    check_range(flag, a, b).map_err(CliError::input)?;
    Ok((a, b))
}

fn fmt_v(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_infinite() => "inf".into(),
        Some(x) => format!("{x:.3}"),
        None => "—".into(),
    }
}

fn where_text(r: &RequirementResult, names: &[(String, f64, f64)]) -> String {
    match (&r.worst_arm_point, &r.worst_point) {
        (Some(p), _) => format!(
            "k = {} N·m/rad, M = {} kg, angle = {} rad",
            g4(p.k_nm_per_rad),
            g4(p.mass_kg),
            g4(p.angle_rad)
        ),
        (None, Some(p)) if !p.is_empty() && p.len() == names.len() => p
            .iter()
            .zip(names)
            .map(|(v, (n, _, _))| format!("{n} = {}", g4(*v)))
            .collect::<Vec<_>>()
            .join(", "),
        (None, Some(p)) if !p.is_empty() => format!("{p:?}"),
        _ => String::new(),
    }
}

fn print_certificate(c: &BoxCertificate) {
    crate::textln!("flexloop certify — {}", c.summary);
    if let Some(b) = &c.arm_box {
        let (m1, m2) = b.gravity_stiffness_range_nm_per_rad();
        crate::textln!(
            "box: k ∈ [{}, {}] N·m/rad, M ∈ [{}, {}] kg, |angle| ≤ {} rad (gravity stiffness m ∈ [{}, {}] N·m/rad); loop order {}",
            plant::fmt_g(b.k_nm_per_rad.0),
            plant::fmt_g(b.k_nm_per_rad.1),
            plant::fmt_g(b.mass_kg.0),
            plant::fmt_g(b.mass_kg.1),
            plant::fmt_g(b.angle_max_rad),
            g4(m1),
            g4(m2),
            c.loop_order
        );
    } else if c.parameters.is_empty() {
        crate::textln!(
            "plant: fixed transfer function (no uncertain parameters); loop order {}",
            c.loop_order
        );
    } else {
        let p: Vec<String> = c.parameters.iter().map(|(n, lo, hi)| format!("{n} ∈ [{lo}, {hi}]")).collect();
        crate::textln!("plant with uncertain parameters: {}; loop order {}", p.join(", "), c.loop_order);
    }
    crate::outln!();
    let mut t = Table::new("")
        .col("requirement", Kind::Key, Align::Left)
        .col("verdict", Kind::Num, Align::Left)
        .col("worst (proved ≥ / seen)", Kind::Num, Align::Left)
        .col("where", Kind::Text, Align::Left);
    for r in &c.requirements {
        let worst = if r.requirement == "stability" {
            String::new()
        } else if r.verdict == Verdict::Violated && r.worst_observed.is_none() {
            format!("{} / unstable", fmt_v(r.worst_lower_bound))
        } else {
            format!("{} / {} {}", fmt_v(r.worst_lower_bound), fmt_v(r.worst_observed), r.unit)
        };
        t.row([r.requirement.to_string(), r.verdict.to_string(), worst, where_text(r, &c.parameters)]);
    }
    t.print();
    crate::outln!();
    for r in &c.requirements {
        crate::textln!("{} (required: {}): {}", r.requirement, r.required, r.method);
        if let Some(reg) = &r.failing_region {
            let bb = &reg.bounding_box;
            let axes: Vec<String> = reg
                .axes
                .iter()
                .enumerate()
                .map(|(i, n)| format!("{n} ∈ [{}, {}]", g4(bb.lo[i]), g4(bb.hi[i])))
                .collect();
            if r.requirement == "stability" {
                crate::textln!(
                    "  failing region: within {}; {:.2} % of the box proved to fail, {:.2} % on the boundary ({} boundary sub-boxes, resolved to 1/{:.0} of each range)",
                    axes.join(", "),
                    100.0 * reg.proved_failing_fraction,
                    100.0 * reg.boundary_fraction,
                    reg.boundary_box_count,
                    1.0 / reg.boundary_rel_width
                );
            } else {
                crate::textln!(
                    "  not proved to hold on {:.2} % of the box, within {} ({} sub-boxes at 1/{:.0} of each range, each with a failing point or undecided)",
                    100.0 * reg.boundary_fraction,
                    axes.join(", "),
                    reg.boundary_box_count,
                    1.0 / reg.boundary_rel_width
                );
            }
        }
        if let (Some(reg), Some(b)) = (&r.failing_region, &c.arm_box) {
            print_slices(reg, b);
        }
        if r.verdict == Verdict::Violated
            && r.requirement != "stability"
            && c.requirements[0].verdict == Verdict::Proved
        {
            if let Some(_p) = &r.worst_point {
                crate::textln!("  witness: {}", where_text(r, &c.parameters));
            }
        }
    }
    let g = &c.grid_peaks;
    crate::textln!(
        "Ms ≤ {} (at {}), disk GM ≥ {} dB, disk PM ≥ {} deg — {}",
        fmt_v(g.worst_ms),
        g.worst_ms_point.as_ref().map(|p| format!("{p:?}")).unwrap_or_else(|| "—".into()),
        fmt_v(g.worst_disk_gain_margin_db),
        fmt_v(g.worst_disk_phase_margin_deg),
        g.method
    );
    crate::textln!(
        "cost: {} sub-boxes, {} vertex-pair tests, {} candidate frequencies, {} point evaluations, {:.3} s (stability {:.3} s, GM {:.3} s, PM {:.3} s, grid {:.3} s)",
        c.cost.boxes,
        c.cost.pair_tests,
        c.cost.candidate_frequencies,
        c.cost.point_evaluations,
        c.time_s,
        c.requirements[0].time_s,
        c.requirements[1].time_s,
        c.requirements[2].time_s,
        c.grid_peaks.time_s
    );
}

/// The failing region along a few stiffness slices: the exact boundary
/// crossings (gravity stiffness and, at angle 0, payload mass, with the
/// root's frequency) and the stability class between them.
fn print_slices(reg: &box_certify::FailingRegion, b: &ArmBox) {
    let gl = b.base.g_m_s2 * b.base.l_m;
    let fmt_m = |m: f64| {
        if b.angle_max_rad == 0.0 && gl > 0.0 {
            format!("M = {} kg", fixed_or_sci(m / gl, 5))
        } else {
            format!("m = {m:.5} N·m/rad")
        }
    };
    for sl in &reg.slices {
        let k = sl.point[0];
        let (lo, hi) = b.gravity_stiffness_range_nm_per_rad();
        let mut edges = vec![lo];
        edges.extend(sl.crossings.iter().map(|c| c.value));
        edges.push(hi);
        let parts: Vec<String> = sl
            .classes
            .iter()
            .enumerate()
            .map(|(i, cl)| format!("{cl} for {} … {}", fmt_m(edges[i]), fmt_m(edges[i + 1])))
            .collect();
        let roots: Vec<String> = sl
            .crossings
            .iter()
            .map(|c| format!("{} (closed-loop roots at ±j{} rad/s)", fmt_m(c.value), g4(c.freq_rad_s)))
            .collect();
        let boundary =
            if roots.is_empty() { String::new() } else { format!("; boundary at {}", roots.join(", ")) };
        crate::textln!("    k = {k:.4}: {}{boundary}", parts.join(", "));
    }
}

/// A value with 4 decimals in fixed point where that reads well
/// (1e-3 ≤ |v| < 1e6), else in scientific notation with 4 decimals: box
/// ends near 1e±160 neither print as 160 digits nor as 0.0000.
fn g4(v: f64) -> String {
    fixed_or_sci(v, 4)
}

/// [`g4`] with `digits` decimals.
fn fixed_or_sci(v: f64, digits: usize) -> String {
    if v == 0.0 || !v.is_finite() || (1e-3..1e6).contains(&v.abs()) {
        format!("{v:.digits$}")
    } else {
        format!("{v:.digits$e}")
    }
}
