//! `leadlag`: one lead stage times one lag stage with one gain K,
//! `C(s) = K·(s/z1 + 1)/(s/p1 + 1)·(s/z2 + 1)/(s/p2 + 1)`.

use super::chain::{ChainSpec, LeadLagChain, LeadLagStage};
use super::CatalogEntry;

/// A lead stage, then a lag stage.
static SPEC: ChainSpec = ChainSpec {
    name: "leadlag",
    stages: &[
        LeadLagStage {
            freq: "wlead_rad_s",
            freq_symbol: "ωlead",
            ratio: "rlead",
            ratio_symbol: "rlead",
            lag: false,
            freq_guess: 1.0,
            ratio_guess: 10.0,
        },
        LeadLagStage {
            freq: "wlag_rad_s",
            freq_symbol: "ωlag",
            ratio: "rlag",
            ratio_symbol: "rlag",
            lag: true,
            freq_guess: 0.1,
            ratio_guess: 10.0,
        },
    ],
    formula: "(s/z1 + 1)/(s/p1 + 1)·(s/z2 + 1)/(s/p2 + 1), z1 = ωlead/√rlead, \
              p1 = ωlead·√rlead, z2 = ωlag·√rlag, p2 = ωlag/√rlag",
};

/// The catalog entry of `leadlag`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "leadlag",
    description: "one lead stage times one lag stage, one gain K",
    build: |s| Box::new(LeadLagChain::new(&SPEC, *s)),
};

#[cfg(test)]
mod tests {
    use crate::structure::test_util::assert_tf;

    #[test]
    fn leadlag_by_hand() {
        // lead (z 1, p 4) · lag ωc = 0.5, r = 4 (z 1, p 0.25), K = 3:
        // 3·4(s + 1)/(s + 4)·(s + 1)/(4(s + 0.25)) = 3(s² + 2s + 1)/(s² + 4.25 s + 1)
        assert_tf("leadlag", &[3.0, 2.0, 4.0, 0.5, 4.0], &[3.0, 6.0, 3.0], &[1.0, 4.25, 1.0]);
    }
}
