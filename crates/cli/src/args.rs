//! Command-line arguments (clap), in one place.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "flexloop",
    version,
    about = "Design and certify robust compensators for the flexible-joint arm and other SISO plants"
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
    Analyze(AnalyzeArgs),
    /// Reproduce the paper's Table 2 with what each number really is.
    Reproduce(ReproduceArgs),
    /// Design a robust compensator (default: the paper's arm over k ∈ [10, 55] N·m/rad × M ∈ [0.3, 1.2] kg with the robustness requirements).
    Design(DesignArgs),
    /// Export a design result: json, matlab (MATLAB/Octave script), python (python-control), c (discrete controller), text.
    Export(ExportArgs),
    /// Compare the plant alone (unity feedback) with the compensated loop of a design result.
    Compare(CompareArgs),
    /// Write a self-contained report of a design result (HTML, Markdown, PNG and SVG plots).
    Report(ReportArgs),
    /// Sweep a designed compensator over the arm's stiffness (and payload mass): worst cases and where the spec holds.
    Sweep(SweepArgs),
    /// Evaluate a given controller (coefficients) over a design file's models and box, checked like a design; writes a RESULT.json.
    Evaluate(EvaluateArgs),
    /// Prove stability, GM and PM over the continuous (k, mass, angle) box of the arm, or show where they fail.
    Certify(CertifyArgs),
}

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
    /// Compensator structure, e.g. pid2z (default), pid2, pid2+notch (overrides the file); leadlag and
    /// leadlag+notch have no integral action: they need requirements.zero_steady_state_error = false.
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
    /// "pid2z+notch", see `flexloop design --list-structures`). Default: the design file's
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
    #[arg(long, value_parser = ["json", "matlab", "python", "c", "text"])]
    pub format: String,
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
    /// Largest operating angle |q0|, rad, 0 ≤ q0 < π/2 (default: the result's box, else 0).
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
