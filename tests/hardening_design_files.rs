//! Hardening, bad design files: the design TOML through both of its readers
//! (analyze --plant and design), specifications no design can meet, and
//! extreme values in a design file, through the harness of `hardening_inputs`.

use crate::hardening_inputs::{case, check_all, extreme, fj_with, FJ_HEAD, TINY_SEARCH};

// ---------------------------------------------------------------- design TOML

#[test]
fn design_toml_fails_cleanly() {
    let t = |name: &str, toml: &str, names: &[&str]| {
        // Through both readers of a design file: analyze --plant and design.
        vec![
            case(&format!("analyze --plant: {name}"), &["analyze", "--plant", "d.toml"])
                .file("d.toml", toml)
                .names(names),
            case(&format!("design: {name}"), &["design", "d.toml", "--out", "r.json"])
                .file("d.toml", toml)
                .names(names),
        ]
    };
    let mut cases = Vec::new();
    cases.extend(t("not TOML at all", "this is not toml\n", &["d.toml", "line 1"]));
    cases.extend(t("unterminated string", "[plant]\ntype = \"flexible_joint\n", &["d.toml", "line 2"]));
    cases.extend(t("duplicate key", &fj_with("k_nm_per_rad = 10.0\n"), &["k_nm_per_rad", "line 9"]));
    cases.extend(t(
        "duplicate table",
        "[plant]\nnum = [1.0]\nden = [1.0, 1.0]\n[plant]\n",
        &["plant", "line 4"],
    ));
    cases.extend(t("unknown top-level table", "[plnat]\nk_nm_per_rad = 3.0\n", &["plnat", "line 1"]));
    cases.extend(t(
        "unknown key in [plant] (tf)",
        "[plant]\nnum = [1.0]\nden = [1.0, 1.0]\ngain = 3.0\n",
        &["gain", "line 4"],
    ));
    cases.extend(t("unknown key in [models]", "\n[models]\nstiffness = [1.0]\n", &["stiffness", "line 3"]));
    cases.extend(t(
        "unknown key in [design.search]",
        "[design.search]\n\nparticle = 3\n",
        &["particle", "line 3"],
    ));
    cases.extend(t(
        "unknown key in k_range",
        "[models]\nk_range = { from = 1.0, to = 2.0, n = 3 }\n",
        &["n", "line 2"],
    ));
    cases.extend(t(
        "wrong type: mass as string",
        &format!("{FJ_HEAD}k_nm_per_rad = 31.0\n").replace("mass_kg = 0.6", "mass_kg = \"heavy\""),
        &["mass_kg", "line 7"],
    ));
    cases.extend(t(
        "wrong type: num as table",
        "[plant]\nnum = { a = 1 }\nden = [1.0]\n",
        &["num", "line 2"],
    ));
    cases.extend(t(
        "wrong type: den of booleans",
        "[plant]\nnum = [1.0]\nden = [true, 2.0]\n",
        &["den", "line 3"],
    ));
    cases.extend(t(
        "malformed expression in den",
        "[plant]\nnum = [1.0]\nden = [1.0, \"2*\"]\n[plant.parameters]\nk = 1.0\n",
        &["den", "2*"],
    ));
    cases.extend(t(
        "wrong type: boolean stiffness",
        &fj_with("").replace("k_nm_per_rad = 31.0", "k_nm_per_rad = true"),
        &["k_nm_per_rad", "line 8"],
    ));
    cases.extend(t("wrong type: type = 3", "[plant]\ntype = 3\n", &["type", "line 2"]));
    cases.extend(t("k = nan", &fj_with("").replace("31.0", "nan"), &["k_nm_per_rad", "NaN"]));
    cases.extend(t("k = +inf", &fj_with("").replace("31.0", "+inf"), &["k_nm_per_rad", "inf"]));
    cases.extend(t(
        "ja = -inf",
        &fj_with("").replace("ja_kg_m2 = 0.03", "ja_kg_m2 = -inf"),
        &["ja_kg_m2", "inf"],
    ));
    cases.extend(t(
        "jm = nan",
        &fj_with("").replace("jm_kg_m2 = 0.004", "jm_kg_m2 = nan"),
        &["jm_kg_m2", "NaN"],
    ));
    cases.extend(t("ja = 0", &fj_with("").replace("ja_kg_m2 = 0.03", "ja_kg_m2 = 0.0"), &["ja_kg_m2", "0"]));
    cases.extend(t(
        "jm negative",
        &fj_with("").replace("jm_kg_m2 = 0.004", "jm_kg_m2 = -0.004"),
        &["jm_kg_m2", "-0.004"],
    ));
    cases.extend(t("k = 0", &fj_with("").replace("31.0", "0.0"), &["k_nm_per_rad", "0"]));
    cases.extend(t("k negative", &fj_with("").replace("31.0", "-31.0"), &["k_nm_per_rad", "-31"]));
    cases.extend(t("mass = 0", &fj_with("").replace("mass_kg = 0.6", "mass_kg = 0.0"), &["mass_kg", "0"]));
    cases.extend(t(
        "mass negative",
        &fj_with("").replace("mass_kg = 0.6", "mass_kg = -0.6"),
        &["mass_kg", "-0.6"],
    ));
    cases.extend(t("torque limit nan", &fj_with("torque_limit_nm = nan\n"), &["torque_limit_nm", "NaN"]));
    cases.extend(t("num = []", "[plant]\nnum = []\nden = [1.0, 2.0]\n", &["num"]));
    cases.extend(t("den = []", "[plant]\nnum = [1.0]\nden = []\n", &["den"]));
    cases.extend(t("num all zero", "[plant]\nnum = [0.0, 0.0]\nden = [1.0, 2.0]\n", &["num", "zero"]));
    cases.extend(t("den all zero", "[plant]\nnum = [1.0]\nden = [0.0, 0.0, 0.0]\n", &["den", "zero"]));
    cases.extend(t("num nan", "[plant]\nnum = [1.0, nan]\nden = [1.0, 2.0]\n", &["num[1]", "NaN"]));
    cases.extend(t("den -inf", "[plant]\nnum = [1.0]\nden = [1.0, -inf]\n", &["den[1]", "inf"]));
    cases.extend(t(
        "improper plant",
        "[plant]\nnum = [1.0, 0.0, 0.0]\nden = [1.0, 2.0]\n",
        &["plant", "improper"],
    ));
    cases.extend(t(
        "improper after stripping den zeros",
        "[plant]\nnum = [1.0, 1.0]\nden = [0.0, 0.0, 5.0]\n",
        &["plant", "improper"],
    ));
    cases.extend(t(
        "num/den with flexible_joint type",
        "[plant]\ntype = \"flexible_joint\"\nnum = [1.0]\nden = [1.0]\n",
        &["num"],
    ));
    cases.extend(t(
        "physical key on a tf plant",
        "[plant]\nnum = [1.0]\nden = [1.0, 1.0]\nmass_kg = 1.0\n",
        &["mass_kg"],
    ));
    cases.extend(t("tf type without den", "[plant]\ntype = \"transfer_function\"\nnum = [1.0]\n", &["den"]));
    // Design-only sections (analyze reads only [plant], so only through design).
    let d = |name: &str, toml: &str, names: &[&str]| {
        case(&format!("design: {name}"), &["design", "d.toml", "--out", "r.json"])
            .file("d.toml", toml)
            .names(names)
    };
    cases.push(d("models.k_nm_per_rad = []", "[models]\nk_nm_per_rad = []\n", &["k_nm_per_rad"]));
    cases.push(d("models.k with nan", "[models]\nk_nm_per_rad = [31.0, nan]\n", &["k_nm_per_rad", "NaN"]));
    cases.push(d("models.k negative", "[models]\nk_nm_per_rad = [31.0, -1.0]\n", &["k_nm_per_rad", "-1"]));
    cases.push(d("models.mass zero", "[models]\nmass_kg = [0.0]\n", &["mass_kg", "0"]));
    cases.push(d(
        "models k list and range",
        "[models]\nk_nm_per_rad = [1.0]\nk_range = { from = 1.0, to = 2.0, points = 2 }\n",
        &["k_range"],
    ));
    cases.push(d(
        "k_range 0 points",
        "[models]\nk_range = { from = 1.0, to = 2.0, points = 0 }\n",
        &["k_range", "0 points"],
    ));
    cases.push(d(
        "k_range inf end",
        "[models]\nk_range = { from = 1.0, to = inf, points = 3 }\n",
        &["k_range", "inf"],
    ));
    cases.push(d(
        "k_range huge",
        "[models]\nk_range = { from = 1.0, to = 2.0, points = 100000000 }\n",
        &["k_range", "100000000"],
    ));
    cases.push(d(
        "k_range negative points",
        "[models]\nk_range = { from = 1.0, to = 2.0, points = -2 }\n",
        &["k_range", "-2", "line 2"],
    ));
    cases.push(d(
        "models.plants improper",
        "[models]\nplants = [{ num = [1.0, 0.0], den = [1.0] }]\n",
        &["models.plants[0]", "improper"],
    ));
    cases.push(d(
        "models.plants empty den",
        "[models]\nplants = [{ num = [1.0], den = [] }]\n",
        &["models.plants[0]", "den"],
    ));
    cases.push(d(
        "variations on a tf plant",
        "[plant]\nnum = [1.0]\nden = [1.0, 1.0]\n[models]\nk_nm_per_rad = [1.0]\n",
        &["models"],
    ));
    cases.push(d(
        "requirements gm nan",
        "[requirements]\ngain_margin_db = nan\n",
        &["gain_margin_db", "NaN"],
    ));
    cases.push(d(
        "requirements gm negative",
        "[requirements]\ngain_margin_db = -1.0\n",
        &["gain_margin_db", "-1"],
    ));
    cases.push(d(
        "requirements pm inf",
        "[requirements]\nphase_margin_deg = inf\n",
        &["phase_margin_deg", "inf"],
    ));
    cases.push(d(
        "requirements pm > 180",
        "[requirements]\nphase_margin_deg = 181.0\n",
        &["phase_margin_deg", "181"],
    ));
    cases.push(d(
        "requirements ts zero",
        "[requirements]\nmax_settling_time_s = 0.0\n",
        &["max_settling_time_s", "0"],
    ));
    cases.push(d(
        "requirements ts -inf",
        "[requirements]\nmax_settling_time_s = -inf\n",
        &["max_settling_time_s", "inf"],
    ));
    cases.push(d("requirements ms < 1", "[requirements]\nmax_ms = 0.5\n", &["max_ms", "0.5"]));
    cases.push(d(
        "requirements noise gain without band",
        "[requirements]\nmax_noise_gain = 10.0\n",
        &["noise_band_from_rad_s"],
    ));
    cases.push(d(
        "requirements damping ratio > 1",
        "[requirements]\nmin_damping_ratio = 1.5\n",
        &["min_damping_ratio", "1.5"],
    ));
    cases.push(d(
        "requirements torque step nan",
        "[requirements]\ntorque_step_rad = nan\n",
        &["torque_step_rad", "NaN"],
    ));
    cases.push(d(
        "requirements bool as number",
        "[requirements]\nzero_steady_state_error = 1\n",
        &["zero_steady_state_error", "line 2"],
    ));
    cases.push(d("design structure unknown", "[design]\nstructure = \"pid9\"\n", &["pid9"]));
    cases.push(d("design objective unknown", "[design]\nobjective = \"speed\"\n", &["speed", "line 2"]));
    cases.push(d(
        "design search negative particles",
        "[design.search]\nparticles = -3\n",
        &["particles", "line 2"],
    ));
    cases.push(d(
        "design search float iterations",
        "[design.search]\niterations = 2.5\n",
        &["iterations", "line 2"],
    ));
    cases.push(d("design search seed overflow", "[design.search]\nseed = -1\n", &["seed", "line 2"]));
    cases.push(d(
        "convex_warm_start in the wrong table",
        "[design.search]\nconvex_warm_start = false\n",
        &["convex_warm_start", "line 2"],
    ));
    check_all("toml", &cases);
}

