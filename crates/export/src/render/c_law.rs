//! The complete law ([`crate::law::ImplementedLaw`]) in C, appended to the
//! `--format c` header: its own state (`NAME_law_state`), a bumpless start
//! (`NAME_law_start`), the limited step law `NAME_update(st, r, qa[, qm])`
//! and, with a move, `NAME_move_start`/`NAME_move_update(st, t, qa[, qm])`,
//! in exactly the operations and order of [`crate::law::LawRun`].

use super::lit;
use crate::law::{AntiWindup, ImplementedLaw, Signal};
use std::fmt::Write;

/// How the law's cascades run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// Plain C: transposed direct form II sections, in `NAME_real`.
    Plain,
    /// CMSIS-DSP `arm_biquad_cascade_df1_f32` (direct form I, its
    /// coefficient layout `{b0, b1, b2, −a1, −a2}` per stage), in `float32_t`.
    CmsisF32,
}

/// The C expression a part reads in the step law and in a move.
fn input(signal: Signal) -> (&'static str, &'static str) {
    match signal {
        Signal::Reference => ("r", "0"),
        Signal::Error => ("e", "e"),
        Signal::Link => ("link", "link"),
        Signal::Motor => ("motor", "motor"),
    }
}

/// The block (module doc); `checked`: the rounding check's summary
/// ([`crate::rounding::summary`]).
pub fn render(s: &mut String, law: &ImplementedLaw, name: &str, checked: Option<&str>, backend: Backend) {
    let cmsis = backend == Backend::CmsisF32;
    let up = name.to_ascii_uppercase();
    let n = |v: f64| format!("({name}_real){}", lit(v));
    let _ = writeln!(s, "/* ---- The complete law: every part of the controller, the output limited, with");
    let _ = writeln!(s, " * anti-windup of the integral action and a bumpless start (flexloop export).");
    match &law.integral {
        Some(i) => {
            let _ = writeln!(
                s,
                " * The integral action K/s (K = {} N·m/(rad·s)) is split off and realized once, as",
                lit(i.gain)
            );
            let _ = writeln!(
                s,
                " * the register st->integ: I = b0·e + integ; integ = b1·e + I (a1 = -1 exactly)."
            );
        }
        None => {
            let why = law.split_note.as_deref().unwrap_or("the controller has no integral action");
            let _ = writeln!(
                s,
                " * No integral action is split off ({why}): the output is limited, no anti-windup."
            );
        }
    }
    for p in &law.parts {
        let _ = writeln!(s, " *   {}{}: {}", if p.plus { "+" } else { "-" }, p.id, p.what);
    }
    match law.limit {
        Some(l) => {
            let _ =
                writeln!(s, " * u is limited to ±{up}_U_MAX = ±{} (the arm's torque limit, N·m).", lit(l));
        }
        None => {
            let _ = writeln!(s, " * u is not limited (the result gives no actuator limit).");
        }
    }
    let bc = law.back_calculation();
    if law.integral.is_some() {
        match (law.anti_windup, bc) {
            (AntiWindup::Conditional, _) => {
                let _ = writeln!(
                    s,
                    " * Anti-windup: conditional integration (the integral is held while the output is"
                );
                let _ = writeln!(s, " * limited and the error drives it further out).");
            }
            (_, Some((g, tt))) => {
                let _ = writeln!(
                    s,
                    " * Anti-windup: back-calculation, integ += {up}_AW_GAIN·(u_sat − u), {up}_AW_GAIN = Ts/T_t,"
                );
                let _ = writeln!(
                    s,
                    " * T_t = {} s (the integral time R(0)/K), Ts/T_t = {}. Define",
                    lit(tt),
                    lit(g)
                );
                let _ = writeln!(
                    s,
                    " * {up}_CONDITIONAL_INTEGRATION 1 before the include for conditional integration, or"
                );
                let _ = writeln!(s, " * {up}_AW_GAIN 0 for none.");
            }
            (_, None) => {
                let _ = writeln!(
                    s,
                    " * Anti-windup: off ({up}_AW_GAIN 0: R(0)/K ≤ 0 gives no tracking time). Define"
                );
                let _ = writeln!(
                    s,
                    " * {up}_CONDITIONAL_INTEGRATION 1 before the include for conditional integration."
                );
            }
        }
    }
    if let Some(line) = checked {
        for l in wrap(line) {
            let _ = writeln!(s, " * {l}");
        }
    }
    let measured = &law.measured;
    let args: Vec<String> = measured.iter().map(|m| format!("{name}_real {m}")).collect();
    let _ = writeln!(s, " * Usage, once every Ts (1 kHz: from the timer interrupt):");
    let _ =
        writeln!(s, " *   static {name}_law_state law;  {name}_law_start(&law, u0);   (u0: the output now)");
    let _ = writeln!(s, " *   u = {name}_update(&law, r, {});", measured.join(", "));
    if law.motion.is_some() {
        let _ = writeln!(
            s,
            " * or along the planned move, t = 0, Ts, 2·Ts, … from its start (the arm at rest at q0):"
        );
        let _ = writeln!(
            s,
            " *   {name}_move_start(&law, u0);   u = {name}_move_update(&law, t, {});",
            measured.join(", ")
        );
    }
    let _ = writeln!(s, " */");
    if let Some(l) = law.limit {
        let _ = writeln!(s, "#define {up}_U_MAX {}", lit(l));
    }
    let _ =
        writeln!(s, "#ifndef {up}_AW_GAIN\n#define {up}_AW_GAIN {}\n#endif", lit(bc.map_or(0.0, |b| b.0)));
    let _ = writeln!(
        s,
        "#ifndef {up}_CONDITIONAL_INTEGRATION\n#define {up}_CONDITIONAL_INTEGRATION {}\n#endif",
        u8::from(law.anti_windup == AntiWindup::Conditional)
    );
    for p in &law.parts {
        let _ =
            writeln!(s, "#define {up}_LAW_{}_SECTIONS {}", p.id.to_ascii_uppercase(), p.sos.sections.len());
    }
    let _ = writeln!(s, "\n/* The law's state: the integral and each part's delay registers. */\ntypedef struct {{\n  {name}_real integ;");
    for p in &law.parts {
        let id = p.id.to_ascii_uppercase();
        if cmsis {
            let _ = writeln!(
                s,
                "  arm_biquad_casd_df1_inst_f32 {};\n  float32_t {}_state[4 * {up}_LAW_{id}_SECTIONS];",
                p.id, p.id
            );
        } else {
            let _ = writeln!(s, "  {name}_real {}[{up}_LAW_{id}_SECTIONS][2];", p.id);
        }
    }
    let _ = writeln!(s, "}} {name}_law_state;\n");
    for p in law.parts.iter().filter(|_| cmsis) {
        let _ = writeln!(
            s,
            "/* {}: CMSIS-DSP DF1 stages {{b0, b1, b2, a1, a2}} with a1, a2 negated against",
            p.what
        );
        let _ = writeln!(s, " * (1 + a1 z^-1 + a2 z^-2): y = b0 x + b1 x1 + b2 x2 + a1 y1 + a2 y2. */");
        let _ = writeln!(
            s,
            "static const float32_t {name}_law_{}_coeffs[5 * {up}_LAW_{}_SECTIONS] = {{",
            p.id,
            p.id.to_ascii_uppercase()
        );
        let k = p.sos.sections.len();
        for (i, sec) in p.sos.sections.iter().enumerate() {
            let v = [sec.b[0], sec.b[1], sec.b[2], -sec.a[1], -sec.a[2]];
            let body = v.iter().map(|&x| format!("{}f", lit(x as f32 as f64))).collect::<Vec<_>>().join(", ");
            let _ = writeln!(s, "  {body}{}", if i + 1 < k { "," } else { "" });
        }
        let _ = writeln!(s, "}};\n");
    }
    for p in law.parts.iter().filter(|_| !cmsis) {
        let _ = writeln!(s, "/* {}: b0, b1, b2, a1, a2 per section (a0 = 1). */", p.what);
        let _ = writeln!(
            s,
            "static const {name}_real {name}_law_{}_sos[{up}_LAW_{}_SECTIONS][5] = {{",
            p.id,
            p.id.to_ascii_uppercase()
        );
        let k = p.sos.sections.len();
        for (i, sec) in p.sos.sections.iter().enumerate() {
            let v = [sec.b[0], sec.b[1], sec.b[2], sec.a[1], sec.a[2]];
            let body = v.iter().map(|&x| n(x)).collect::<Vec<_>>().join(", ");
            let _ = writeln!(s, "  {{{body}}}{}", if i + 1 < k { "," } else { "" });
        }
        let _ = writeln!(s, "}};\n");
    }
    if cmsis {
        let _ = writeln!(
            s,
            "/* One sample of one of the law's cascades. */\nstatic inline float32_t {name}_law_cascade(arm_biquad_casd_df1_inst_f32 *S, float32_t x) {{\n  float32_t y;\n  arm_biquad_cascade_df1_f32(S, &x, &y, 1);\n  return y;\n}}\n"
        );
    } else {
        let _ = writeln!(
        s,
        "/* One sample of one of the law's cascades. */\nstatic inline {name}_real {name}_law_cascade({name}_real (*r)[2], const {name}_real (*c)[5], int n, {name}_real x) {{\n  int i;\n  for (i = 0; i < n; ++i) {{\n    {name}_real y = c[i][0] * x + r[i][0];\n    r[i][0] = c[i][1] * x - c[i][3] * y + r[i][1];\n    r[i][1] = c[i][2] * x - c[i][4] * y;\n    x = y;\n  }}\n  return x;\n}}\n"
    );
    }
    let _ =
        writeln!(s, "/* Zero state, the integral at u0: the first output is u0 when the errors are 0. */");
    let _ =
        writeln!(s, "static inline void {name}_law_start({name}_law_state *st, {name}_real u0) {{\n  int i;");
    let _ = writeln!(s, "  st->integ = {};", if law.integral.is_some() { "u0" } else { "0" });
    if law.integral.is_none() {
        let _ = writeln!(s, "  (void)u0;");
    }
    for p in &law.parts {
        let id = p.id;
        if cmsis {
            let _ = writeln!(
                s,
                "  arm_biquad_cascade_df1_init_f32(&st->{id}, {up}_LAW_{}_SECTIONS, {name}_law_{id}_coeffs, st->{id}_state);",
                id.to_ascii_uppercase()
            );
        } else {
            let _ = writeln!(
                s,
                "  for (i = 0; i < {up}_LAW_{}_SECTIONS; ++i) {{\n    st->{id}[i][0] = 0;\n    st->{id}[i][1] = 0;\n  }}",
                id.to_ascii_uppercase()
            );
        }
    }
    if cmsis || law.parts.is_empty() {
        let _ = writeln!(s, "  (void)i;");
    }
    let _ = writeln!(s, "}}\n");
    // The common sample: signals r, e, link, motor and extra (u_ff).
    let _ = writeln!(
        s,
        "/* One sample from the signals each part reads, extra (the feedforward) added before\n * the limit: the limited output. */\nstatic inline {name}_real {name}_law_sample({name}_law_state *st, {name}_real r, {name}_real e, {name}_real link, {name}_real motor, {name}_real extra) {{"
    );
    let _ = writeln!(s, "  {name}_real u = extra, sat;");
    if let Some(i) = &law.integral {
        let _ = writeln!(s, "  {name}_real before = st->integ, v = {} * e + st->integ;", n(i.section.b[0]));
        let _ = writeln!(s, "  st->integ = {} * e + v;\n  u = u + v;", n(i.section.b[1]));
    }
    for p in &law.parts {
        let (x, _) = input(p.signal);
        let op = if p.plus { "+" } else { "-" };
        if cmsis {
            let _ = writeln!(s, "  u = u {op} {name}_law_cascade(&st->{}, {x});", p.id);
        } else {
            let _ = writeln!(
                s,
                "  u = u {op} {name}_law_cascade(st->{}, {name}_law_{}_sos, {up}_LAW_{}_SECTIONS, {x});",
                p.id,
                p.id,
                p.id.to_ascii_uppercase()
            );
        }
    }
    let used: Vec<&str> = law.parts.iter().map(|p| input(p.signal).0).collect();
    for v in ["r", "e", "link", "motor"] {
        if !(used.contains(&v) || v == "e" && law.integral.is_some()) {
            let _ = writeln!(s, "  (void){v};");
        }
    }
    match law.limit {
        Some(_) => {
            let _ = writeln!(s, "  sat = u > ({name}_real){up}_U_MAX ? ({name}_real){up}_U_MAX : (u < -({name}_real){up}_U_MAX ? -({name}_real){up}_U_MAX : u);");
            if law.integral.is_some() {
                let _ = writeln!(s, "#if {up}_CONDITIONAL_INTEGRATION\n  if (sat != u && ((e > 0) == (u > sat))) st->integ = before;\n#else\n  (void)before;\n  st->integ = st->integ + ({name}_real){up}_AW_GAIN * (sat - u);\n#endif");
            }
        }
        None => {
            let _ = writeln!(s, "  sat = u;");
            if law.integral.is_some() {
                let _ = writeln!(s, "  (void)before;");
            }
        }
    }
    let _ = writeln!(s, "  return sat;\n}}\n");
    let motor_arg = if measured.len() > 1 { "qm" } else { "0" };
    let y = measured[0];
    let _ = writeln!(
        s,
        "/* One sample of the step law for the reference r: the limited output. */\nstatic inline {name}_real {name}_update({name}_law_state *st, {name}_real r, {}) {{\n  return {name}_law_sample(st, r, r - {y}, {y}, {motor_arg}, 0);\n}}\n",
        args.join(", ")
    );
    if law.motion.is_some() {
        let _ = writeln!(
            s,
            "/* Bumpless start of the move: the first output is u0 with the arm at rest at q0. */\nstatic inline void {name}_move_start({name}_law_state *st, {name}_real u0) {{\n  {name}_real qa_ref, qm_ref, u_ff;\n  {name}_move_ref(0, &qa_ref, &qm_ref, &u_ff);\n  (void)qa_ref;\n  (void)qm_ref;\n  {name}_law_start(st, u0 - u_ff);\n}}\n"
        );
        let motor = if measured.len() > 1 { "qm - qm_ref" } else { "0" };
        let _ = writeln!(
            s,
            "/* One sample of the move at t_s seconds from its start: the limited output. */\nstatic inline {name}_real {name}_move_update({name}_law_state *st, {name}_real t_s, {}) {{\n  {name}_real qa_ref, qm_ref, u_ff;\n  {name}_move_ref(t_s, &qa_ref, &qm_ref, &u_ff);\n{}  return {name}_law_sample(st, 0, qa_ref - qa, qa - qa_ref, {motor}, u_ff);\n}}\n",
            args.join(", "),
            if measured.len() > 1 { "" } else { "  (void)qm_ref;\n" }
        );
    }
}

/// `text` in lines of at most about 90 characters (at spaces).
pub(crate) fn wrap(text: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    for w in text.split(' ') {
        let last = out.last_mut().expect("one line");
        if !last.is_empty() && last.chars().count() + 1 + w.chars().count() > 90 {
            out.push(w.to_string());
        } else {
            if !last.is_empty() {
                last.push(' ');
            }
            last.push_str(w);
        }
    }
    out
}
