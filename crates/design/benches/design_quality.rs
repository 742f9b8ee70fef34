//! Design benchmark: wall time and quality of the complete certified design
//! for each structure, on the paper's arm at k = 31 alone and over the six
//! stiffness values. A bench binary rather than criterion: one design takes
//! seconds, and what matters is the table (time, evaluations, certified,
//! worst-case settling), printed for the closing notes and benches/README.md.
//!
//! cargo bench -p design --bench design_quality [-- STRUCTURE ...]

use design::config::DesignFile;
use design::model_set::ModelSetSpec;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    let structures: Vec<String> = if args.is_empty() {
        ["pid2z", "pid2", "pid2z+notch", "pid2z+lead"].iter().map(|s| s.to_string()).collect()
    } else {
        args
    };
    println!(
        "{:<14} {:<7} {:>9} {:>8} {:>10} {:>16} {:>12}",
        "structure", "models", "certified", "evals", "wall s", "worst settle s", "min ζ (CL)"
    );
    for st in &structures {
        for (label, models) in [("k=31", ModelSetSpec::default()), ("six k", ModelSetSpec::paper())] {
            let mut f = DesignFile::paper_six_k();
            f.models = models;
            f.design.structure = st.clone();
            let t = Instant::now();
            match design::run(&f) {
                Ok(r) => {
                    let zmin =
                        r.models.iter().map(|m| m.evaluation.min_damping_ratio).fold(f64::INFINITY, f64::min);
                    println!(
                        "{:<14} {:<7} {:>9} {:>8} {:>10.2} {:>16} {:>12.2e}",
                        st,
                        label,
                        r.certified,
                        r.optimizer.evaluations,
                        t.elapsed().as_secs_f64(),
                        r.worst_objective.map(|v| format!("{v:.4}")).unwrap_or("—".into()),
                        zmin
                    );
                }
                Err(e) => println!("{st:<14} {label:<7} error: {e}"),
            }
        }
    }
}
