//! Command-line arguments (clap), in one place.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "flexloop",
    version,
    about = "Design and certify robust compensators for the flexible-joint arm and other SISO plants",
    long_about = TOP_LONG_HELP
)]
pub struct Cli {
    /// Print tables and text at full width; by default they fit the terminal
    /// (100 columns when the output is not a terminal).
    #[arg(long, global = true)]
    pub wide: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Evaluate a plant as the paper did: poles, step response, margins over all crossings, unity-feedback stability.
    #[command(long_about = ANALYZE_LONG_HELP)]
    Analyze(AnalyzeArgs),
    /// Reproduce the paper's Table 2 with what each number really is.
    #[command(long_about = REPRODUCE_LONG_HELP)]
    Reproduce(ReproduceArgs),
    /// Design a robust compensator (default: the paper's arm over k ∈ [10, 55] N·m/rad × M ∈ [0.3, 1.2] kg with the robustness requirements).
    #[command(long_about = DESIGN_LONG_HELP)]
    Design(DesignArgs),
    /// Export a design result: json, matlab (MATLAB/Octave script), python (python-control), c, rust or cmsis (the complete discrete law), text.
    #[command(long_about = EXPORT_LONG_HELP)]
    Export(ExportArgs),
    /// Compare the plant alone (unity feedback) with the compensated loop of a design result.
    #[command(long_about = COMPARE_LONG_HELP)]
    Compare(CompareArgs),
    /// Write a self-contained report of a design result (HTML, Markdown, PNG and SVG plots).
    #[command(long_about = REPORT_LONG_HELP)]
    Report(ReportArgs),
    /// Sweep a designed compensator over the arm's stiffness (and payload mass): worst cases and where the spec holds.
    #[command(long_about = SWEEP_LONG_HELP)]
    Sweep(SweepArgs),
    /// Evaluate a given controller (coefficients) over a design file's models and box, checked like a design; writes a RESULT.json.
    #[command(long_about = EVALUATE_LONG_HELP)]
    Evaluate(EvaluateArgs),
    /// Prove stability, GM and PM over the continuous (k, mass, angle) box of the arm, or show where they fail.
    #[command(long_about = CERTIFY_LONG_HELP)]
    Certify(CertifyArgs),
    /// Plan a move of the arm for a design (smooth reference, flat feedforward) and simulate it on the nonlinear arm at the box's corners.
    #[command(long_about = MOVE_LONG_HELP)]
    Move(MoveArgs),
    /// Serve an interactive design page on 127.0.0.1: sliders per controller parameter, the box's plots and proof live.
    #[command(long_about = SERVE_LONG_HELP)]
    Serve(ServeArgs),
}

#[derive(Args, Debug)]
pub struct ServeArgs {
    /// A design file (TOML) or a design result (JSON); default the main job's design (designs/paper-robust.toml).
    #[arg(value_name = "DESIGN.toml | RESULT.json")]
    pub file: Option<PathBuf>,
    /// The design file of a RESULT.json: lets the page run the design and write results for other parameter values.
    #[arg(long, value_name = "DESIGN.toml")]
    pub design: Option<PathBuf>,
    /// TCP port (0: any free port, printed on start).
    #[arg(long, default_value_t = 8421)]
    pub port: u16,
    /// Listen on this address instead of 127.0.0.1 (e.g. 0.0.0.0: every interface; anyone who reaches it can drive the page).
    #[arg(long, value_name = "ADDRESS")]
    pub listen: Option<std::net::IpAddr>,
}

const SERVE_LONG_HELP: &str = "\
Serve the interactive design page of a design on http://127.0.0.1:PORT/ (the
address is printed on start; Ctrl-C stops the server). Open it in a browser:
everything the page uses is served by flexloop itself (no network needed).

