//! The arm without gravity stiffness (issue 26): g = 0 (moving in a
//! horizontal plane) and the operating angle |q0| = π/2 are valid models.
//! By hand, with no damping, eq. 6's denominator is then
//! `Ja·Jm·s⁴ + (Ja + Jm)·k·s²` = s²·(Ja·Jm·s² + (Ja + Jm)·k): a rigid-body
//! double integrator and the joint mode at ω2 = √((Ja + Jm)·k/(Ja·Jm)),
//! 93.7194 rad/s for Table 1's inertias at k = 31 N·m/rad
//! (√(0.034·31/0.00012) = √8783.33…). A negative g stays refused.

use crate::support::{flexloop, scratch};

#[test]
fn analyze_without_gravity_shows_the_double_integrator_and_the_joint_mode() {
    let o = flexloop(&["analyze", "--gravity", "0"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}{}", String::from_utf8_lossy(&o.stderr));
    let w2 = (0.034_f64 * 31.0 / 0.00012).sqrt();
    assert!(out.contains("L(s) = (31) / (0.00012 s^4 + 1.054 s^2)"), "{out}");
    assert!(out.contains(&format!("poles: ±j{}, 0 (multiplicity 2) rad/s", plant::fmt_g(w2))), "{out}");
    assert!(
        out.contains(&format!("mode frequencies: ω1 = 0 rad/s, ω2 = {} rad/s", plant::fmt_g(w2))),
        "{out}"
    );
    let o = flexloop(&["analyze", "--gravity", "-9.81"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("g_m_s2"));
}

#[test]
fn an_operating_angle_of_pi_over_2_is_accepted_and_beyond_it_refused() {
    let fj = plant::FlexibleJoint::default();
    let half_pi = std::f64::consts::FRAC_PI_2;
    let g = fj.transfer_function_at_angle(half_pi).unwrap();
    // The gravity stiffness is M·g·l·cos(π/2 in binary) ≈ 6e-17 of M·g·l:
    // the constant coefficient M·g·l·k·cos q0 is that small.
    let c0 = *g.den().coeffs().last().unwrap();
    assert!(c0 > 0.0 && c0 < 1e-14, "{c0}");
    let e = fj.transfer_function_at_angle(half_pi.next_up()).unwrap_err().to_string();
    assert!(e.contains("|q0| must be at most π/2 rad"), "{e}");

    // In a design file the angle interval may reach π/2; the box without
    // gravity (g = 0) gives finite physical points.
    let dir = scratch("horizontal-arm");
    let file = dir.join("d.toml");
    std::fs::write(
        &file,
        format!(
            "[plant]\ntype = \"flexible_joint\"\nja_kg_m2 = 0.03\njm_kg_m2 = 0.004\ng_m_s2 = 9.81\nl_m = 0.135\n\
             mass_kg = 0.6\nk_nm_per_rad = 31.0\n[models]\nangle_rad = {{ from = 0.0, to = {half_pi} }}\n"
        ),
    )
    .unwrap();
    let f: design::DesignFile = toml::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let bx = f.models.uncertainty_box(&f.plant).unwrap().unwrap();
    let (lo, hi) = bx.gravity_stiffness_range_nm_per_rad().expect("an arm box");
    assert!((0.0..1e-15).contains(&lo) && (hi - 0.6 * 9.81 * 0.135).abs() < 1e-12, "{lo} {hi}");
    let arm = design::family::ArmBox {
        base: plant::FlexibleJoint { g_m_s2: 0.0, ..plant::FlexibleJoint::default() },
        k_nm_per_rad: (10.0, 55.0),
        mass_kg: (0.3, 1.2),
        angle_max_rad: half_pi,
    };
    arm.validate().unwrap();
    assert_eq!(arm.gravity_stiffness_range_nm_per_rad(), (0.0, 0.0));
    let p = arm.point(31.0, 0.0);
    assert!(p.mass_kg.is_finite() && p.angle_rad.is_finite(), "{p:?}");
    let a = arm.arm_at(31.0, 0.0);
    assert!(a.mass_kg.is_finite() && a.transfer_function().is_ok(), "{a:?}");
}

/// Designing the horizontal arm with link-angle feedback alone fails today
/// (issue 26: the search ends at degenerate parameters); the exit line says
/// the result is degenerate, not merely short of the specification.
#[test]
fn a_degenerate_best_design_says_so_on_the_exit_line() {
    let dir = scratch("horizontal-design");
    let file = dir.join("h.toml");
    let k31 = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/paper-k31.toml"),
    )
    .unwrap();
    assert!(k31.contains("g_m_s2 = 9.81"));
    std::fs::write(&file, k31.replace("g_m_s2 = 9.81", "g_m_s2 = 0.0")).unwrap();
    let out = dir.join("r.json");
    let o = flexloop(&["design", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    let last = err.lines().last().unwrap_or_default();
    assert!(last.starts_with("flexloop: specification not met:"), "{err}");
    assert!(last.contains("; degenerate: ") && last.contains("search bound"), "{last}");
    assert!(out.exists());
}
