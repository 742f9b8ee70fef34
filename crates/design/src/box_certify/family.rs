//! The family: a loop whose characteristic polynomial is multilinear in a
//! box of parameters ([`MultilinearFamily`]), built from a multilinear
//! plant family and a controller ([`MultilinearFamily::of`]): the
//! flexible-joint arm's box ([`arm_family`]) and the interval plant
//! ([`interval_plant_family`]).

use super::MAX_INTERVAL_PARAMETERS;
use crate::controller::Controller;
use crate::family::{ArmBox, ParameterEntry, PlantFamily};
use plant::exact::ExactPoly;
use plant::Stability;
use plant::{PlantError, Poly, TransferFunction};

/// A loop whose characteristic polynomial `D(s; p) + N(s; p)` is multilinear
/// (affine in each parameter separately) over a box of parameters p.
pub struct MultilinearFamily<'a> {
    /// Names of the parameters, with their units (e.g. "k_nm_per_rad").
    pub names: Vec<String>,
    /// Parameter ranges `(lo, hi)`, `lo ≤ hi`, in the units of the names.
    pub ranges: Vec<(f64, f64)>,
    /// `(D, N)` = (denominator, numerator) of the loop `L = C·G` at a
    /// parameter point, no cancellation, in floating point (for the values
    /// computed at points: margins, the grid). Must be multilinear in the point.
    pub loop_at: LoopAt<'a>,
    /// The same `(D, N)` computed exactly from the inputs' binary values
    /// ([`plant::exact::ExactPoly`]): every decision of the proof is taken
    /// on these.
    pub exact_at: ExactLoopAt<'a>,
}

/// The loop of a [`MultilinearFamily`] at a parameter point: `(D, N)`.
pub type LoopAt<'a> = Box<dyn Fn(&[f64]) -> Result<(Poly, Poly), PlantError> + 'a>;

/// The exact loop of a [`MultilinearFamily`] at a parameter point: `(D, N)`.
pub type ExactLoopAt<'a> = Box<dyn Fn(&[f64]) -> Result<(ExactPoly, ExactPoly), PlantError> + 'a>;

impl MultilinearFamily<'_> {
    pub(super) fn loop_tf(&self, p: &[f64]) -> Result<TransferFunction, PlantError> {
        let (d, n) = (self.loop_at)(p)?;
        TransferFunction::from_polys(n, d)
    }

    /// The closed-loop class at a point, decided exactly on `D + N`.
    pub(super) fn exact_class(&self, p: &[f64]) -> Result<Stability, PlantError> {
        let (d, n) = (self.exact_at)(p)?;
        Ok(plant::exact::stability(&d.add(&n))?.stability)
    }
}

impl MultilinearFamily<'static> {
    /// The loop of the controller `k` around the plant family `plant`,
    /// whose parameters enter multilinearly (or not at all): the
    /// characteristic polynomial `D + N` of `L` ([`Controller::loop_polys`])
    /// is then multilinear in them. A family of general parameter entry
    /// cannot be proved over its box and is refused.
    pub fn of(plant: PlantFamily, k: Controller) -> Result<MultilinearFamily<'static>, PlantError> {
        if plant.entry == ParameterEntry::General {
            let why = plant.general_reason.as_deref().map(|r| format!(" ({r})")).unwrap_or_default();
            return Err(PlantError::Invalid {
                field: "plant".into(),
                message: format!("its parameters do not enter multilinearly{why}: it can be checked on grids and scenarios, not proved over the box"),
            });
        }
        Ok(Self::of_multilinear(plant, k))
    }

    fn of_multilinear(plant: PlantFamily, k: Controller) -> MultilinearFamily<'static> {
        let (fp, fk) = (plant.clone(), k.clone());
        MultilinearFamily {
            names: plant.parameters.iter().map(|p| p.name.clone()).collect(),
            ranges: plant.ranges(),
            loop_at: Box::new(move |p: &[f64]| fk.loop_polys(&fp.member(p)?)),
            exact_at: Box::new(move |p: &[f64]| k.exact_loop_polys(&plant.exact_member(p)?)),
        }
    }
}

/// The (k, m) family of the arm ([`PlantFamily::arm`]: the gravity
/// stiffness range widened outward so that it contains the exact one)
/// under the controller `c`.
pub fn arm_family(c: &TransferFunction, bx: &ArmBox) -> MultilinearFamily<'static> {
    arm_family_of(Controller::single(c.clone()), bx)
}

/// The (k, m) family of the arm measuring the base arm's sensors
/// ([`PlantFamily::arm`]) under the controller `k`, one channel per
/// measured angle.
pub fn arm_family_of(k: Controller, bx: &ArmBox) -> MultilinearFamily<'static> {
    MultilinearFamily::of_multilinear(PlantFamily::arm(bx), k)
}

/// A plant with interval coefficients, `num[i] ∈ [lo, hi]`, `den[i] ∈ [lo, hi]`
/// (descending powers, [`PlantFamily::interval`]), under the controller `c`:
/// each coefficient whose range has `lo < hi` is one parameter (named
/// `num[i]`/`den[i]`); D and N are affine in each. The cost grows as
/// 2^(number of parameters) per sub-box; more than
/// [`MAX_INTERVAL_PARAMETERS`] are refused.
pub fn interval_plant_family(
    c: &TransferFunction,
    num: &[(f64, f64)],
    den: &[(f64, f64)],
) -> Result<MultilinearFamily<'static>, PlantError> {
    let plant = PlantFamily::interval(num, den)?;
    if plant.parameters.len() > MAX_INTERVAL_PARAMETERS {
        return Err(PlantError::Invalid {
            field: "plant".into(),
            message: format!(
                "{} interval coefficients: at most {MAX_INTERVAL_PARAMETERS} can be certified over the box (only a grid check is possible)",
                plant.parameters.len()
            ),
        });
    }
    MultilinearFamily::of(plant, Controller::single(c.clone()))
}