The page shows, for the design's controller and its uncertainty box: Bode
magnitude and phase, Nyquist near −1, the pole-zero map, the closed-loop
reference step and load-torque response of every drawn model (the design's
scenarios and the grid's worst gain- and phase-margin points), the nonlinear
arm (the largest planned move the design lists, else its reference steps),
each model's margins, and the certification table: each requirement's bound,
worst value over the box and where, verdict.

One slider per controller parameter (log scale for a parameter searched on
one, within the bounds a design searches) with a numeric field beside it.
While a slider moves, every plot, the margins and the table follow (the table
is the box on a 12 × 12 grid); on release the box proof of stability, GM and
PM runs and each shows proved, violated or undecided (as flexloop certify).
Buttons: run the design (a design file; its progress is streamed), certify
(the refined grid, the proof, the nonlinear arm, as flexloop compare), and
download the result file and each export format (as flexloop export).

With a DESIGN.toml and no result, the page starts at the structure's search
starting point: press Design. A RESULT.json is shown as written; give its
design file with --design to design from the page or to download a result
for other parameter values (re-certified like flexloop evaluate).

Only 127.0.0.1 is served unless --listen names another address; a loopback
server answers only requests addressed to 127.0.0.1/localhost.

Exit codes: 0 stopped by Ctrl-C; 2 bad input (file, port in use).";

#[derive(Args, Debug)]
pub struct MoveArgs {
    /// Design result written by `flexloop design` (the flexible-joint arm, with its torque limit).
    #[arg(value_name = "RESULT.json")]
    pub result: PathBuf,
    /// End angle of the link, rad (|q| ≤ π/2).
    #[arg(long, allow_hyphen_values = true)]
    pub to: f64,
    /// Start angle, rad (default 0).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub from: f64,
    /// Duration of the move, s (default: the shortest whose feedforward torque stays within --torque-fraction of the limit at the box's heaviest payload).
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
    /// Fraction of the torque limit the feedforward may use when choosing the duration.
    #[arg(long, default_value_t = design::moves::DEFAULT_TORQUE_FRACTION, allow_hyphen_values = true)]
    pub torque_fraction: f64,
    /// Stiffness k̂ of the feedforward's model arm, N·m/rad (default: the box's softest k).
    #[arg(long, value_name = "N·m/rad", allow_hyphen_values = true)]
    pub ff_k: Option<f64>,
    /// Payload M̂ of the feedforward's model arm, kg (default: the box's lightest payload).
    #[arg(long, value_name = "kg", allow_hyphen_values = true)]
    pub ff_mass: Option<f64>,
    /// Simulate the sampled law an export implements at this sample time (Tustin), s, instead of the continuous law.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub ts: Option<f64>,
    /// Arithmetic of the sampled law (with --ts), as flexloop export implements it.
    #[arg(long, default_value = "f64", value_parser = ["f64", "f32", "q31", "q15"])]
    pub numeric: String,
    /// Anti-windup of the sampled law's integral action (with --ts).
    #[arg(long, default_value = "back-calculation", value_parser = ["back-calculation", "conditional", "off"])]
    pub anti_windup: String,
    /// Print the JSON report instead of the text report.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON report to this file.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Overwrite an existing --out file.
    #[arg(long)]
    pub force: bool,
}

const MOVE_LONG_HELP: &str = "\
Plan a rest-to-rest move of the link angle from --from to --to rad for the
design in RESULT.json and simulate it on the nonlinear arm (eqs. 4–5, sin qa,
the torque limit) at every corner of the result's (k, M) box and at the
nominal point.

The reference is qa_ref(t) = q0 + (q1 − q0)·p(t/T), p(τ) = 126τ⁵ − 420τ⁶ +
540τ⁷ − 315τ⁸ + 70τ⁹ (rest to rest, continuous to its fourth derivative); the
flat feedforward of a model arm (k̂, M̂: --ff-k, --ff-mass; default the box's
softest joint and lightest payload, so that the model's error never pushes
the arm past the target) gives the motor reference and the torque
(qm_ref = qa_ref + (Ja·q̈a_ref + M̂·g·l·sin qa_ref)/k̂, u_ff = Jm·q̈m_ref −
k̂·(qa_ref − qm_ref)); the law is u = u_ff + C_link·(qa_ref − qa)
[+ C_motor·(qm_ref − qm)], saturated, with back-calculation anti-windup on the
integral action (tracking time the channel's integral time). T is --duration or
the shortest that keeps |u_ff| within --torque-fraction of the limit at the
heaviest payload, and at least three periods of the slowest joint mode.

With --ts the runs use the sampled-data law that flexloop export implements
at that sample time (every channel discretized by Tustin, the integral action
split off, the output limited with --anti-windup; in --numeric arithmetic),
the torque held between samples: the simulation exported code is held to.

Per arm: the 2 % settling time from the start of the move, overshoot (% of the
move), peak |τ|, time in saturation, and (moves from 0) the same move as a
reference step through the design's own reference path. A move along which
M·g·l·cos q leaves the design's box is refused (the design is not certified
there).

Exit codes: 0 every run meets the result's [requirements.move] (or there is
none); 3 one fails (the report is still printed and written); 2 bad input.";

/// Overrides of the flexible-joint parameters (Table 1 by default).
#[derive(Args, Debug, Default, Clone)]
pub struct PhysicalArgs {
    /// Joint stiffness k, N·m/rad.
    #[arg(long, allow_hyphen_values = true)]
    pub k: Option<f64>,
    /// Link mass M, kg.
    #[arg(long, allow_hyphen_values = true)]
    pub mass: Option<f64>,
    /// Link inertia Ja, kg·m².
    #[arg(long, allow_hyphen_values = true)]
    pub ja: Option<f64>,
    /// Motor inertia Jm, kg·m².
    #[arg(long, allow_hyphen_values = true)]
    pub jm: Option<f64>,
    /// Distance to the link's centre of gravity l, m.
    #[arg(long, allow_hyphen_values = true)]
    pub length: Option<f64>,
    /// Gravitational acceleration g, m/s².
    #[arg(long, allow_hyphen_values = true)]
    pub gravity: Option<f64>,
    /// Viscous damping on the link, N·m·s/rad.
    #[arg(long, allow_hyphen_values = true)]
    pub link_damping: Option<f64>,
    /// Viscous damping on the motor, N·m·s/rad.
    #[arg(long, allow_hyphen_values = true)]
    pub motor_damping: Option<f64>,
}

