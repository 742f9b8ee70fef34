//! `lag`: one lag stage with a gain, `C(s) = K·(s/z + 1)/(s/p + 1)`, p < z,
//! centred at ωc = √(z·p) with ratio r = z/p.

use super::chain::{ChainSpec, LeadLagChain, LeadLagStage};
use super::CatalogEntry;

/// The lag's single stage.
static SPEC: ChainSpec = ChainSpec {
    name: "lag",
    stages: &[LeadLagStage {
        freq: "wc_rad_s",
        freq_symbol: "ωc",
        ratio: "ratio",
        ratio_symbol: "r",
        lag: true,
        freq_guess: 0.1,
        ratio_guess: 10.0,
    }],
    formula: "(s/z + 1)/(s/p + 1), z = ωc·√r, p = ωc/√r",
};

/// The catalog entry of `lag`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "lag",
    description: "lag: K(s/z + 1)/(s/p + 1), p < z, centred at ωc = √(zp) with ratio r = z/p",
    build: |s| Box::new(LeadLagChain::new(&SPEC, *s)),
};

#[cfg(test)]
mod tests {
    use crate::structure::test_util::assert_tf;

    #[test]
    fn lag_by_hand() {
        // lag K = 3, ωc = 2, r = 4 → z = 4, p = 1: 3(s/4 + 1)/(s + 1) = 0.75(s + 4)/(s + 1)
        assert_tf("lag", &[3.0, 2.0, 4.0], &[0.75, 3.0], &[1.0, 1.0]);
    }
}
