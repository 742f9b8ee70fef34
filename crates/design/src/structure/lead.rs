//! `lead`: one lead stage with a gain, `C(s) = K·(s/z + 1)/(s/p + 1)`, p > z,
//! centred at ωc = √(z·p) with ratio r = p/z.

use super::chain::{ChainSpec, LeadLagChain, LeadLagStage};
use super::CatalogEntry;

/// The lead's single stage.
static SPEC: ChainSpec = ChainSpec {
    name: "lead",
    stages: &[LeadLagStage {
        freq: "wc_rad_s",
        freq_symbol: "ωc",
        ratio: "ratio",
        ratio_symbol: "r",
        lag: false,
        freq_guess: 1.0,
        ratio_guess: 10.0,
    }],
    formula: "(s/z + 1)/(s/p + 1), z = ωc/√r, p = ωc·√r (phase lead asin((r−1)/(r+1)) at ωc)",
};

/// The catalog entry of `lead`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "lead",
    description: "lead: K(s/z + 1)/(s/p + 1), p > z, centred at ωc = √(zp) with ratio r = p/z",
    build: |s| Box::new(LeadLagChain::new(&SPEC, *s)),
};

#[cfg(test)]
mod tests {
    use crate::structure::test_util::assert_tf;

    #[test]
    fn lead_by_hand() {
        // lead K = 3, ωc = 2, r = 4 → z = 1, p = 4: 3(s + 1)/(s/4 + 1) = 12(s + 1)/(s + 4)
        assert_tf("lead", &[3.0, 2.0, 4.0], &[12.0, 12.0], &[1.0, 4.0]);
    }
}