#[derive(Args, Debug)]
pub struct AnalyzeArgs {
    /// Design file whose [plant] table gives the plant (e.g. designs/paper.toml).
    #[arg(long, value_name = "FILE.toml")]
    pub plant: Option<PathBuf>,
    /// Loop numerator coefficients, descending powers of s ("1 2 3" or "1,2,3"); with
    /// --controller-num/--controller-den, the plant's.
    #[arg(long, allow_hyphen_values = true, requires = "den")]
    pub num: Option<String>,
    /// Loop denominator coefficients, descending powers of s; with --controller-num/--controller-den, the plant's.
    #[arg(long, allow_hyphen_values = true, requires = "num")]
    pub den: Option<String>,
    /// Controller numerator coefficients, descending powers of s: the loop analysed is C·G, with the
    /// plant G from --num/--den, --plant or the arm's parameters.
    #[arg(long, allow_hyphen_values = true, requires = "controller_den")]
    pub controller_num: Option<String>,
    /// Controller denominator coefficients, descending powers of s.
    #[arg(long, allow_hyphen_values = true, requires = "controller_num")]
    pub controller_den: Option<String>,
    #[command(flatten)]
    pub physical: PhysicalArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct DesignArgs {
    /// Design file (TOML, see designs/). Default: the paper's arm over k ∈ [10, 55] N·m/rad ×
    /// M ∈ [0.3, 1.2] kg with the robustness requirements (designs/paper-robust.toml).
    pub file: Option<PathBuf>,
    /// Compensator structure, e.g. pid2z (default), pid2, pid2+notch, tf3/3i (overrides the file);
    /// leadlag, leadlag+notch and tf3/3 have no integral action: they need
    /// requirements.zero_steady_state_error = false.
    #[arg(long)]
    pub structure: Option<String>,
    /// Random seed of the global search, 0 to 2⁶⁴ − 1 (overrides the file).
    #[arg(long, allow_hyphen_values = true, value_parser = parse_seed)]
    pub seed: Option<u64>,
    #[command(flatten)]
    pub output: ResultOutput,
    /// When stderr is not a terminal, print one progress line per stage there
    /// (`flexloop: progress: …`); on a terminal the stage is always shown.
    #[arg(long)]
    pub progress: bool,
}

/// Where a result file goes and how it is reported (`design`, `evaluate`).
#[derive(Args, Debug)]
pub struct ResultOutput {
    /// Where to write the result JSON (an existing file needs --force). Without
    /// --out: flexloop-result.json, replacing an earlier flexloop result there
    /// (never any other file).
    #[arg(long, value_name = "RESULT.json")]
    pub out: Option<PathBuf>,
    /// Overwrite an existing output file.
    #[arg(long)]
    pub force: bool,
    /// Print the result JSON on stdout instead of the text report (the result file is still
    /// written, to --out or flexloop-result.json, and its path named on stderr: one line,
    /// "result written to FILE", or the specification-not-met error naming it).
    #[arg(long)]
    pub json: bool,
    /// Also print every requirement on every scenario (not only the worst case of each).
    #[arg(long)]
    pub verbose: bool,
}

#[derive(Args, Debug)]
pub struct EvaluateArgs {
    /// Design file (TOML, see designs/) whose plant, models, uncertainty box and requirements the
    /// controller is checked on. Default: designs/paper-robust.toml's (the paper's arm over
    /// k ∈ [10, 55] N·m/rad × M ∈ [0.3, 1.2] kg with the robustness requirements).
    pub file: Option<PathBuf>,
    /// Controller numerator coefficients, descending powers of s ("1 2 3" or "1,2,3").
    #[arg(long, allow_hyphen_values = true, requires = "den", conflicts_with_all = ["structure", "param"])]
    pub num: Option<String>,
    /// Controller denominator coefficients, descending powers of s.
    #[arg(long, allow_hyphen_values = true, requires = "num")]
    pub den: Option<String>,
    /// Catalog structure of the controller given by --param (a name such as "pid2z" or a series
    /// "pid2z+notch", see `flexloop design --help`). Default: the design file's
    /// design.structure.
    #[arg(long, requires = "param")]
    pub structure: Option<String>,
    /// A parameter of the structure as NAME=VALUE, by its symbol or its ASCII name, in the unit
    /// `flexloop design` prints it (e.g. --param Kp=0.034 --param ωf=22.6, or wf_rad_s=22.6; in a
    /// series prefixed by the part: notch.wn_rad_s=2.46). Every parameter once; repeat the flag or
    /// separate with commas.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub param: Vec<String>,
    #[command(flatten)]
    pub output: ResultOutput,
}

/// `--seed`: a non-negative integer; a negative or fractional one is named
/// as such rather than as clap's "invalid digit found in string".
fn parse_seed(s: &str) -> Result<u64, String> {
    s.trim().parse::<u64>().map_err(|_| format!("{s} is not a non-negative integer (0 to {})", u64::MAX))
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// Design result written by `flexloop design`.
    #[arg(value_name = "RESULT.json")]
    pub result: PathBuf,
    /// Output format.
    #[arg(long, value_parser = ["json", "matlab", "python", "c", "rust", "cmsis", "text"])]
    pub format: String,
    /// Arithmetic of the generated code: f64, f32, q31 or q15 (c and rust: default f64; cmsis: f32, q31 or q15, default f32), its coefficients rounded and checked so.
    #[arg(long, value_parser = ["f64", "f32", "q31", "q15"])]
    pub numeric: Option<String>,
    /// Anti-windup of the complete law's integral action (c, rust).
    #[arg(long, default_value = "back-calculation", value_parser = ["back-calculation", "conditional", "off"])]
    pub anti_windup: String,
    /// Where to write the export (default: standard output).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Overwrite an existing --out file.
    #[arg(long)]
    pub force: bool,
    /// Sample time of the discrete controller, seconds (required for --format c). The sampled
    /// loops (controller by --method, plant by ZOH, the specification's delay_samples of
    /// computation delay) are checked against the design's specification: when one fails, the
    /// output is still written and the exit code is 3.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub ts: Option<f64>,
    /// Discretization of the controller (the plant is always sampled by ZOH).
    #[arg(long, default_value = "tustin", value_parser = ["tustin", "zoh"])]
    pub method: String,
    /// Tustin prewarping frequency, rad/s (gain and phase exact there).
    #[arg(long, value_name = "RAD_S", allow_hyphen_values = true)]
    pub prewarp: Option<f64>,
    /// Prefix of the generated C identifiers.
    #[arg(long, default_value = "flexloop_ctrl")]
    pub name: String,
    /// A planned move written by `flexloop move --out`: its reference, feedforward and tracking law are exported beside the controller (c, rust, cmsis, python, matlab, json, text).
    #[arg(long = "move", value_name = "MOVE.json")]
    pub move_file: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct CompareArgs {
    /// Design result written by `flexloop design`.
    #[arg(value_name = "RESULT.json")]
    pub result: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ReportArgs {
    /// Design result written by `flexloop design`.
    #[arg(value_name = "RESULT.json")]
    pub result: PathBuf,
    /// Directory to write the report into (created whole, or not at all).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace an existing DIR.
    #[arg(long)]
    pub force: bool,
    /// Motor torque limit of the nonlinear arm runs, N·m: used when the result's plant has none,
    /// and replacing the plant's own limit when it has one (the report says so).
    #[arg(long, value_name = "NM", allow_hyphen_values = true)]
    pub torque_limit: Option<f64>,
    /// Reference step of the nonlinear run, rad (default: the requirements' torque_step_rad).
    #[arg(long, value_name = "RAD", allow_hyphen_values = true)]
    pub step_rad: Option<f64>,
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// Design result written by `flexloop design` (its plant must be the flexible-joint arm).
    #[arg(value_name = "RESULT.json")]
    pub result: PathBuf,
    /// Stiffness range FROM:TO, N·m/rad (default: the result's uncertainty
    /// box — its stiffness interval, or the range of its listed values —,
    /// else 5:100).
    #[arg(long, value_name = "FROM:TO", allow_hyphen_values = true)]
    pub k_range: Option<String>,
    /// Number of stiffness values (linearly spaced, 1 to 1000000).
    #[arg(long, default_value_t = 1000, allow_hyphen_values = true)]
    pub points: i64,
    /// Link (payload) mass range FROM:TO, kg (default: the result's
    /// uncertainty box's mass interval or listed masses, else the result's mass only).
    #[arg(long, value_name = "FROM:TO", allow_hyphen_values = true)]
    pub mass_range: Option<String>,
    /// Number of mass values (default 20 with --mass-range).
    #[arg(long, allow_hyphen_values = true)]
    pub mass_points: Option<i64>,
    /// Print the JSON report instead of the text report.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON report to this file.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Overwrite an existing --out file.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args, Debug)]
pub struct CertifyArgs {
    /// Design result written by `flexloop design` (controller and plant); or give --num/--den.
    #[arg(value_name = "RESULT.json", required_unless_present = "num")]
    pub result: Option<PathBuf>,
    /// Controller numerator coefficients, descending powers of s (instead of RESULT.json).
    #[arg(long, allow_hyphen_values = true, requires = "den", conflicts_with = "result")]
    pub num: Option<String>,
    /// Controller denominator coefficients, descending powers of s.
    #[arg(long, allow_hyphen_values = true, requires = "num")]
    pub den: Option<String>,
    /// Design file whose [plant] table gives the arm for --num/--den (default: the paper's Table 1).
    #[arg(long, value_name = "FILE.toml", requires = "num")]
    pub plant: Option<PathBuf>,
    /// Joint stiffness range FROM:TO, N·m/rad (default: the result's uncertainty box, else 10:55).
    #[arg(long, value_name = "FROM:TO", allow_hyphen_values = true)]
    pub k: Option<String>,
    /// Payload mass range FROM:TO, kg (default: the result's uncertainty box, else the plant's mass).
    #[arg(long, value_name = "FROM:TO", allow_hyphen_values = true)]
    pub mass: Option<String>,
    /// Plant numerator with interval coefficients, descending powers of s: each
    /// coefficient a number or an interval LO:HI (e.g. "31" or "25:35"); with
    /// --plant-den, certifies the controller on every plant of that family.
    #[arg(
        long,
        value_name = "COEFFS",
        allow_hyphen_values = true,
        requires = "plant_den",
        conflicts_with = "plant"
    )]
    pub plant_num: Option<String>,
    /// Plant denominator with interval coefficients (see --plant-num), e.g.
    /// "1.2e-4 0 1.0:1.1 0 20:30".
    #[arg(long, value_name = "COEFFS", allow_hyphen_values = true, requires = "plant_num")]
    pub plant_den: Option<String>,
    /// Largest operating angle |q0|, rad, 0 ≤ q0 ≤ π/2 (default: the result's box, else 0).
    #[arg(long, value_name = "MAX_RAD", allow_hyphen_values = true)]
    pub angle: Option<f64>,
    /// Required gain margin, dB (default: the requirement of RESULT.json or of the --plant file, else 20).
    #[arg(long, value_name = "DB", allow_hyphen_values = true)]
    pub gm: Option<f64>,
    /// Required phase margin, degrees (default: the requirement of RESULT.json or of the --plant file, else 40).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub pm: Option<f64>,
    /// Print the certificate as JSON.
    #[arg(long)]
    pub json: bool,
}

// The long help of each command (`flexloop CMD --help`; `-h` shows the first
// line only): what it prints, its options in context, its limits and exit
// codes. README.md gives one line per command and points here.

const TOP_LONG_HELP: &str = "\
Design and certify robust compensators for the flexible-joint arm and other\n\
SISO plants.\n\
\n\
`flexloop design` with no arguments designs the robust compensator of the\n\
paper's arm over its uncertainty box and certifies it; `flexloop certify\n\
RESULT.json` proves stability, GM and PM of a result over the continuous box.\n\
`flexloop <command> --help` gives the details of each command.\n\
\n\
Exit codes: 0 success; 2 bad input (one line on stderr naming the field and\n\
the value); 3 specification not met (design, evaluate, certify, and export\n\
--ts when a sampled loop fails the design's specification; the output is still\n\
written); 4 I/O failure on an output (a full disk, an unwritable directory, a\n\
failing standard output; one line naming the path). A closed pipe (`flexloop\n\
sweep … | head`) ends quietly with 0.\n\
\n\
Text output fits the terminal's width (100 columns when standard output is not\n\
a terminal): long table cells wrap inside their column, a table still too wide\n\
is split into column groups repeating its key column, long lines wrap at\n\
words; no number is cut. --wide (before or after the command) prints\n\
everything at full width, one line per table row.\n\
\n\
Files: every output is written whole or not at all, through a hidden temporary\n\
(.flexloop-PID-N.tmp) in the target's directory, published by an atomic\n\
no-clobber rename (renameat2 RENAME_NOREPLACE, or link(2)): of concurrent\n\
writers without --force exactly one succeeds, the others say the file exists.\n\
Temporaries left by a killed run are removed by the next one once their\n\
process is gone. Input files (design files, --plant, RESULT.json) must be\n\
regular files of at most 64 MiB. A RESULT.json whose parameters do not rebuild\n\
its controller coefficients is refused, naming both. Coefficients are in\n\
descending powers of s everywhere (\"1 2 3\" or \"1,2,3\").";

const ANALYZE_LONG_HELP: &str = "\
Evaluate a plant as the paper did, correctly: poles and mode frequencies, DC\n\
gain, open-loop and closed-loop (unity feedback) step metrics, every gain and\n\
phase crossover, the bands where L(jω) is real and negative, Ms, Mt and the\n\
disk margin, closed-loop stability (stable, unstable, or marginal: a root\n\
exactly on the jω axis).\n\
\n\
The plant is the flexible-joint arm of Table 1, with any parameter overridden\n\
by --k, --mass, --ja, --jm, --length, --gravity, --link-damping,\n\
--motor-damping; or the [plant] table of a design file (--plant FILE.toml); or\n\
any loop given by --num/--den (coefficients in descending powers of s).\n\
\n\
--controller-num/--controller-den analyse the loop C·G of a controller and a\n\
plant given separately (the plant from --num/--den, --plant or the arm's\n\
parameter flags); the JSON then has the controller beside the loop. Every\n\
exact multiple pole is printed once with its multiplicity ((s + 1)²⁰: −1,\n\
multiplicity 20) instead of a cluster spread by rounding. Open-loop pole\n\
counts (right half-plane, jω axis) take the exact axis roots of the\n\
denominator and classify the other computed poles within 1e-8·|p| of the axis,\n\
since a rounded product's undamped modes lie within rounding of it.\n\
Coefficients beyond 2^±128 are rescaled by a power of two (exactly) first, so\n\
--num \"1e160 2e160\" --den \"1e160 3e160 1e160 0\" gives the numbers of --num\n\
\"1 2\" --den \"1 3 1 0\". --json prints the analysis as JSON.";

const REPRODUCE_LONG_HELP: &str = "\
Print the paper's Table 2 beside flexloop's numbers, with what each printed\n\
number really is (the undamped arm never settles and has no phase margin).\n\
--json prints the table as JSON.";

const DESIGN_LONG_HELP: &str = "\
Design a robust compensator for the plant, models and requirements of a design\n\
file (TOML, see designs/), and certify it. Without FILE:\n\
designs/paper-robust.toml, the paper's arm over every stiffness k ∈ [10, 55]\n\
N·m/rad and payload M ∈ [0.3, 1.2] kg with the robustness requirements.\n\
\n\
Prints, in order: the controller (structure, parameters with their units,\n\
coefficients); the open-loop vs compensated comparison per scenario; the\n\
certification table (each requirement's bound, its worst value over the\n\
scenarios and over the box with where it occurs, the verdict); the\n\
nonlinear-arm runs; the worst reference settling time; how the result was\n\
checked (\"certified: YES — …\") and its scope (the gravity stiffness M·g·l·cos\n\
q0 the box covers, also in the result's uncertainty_box). --verbose also\n\
prints every requirement on every scenario.\n\
\n\
The result JSON goes to --out FILE (an existing file needs --force) or, by\n\
default, to flexloop-result.json, which may replace an earlier flexloop result\n\
but no other file; --out is checked to be writable before the design runs.\n\
With --json the result JSON is printed on stdout instead of the text report;\n\
the file is still written and stderr names it in one line\n\
(\"result written to FILE\", or the specification-not-met error).\n\
\n\
--structure overrides the file's compensator structure: an elementary\n\
structure (pid2, pid1, pid2-std, pid2z, pi, pd2, lead, lag, leadlag, leadlag2,\n\
notch, lowpass2, tf<m>/<n>, tf<m>/<n>i) or a series of them joined by + (e.g.\n\
pid2z+notch); pid2-dual, for an arm with plant.sensors = [\"link\", \"motor\"],\n\
feeds back both angles (a link PID and a motor PD) and is used alone.\n\
tf<m>/<n> is the general controller of numerator degree m and\n\
denominator degree n (0 ≤ m ≤ n, 1 ≤ n ≤ 8; e.g. tf3/3, tf2/3): stable poles,\n\
zeros in either half-plane, K = C(0); tf<m>/<n>i puts one of its n poles at\n\
s = 0 (K = lim s·C(s)). --seed overrides the random seed of the global search.\n\
\n\
--progress: when stderr is not a terminal, one\n\
\"flexloop: progress: [t s] stage\" line per stage there; on a terminal a\n\
spinner always shows the elapsed time, the stage and the evaluations so far.\n\
\n\
A design refuses more than 200 models up front (time and memory grow linearly\n\
with the model count: give a range as an interval instead); the default design\n\
peaks at about 10 MB resident.\n\
\n\
Exit code 3 when the specification cannot be met: the best design is still\n\
written and every failing requirement is named.";

const EVALUATE_LONG_HELP: &str = "\
Check a hand-made controller over a design file's models and uncertainty box\n\
exactly like a design's final certification, with no search: every scenario\n\
exactly, the box on the final grid with refinement, the proof of stability, GM\n\
and PM over an arm box, the nonlinear arm when required. Default FILE:\n\
designs/paper-robust.toml.\n\
\n\
The controller is given by its coefficients in descending powers of s (--num\n\
\"…\" --den \"…\", e.g. your own PID), or by a catalog structure's parameters, by\n\
symbol or ASCII name, in the units `flexloop design` prints them (e.g.\n\
--structure pid2z --param Kd=0.12,ωc=2.8,ζc=0.05,ωf=22.6,ζf=1.15).\n\
\n\
Prints the same report and certification table as `design` and writes a result\n\
file with the same --out / --force / default flexloop-result.json rule\n\
(--json, --verbose as for design): its structure is transfer_function with an\n\
empty parameters list (or the structure and its parameters), and compare,\n\
report, export, sweep and certify read it like a design's.\n\
\n\
Exit codes: 0 certified; 3 not (the result is still written, the failing\n\
requirements named); 2 bad input, naming the flag and the value.";

const EXPORT_LONG_HELP: &str = "\
Export a design result's controller: json, matlab (a script that runs in\n\
Octave with the control package and in MATLAB), python (python-control), c\n\
(the discrete controller as second-order sections with a step function, and\n\
the complete law), rust, cmsis, text (with the parameters' units). --name\n\
sets the prefix of the generated C identifiers; --out FILE writes atomically\n\
(default: standard output).\n\
\n\
Sampled loop. With --ts the sampled loop's margins are shown beside the\n\
continuous ones. The sampled loop is the controller discretized by --method\n\
(tustin, the default, or zoh; --prewarp sets Tustin's prewarping frequency,\n\
rad/s), the plant by ZOH and the specification's delay_samples of computation\n\
delay z⁻ᵈ; with the default Tustin this is exactly the loop the design's\n\
acceptance checks, so at the specification's sample time the export prints the\n\
design's own sampled margins. Its margins are computed in the w-plane from the\n\
continuous data, accurate at any sample time\n\
(tests/reference/sampled_fixtures.json, 1e-2 … 1e-12 s). Every sampled loop is\n\
checked against the design's requirements (every crossover); a loss of the\n\
specification is flagged next to the number, the output is still written and\n\
the exit code is 3.\n\
\n\
Limits on --ts. It must be at most the Nyquist limit π/ω_max over the\n\
controller's and plants' non-zero poles and zeros, and at least the smallest\n\
accurate sample time: the smallest two-significant-digit value at which the\n\
printed double-precision coefficients reproduce the discretized controller to\n\
1e-4 (second-order sections; for python and matlab also the expanded num/den\n\
in z, which fail first), checked at it and at 1.25, 1.6 and 2 times it. That\n\
limit is one number per controller, plants, method and format (a bisection on\n\
the fixed grid of two-digit values, independent of the --ts asked for): below\n\
it the export refuses and names it, and the named value is accepted (for the\n\
default design 5.4e-5 s for python and matlab, 6.8e-7 s for c).\n\
\n\
The python and matlab scripts compute the margins themselves (every crossing\n\
bracketed on a dense frequency grid of the continuous or sampled loop and\n\
refined by root finding) and the step metrics on an explicit fine time grid,\n\
because python-control's stability_margins and Octave's margin are wrong on\n\
these undamped loops; their printed numbers agree with flexloop's\n\
(tests/export_python.rs, tests/export_octave.rs). Exports recompute whether\n\
the controller is certified rather than repeating the file's flag.\n\
\n\
The complete law (c, rust, cmsis; needs --ts). Every channel's sections, the\n\
integral action split off and realized once, the output limited to the arm's\n\
torque limit with --anti-windup (back-calculation, T_t = R(0)/K, default;\n\
conditional; off), a bumpless start (NAME_law_start(&st, u0)), and NAME_update\n\
(r, measurements). --format rust writes the same as a no_std module (in\n\
every arithmetic); --format cmsis calls CMSIS-DSP's\n\
arm_biquad_cascade_df1_f32/_q31/_q15.\n\
--numeric f64|f32|q31|q15 sets the arithmetic (fixed point: angles as words of\n\
2 rad, the output q31 of a power-of-two scale, the integral and sum in 64-bit\n\
q48). Checked after rounding: the law as that arithmetic holds it is\n\
re-evaluated as the sampled loop over the design's box (12 x 12 grid, the\n\
scenarios, finer grids about the worst GM and PM); in fixed point also each\n\
part's headroom and the signals' quantization on the nonlinear arm (the\n\
largest step and move, the box's corners). A law that loses the specification\n\
is written and exits 3, naming the smallest word length that keeps it.\n\
\n\
Planned move. --move MOVE.json (written by flexloop move --out) adds the move:\n\
its constants, the reference and feedforward at a time t from its start (C\n\
NAME_move_ref(t, &qa_ref, &qm_ref, &u_ff), python move_ref(t), MATLAB the\n\
anonymous functions move_qa, move_qm, move_uff) and in the complete law\n\
NAME_move_start and NAME_move_update(&st, t, qa[, qm]) = u_ff + every feedback\n\
channel on its tracking error, limited (link with -lm; fixed point: the\n\
reference as tables per sample, NAME_move_update(&st, k, ...)).\n\
python and matlab print the reference at the move file's check instants. A\n\
move planned for another arm or other channels is refused.";

const COMPARE_LONG_HELP: &str = "\
Compare, per model of a design result, the plant alone (unity feedback) with\n\
the compensated loop: rise and settling time (s), overshoot (%), GM (dB) and\n\
PM (°) with their frequencies (rad/s), delay margin (s) and disk margin, Ms,\n\
the damping ratio of the closed-loop poles nearest the flexible modes,\n\
stability. Every crossover is listed with its frequency, its signed PM or GM\n\
and the distance checked. Everything is recomputed from the controller and the\n\
plants. --json prints the comparison as JSON.";

const REPORT_LONG_HELP: &str = "\
Write a self-contained report of a design result into DIR: an HTML page\n\
(inline SVG), a Markdown summary, and every plot as PNG and SVG.\n\
\n\
Plots: Bode before/after (all models' phase on one branch, GM/PM marked and\n\
given in the legend); closed-loop steps with a tail panel over five time\n\
constants of the slowest closed-loop pole; Nyquist (an overview with the\n\
radius compressed beyond 1, arcs at infinity for undamped poles, the clockwise\n\
encirclements of −1 as N = Z − P from the exact closed- and open-loop pole\n\
counts, cross-checked by the winding of the indented contour; a view near −1)\n\
with the forbidden GM/PM regions; the pole-zero map with a zoom on each group\n\
of lightly damped poles with its nearest zeros and closed-loop poles (at most\n\
9, the least-damped closed loops first; the caption names any left out); heat\n\
maps over a two-parameter box, each with a colour bar; for the flexible-joint\n\
arm, the nonlinear arm (sin qa, torque limit) beside the linear prediction; a\n\
table of every model's parameters.\n\
\n\
At most 8 models are drawn (the worst on each headline quantity, then evenly\n\
spread), each compensated curve with its own dash pattern and the least robust\n\
(smallest disk margin α) drawn last, on top; all are tabulated. A report of a\n\
10,000-model result peaked at about 140 MB.\n\
\n\
--torque-limit NM sets the motor torque limit of the nonlinear runs, N·m: used\n\
when the plant has none, and replacing the plant's own limit when it has one\n\
(a what-if on the motor, which the report says on its output). --step-rad RAD\n\
sets their reference step, rad (default: the requirements' torque_step_rad).\n\
--force replaces DIR only when it holds the .flexloop-report marker every\n\
report writes (an earlier report), never any other directory.";

const SWEEP_LONG_HELP: &str = "\
Evaluate a fixed design over a grid of the arm's joint stiffness (--k-range\n\
FROM:TO, N·m/rad; --points N values, default 1000) and payload mass\n\
(--mass-range FROM:TO, kg; --mass-points N, default 20), with the same exact\n\
checks as certification: the worst case of each metric and where it occurs,\n\
and where the specification holds.\n\
\n\
The default ranges are the result's uncertainty box (its stiffness and mass\n\
intervals or listed ranges; else k from 5 to 100 N·m/rad at the result's\n\
mass); a note says when a given range goes beyond the box. --json prints the\n\
sweep as JSON; --out FILE also writes it (an existing file needs --force;\n\
checked before the sweep runs).";

const CERTIFY_LONG_HELP: &str = "\
Prove, for a design's controller and the whole continuous box of stiffness k,\n\
payload mass M and operating angle q0 up to ±qmax, that the closed loop is\n\
stable and GM ≥ g dB, PM ≥ p° at every point — or show where not. Not a grid:\n\
the boundary-crossing and mapping theorems with exact pair tests cover every\n\
point of the box and every frequency ω ≥ 0.\n\
\n\
The box: --k FROM:TO (N·m/rad), --mass FROM:TO (kg), --angle MAX_RAD (rad);\n\
default the result's uncertainty_box, else k ∈ [10, 55] N·m/rad at the plant's\n\
mass. The bounds: --gm (dB), --pm (°); default the requirements of the result\n\
or of the --plant file, else 20 dB and 40°.\n\
\n\
Prints a verdict per requirement (proved / violated / undecided); the worst\n\
value bracketed between a proved lower bound and the value at a point, with\n\
that point (k, M, angle); where it fails: for stability the sub-boxes proved\n\
unstable and the boundary bisected to 1/128 of each range, with the exact\n\
crossings along five stiffness slices; for a violated margin the sub-boxes not\n\
proved to meet it, down to 1/32 of each range (each holds a failing point or\n\
is undecided; none is claimed to fail everywhere, so its\n\
proved_failing_fraction is 0), the margin being \"unstable\" where the loop is.\n\
Ms and the disk margin are given on a 289-point grid (marked as not proved).\n\
Each proof that decides a verdict spends at most 20,000 exact pair tests\n\
(about 40 ms for the default design, up to ~30 s for loops with lightly\n\
damped notch zeros); what is left then is undecided, and the output says the\n\
work budget ran out.\n\
\n\
--num \"…\" --den \"…\" (descending powers of s) certify a controller given\n\
directly, on the arm of --plant FILE.toml (default Table 1), or on a plant\n\
with interval coefficients: --plant-num \"…\" --plant-den \"…\", each coefficient\n\
a number or LO:HI (e.g. --plant-den \"1.2e-4 0 1.0:1.1 0 20:30\"; up to 6\n\
intervals, the family being affine in each). --json prints the certificate.\n\
\n\
Exit codes: 0 certified; 3 not; 2 bad input.";

#[cfg(test)]
mod tests {
    use super::Cli;
    use clap::CommandFactory;

    /// Every command has a long help (`--help`) that says more than its
    /// one-line `about` (`-h`), and the one-line `about` stays one line.
    #[test]
    fn every_command_has_a_long_help_beyond_its_about() {
        let cli = Cli::command();
        for c in cli.get_subcommands().filter(|c| c.get_name() != "help") {
            let about = c.get_about().map(|s| s.to_string()).unwrap_or_default();
            let long = c.get_long_about().map(|s| s.to_string()).unwrap_or_default();
            assert!(!about.is_empty() && !about.contains('\n'), "{}: about {about:?}", c.get_name());
            assert!(long.len() > about.len() + 80, "{}: long help missing or short: {long:?}", c.get_name());
            for line in long.lines() {
                assert!(
                    line.chars().count() <= 80,
                    "{}: long help line over 80 columns: {line:?}",
                    c.get_name()
                );
            }
        }
    }

    /// `design --help` names every elementary structure of the catalog, so
    /// the list a user reads there is the one `--structure` accepts.
    #[test]
    fn design_long_help_lists_every_catalog_structure() {
        let cli = Cli::command();
        let design = cli.find_subcommand("design").expect("design subcommand");
        let long = design.get_long_about().expect("design long help").to_string();
        for (name, _) in design::structure::available_structures() {
            // A family by its pattern, e.g. tf<m>/<n>.
            let in_word = |c: char| c.is_alphanumeric() || "_-<>/".contains(c);
            assert!(
                long.split(|c: char| !in_word(c)).any(|w| w == name),
                "design --help does not name the structure {name}"
            );
        }
    }
}
