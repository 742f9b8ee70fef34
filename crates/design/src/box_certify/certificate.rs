//! The certificate: the serialized results of a proof over the box (the
//! verdict of each requirement, its worst case, failing region and cost).

use crate::family::{ArmBox, BoxPoint};
use plant::Stability;
use serde::Serialize;

/// Outcome of one requirement over the box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Holds at every point of the box (proof).
    Proved,
    /// Fails at some point of the box (a point where it fails is given).
    Violated,
    /// Neither proved nor refuted within the tolerances.
    Undecided,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Proved => "proved",
            Verdict::Violated => "violated",
            Verdict::Undecided => "undecided",
        })
    }
}

/// A sub-box of the parameter box (each axis `[lo, hi]`, the family's units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SubBox {
    /// Lower corner.
    pub lo: Vec<f64>,
    /// Upper corner.
    pub hi: Vec<f64>,
}

/// Where a requirement fails: proved-failing sub-boxes and the sub-boxes
/// along the boundary (bisected down to the boundary resolution).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailingRegion {
    /// Names of the axes (the family's parameter names).
    pub axes: Vec<String>,
    /// Bounding box of everything below (failing and boundary sub-boxes).
    pub bounding_box: SubBox,
    /// Fraction of the box's volume proved to fail.
    pub proved_failing_fraction: f64,
    /// Fraction of the box's volume in boundary sub-boxes (neither proved).
    pub boundary_fraction: f64,
    /// Relative width (per axis) to which the boundary was bisected.
    pub boundary_rel_width: f64,
    /// Proved-failing sub-boxes (at most [`MAX_LISTED_BOXES`](super::MAX_LISTED_BOXES), largest first).
    pub failing_boxes: Vec<SubBox>,
    /// Boundary sub-boxes (at most [`MAX_LISTED_BOXES`](super::MAX_LISTED_BOXES)): neither proved to
    /// hold nor to fail (for a margin, every sub-box not proved to hold; those
    /// whose vertices all violate are not refined further).
    pub boundary_boxes: Vec<SubBox>,
    /// Number of failing sub-boxes in all (before the cap above).
    pub failing_box_count: usize,
    /// The exact boundary along a few slices: the last axis varies, the first
    /// is fixed at evenly spaced values (for the arm: gravity stiffness m at
    /// fixed k).
    pub slices: Vec<BoundarySlice>,
    /// Number of boundary sub-boxes in all.
    pub boundary_box_count: usize,
}

/// The points of one slice of the box (a segment along one axis) where a
/// closed-loop root is on the jω axis: the stability boundary, exactly (the
/// family is affine along the segment, so the crossings are the real roots of
/// one polynomial; see [`slice_crossings`](super::slice_crossings)).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundarySlice {
    /// The slice's fixed parameter values (family units; the varying axis
    /// holds its lower bound).
    pub point: Vec<f64>,
    /// Index of the varying axis.
    pub axis: usize,
    /// Crossings, ascending in the varying parameter.
    pub crossings: Vec<Crossing>,
    /// Stability class at the lower end of the slice and after each crossing.
    pub classes: Vec<Stability>,
}

/// A value of the varying parameter where a closed-loop root is at `jω`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Crossing {
    /// The parameter value (family units).
    pub value: f64,
    /// The root's frequency ω ≥ 0, rad/s.
    pub freq_rad_s: f64,
}

/// Cost of one proof.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ProofCost {
    /// Sub-boxes whose hull was tested.
    pub boxes: usize,
    /// Vertex pairs screened in floating point (one polynomial `Im(p·conj q)` each).
    pub pair_tests: usize,
    /// Vertex pairs decided exactly (big-integer arithmetic) after the screen passed.
    pub exact_pair_tests: usize,
    /// Candidate frequencies (roots of those polynomials, and ω = 0) checked.
    pub candidate_frequencies: usize,
    /// Exact point evaluations (stability class or margins at a vertex).
    pub point_evaluations: usize,
    /// Whether a work budget ran out ([`super::Budget`]): sub-boxes were
    /// left undecided for want of work, not for want of margin.
    pub budget_exhausted: bool,
}

impl ProofCost {
    pub(super) fn add(&mut self, o: &ProofCost) {
        self.boxes += o.boxes;
        self.pair_tests += o.pair_tests;
        self.exact_pair_tests += o.exact_pair_tests;
        self.candidate_frequencies += o.candidate_frequencies;
        self.point_evaluations += o.point_evaluations;
        self.budget_exhausted |= o.budget_exhausted;
    }
}

/// The verdict on one requirement, with its worst case over the box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RequirementResult {
    /// "stability", "gain_margin" or "phase_margin".
    pub requirement: String,
    /// What was required (e.g. "GM >= 20 dB at every phase crossover").
    pub required: String,
    /// The verdict.
    pub verdict: Verdict,
    /// Unit of the worst values ("dB", "deg", or "" for stability).
    pub unit: String,
    /// Worst value observed at a point of the box (an upper bound of the true
    /// worst; `None` when the loop is unstable there or for stability).
    pub worst_observed: Option<f64>,
    /// Proved lower bound of the worst value over the whole box (`None` when
    /// not proved).
    pub worst_lower_bound: Option<f64>,
    /// Parameter point (family units) of the observed worst or of the witness
    /// of violation.
    pub worst_point: Option<Vec<f64>>,
    /// The same point as (k, M, angle) for the arm.
    pub worst_arm_point: Option<BoxPoint>,
    /// Where the requirement fails when it is violated. For stability:
    /// proved-unstable sub-boxes, boundary sub-boxes and exact slices; for a
    /// margin: the sub-boxes not proved to meet it (see `boundary_boxes`).
    pub failing_region: Option<FailingRegion>,
    /// The argument, e.g. "proof: zero exclusion over 412 sub-boxes …".
    pub method: String,
    /// Work done.
    pub cost: ProofCost,
    /// Wall-clock time of this requirement (proof, witnesses and the local
    /// search for the worst point), s.
    pub time_s: f64,
}

/// Ms and disk margin over a grid of the box (not a proof).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GridPeaks {
    /// Number of grid points evaluated.
    pub points: usize,
    /// Largest Ms = ‖S‖∞ over the grid (None if some point is unstable).
    pub worst_ms: Option<f64>,
    /// Point of the largest Ms (family units).
    pub worst_ms_point: Option<Vec<f64>>,
    /// Smallest balanced disk gain margin over the grid, dB.
    pub worst_disk_gain_margin_db: Option<f64>,
    /// Smallest balanced disk phase margin over the grid, degrees.
    pub worst_disk_phase_margin_deg: Option<f64>,
    /// "checked on an N-point grid (not a proof)".
    pub method: String,
    /// Wall-clock time of the grid's point evaluations (margins, Ms, disk margin), s.
    pub time_s: f64,
}

/// The certificate of a controller over a parameter box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoxCertificate {
    /// True when every requirement is `Proved`.
    pub certified: bool,
    /// "certified over the box (proof)", "not certified: …".
    pub summary: String,
    /// The parameter names (family units) and ranges.
    pub parameters: Vec<(String, f64, f64)>,
    /// For the arm: the box as given (k range N·m/rad, mass range kg, angle rad).
    pub arm_box: Option<ArmBox>,
    /// Stability, gain margin, phase margin.
    pub requirements: Vec<RequirementResult>,
    /// Ms and disk margin on a grid (not proved).
    pub grid_peaks: GridPeaks,
    /// Loop order (degree of the characteristic polynomial).
    pub loop_order: usize,
    /// Total work.
    pub cost: ProofCost,
    /// Wall-clock time, s.
    pub time_s: f64,
}