// ---------------------------------------------------------------- specifications no design can meet

#[test]
fn unmeetable_specifications_exit_3_naming_the_requirement() {
    let spec = |req: &str| format!("{}{TINY_SEARCH}\n[requirements]\n{req}\n", fj_with(""));
    let cases = vec![
        case("settling time 0.1 ms", &["design", "d.toml", "--out", "r.json"])
            .file("d.toml", &spec("max_settling_time_s = 0.0001"))
            .code(Some(3))
            .names(&["specification not met", "max_settling_time_s", "r.json"])
            .limit(60),
        case("torque 1 nN·m", &["design", "d.toml", "--out", "r.json"])
            .file("d.toml", &spec("max_torque_nm = 1e-9"))
            .code(Some(3))
            .names(&["specification not met", "max_torque_nm"])
            .limit(60),
        case("crossover above 1e7 rad/s", &["design", "d.toml", "--out", "r.json"])
            .file("d.toml", &spec("min_crossover_rad_s = 1e7"))
            .code(Some(3))
            // The tiny search ends on an unstable design here, so the binding requirement
            // named is `closed_loop_stable`; any named requirement is accepted.
            .names(&["specification not met", "(best design found written to r.json)"])
            .limit(60),
    ];
    check_all("unmeetable", &cases);
}

// ---------------------------------------------------------------- extreme inputs

#[test]
fn extreme_hang_design_file_fast_pole() {
    extreme(
        case("tf plant with pole at -1e200", &["analyze", "--plant", "d.toml"])
            .file("d.toml", "[plant]\nnum = [1.0]\nden = [1e-200, 1.0]\n"),
    );
}

#[test]
fn extreme_overshoot_nan_is_not_rejected() {
    extreme(
        case("max_overshoot_pct = nan", &["design", "d.toml", "--out", "r.json"])
            .file(
                "d.toml",
                &format!("{}{TINY_SEARCH}\n[requirements]\nmax_overshoot_pct = nan\n", fj_with("")),
            )
            .names(&["max_overshoot_pct", "NaN"]),
    );
}
