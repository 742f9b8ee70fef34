//! `leadlag2`: two lead stages times one lag stage with one gain K,
//! `C(s) = K·(s/z1 + 1)/(s/p1 + 1)·(s/z2 + 1)/(s/p2 + 1)·(s/z3 + 1)/(s/p3 + 1)`.

use super::chain::{ChainSpec, LeadLagChain, LeadLagStage};
use super::CatalogEntry;

/// Two lead stages, then a lag stage.
static SPEC: ChainSpec = ChainSpec {
    name: "leadlag2",
    stages: &[
        LeadLagStage {
            freq: "wlead1_rad_s",
            freq_symbol: "ωlead1",
            ratio: "rlead1",
            ratio_symbol: "rlead1",
            lag: false,
            freq_guess: 0.5,
            ratio_guess: 4.0,
        },
        LeadLagStage {
            freq: "wlead2_rad_s",
            freq_symbol: "ωlead2",
            ratio: "rlead2",
            ratio_symbol: "rlead2",
            lag: false,
            freq_guess: 2.0,
            ratio_guess: 4.0,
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
    formula: "(s/z1 + 1)/(s/p1 + 1)·(s/z2 + 1)/(s/p2 + 1)·(s/z3 + 1)/(s/p3 + 1), \
              z1 = ωlead1/√rlead1, p1 = ωlead1·√rlead1, z2 = ωlead2/√rlead2, \
              p2 = ωlead2·√rlead2, z3 = ωlag·√rlag, p3 = ωlag/√rlag",
};

/// The catalog entry of `leadlag2`.
pub(super) const ENTRY: CatalogEntry = CatalogEntry {
    name: "leadlag2",
    description: "two lead stages times one lag stage, one gain K",
    build: |s| Box::new(LeadLagChain::new(&SPEC, *s)),
};

#[cfg(test)]
mod tests {
    use crate::structure::test_util::assert_tf;

    #[test]
    fn leadlag2_by_hand() {
        // leads (z 1, p 4) and ωc = 6, r = 9 (z 2, p 18), lag (z 1, p 0.25), K = 1:
        // 4·9/4 (s + 1)²(s + 2)/((s + 4)(s + 18)(s + 0.25))
        assert_tf(
            "leadlag2",
            &[1.0, 2.0, 4.0, 6.0, 9.0, 0.5, 4.0],
            &[9.0, 36.0, 45.0, 18.0],
            &[1.0, 22.25, 77.5, 18.0],
        );
    }
}
