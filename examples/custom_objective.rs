//! A custom objective: the paper's path length plus a penalty on flying high (`w Σ z²` in
//! 3-D, here `w Σ y²` on the paper's map: keep to the bottom of the field), optimized by the
//! whole optimizer (`pipeline::optimize_with`) with every constraint of the scenario, then
//! verified.
//! `cargo run --release --example custom_objective`

use coplan::geometry::Vec3;
use coplan::objective::{Objective, Sum};
use coplan::scenario::Scenario;
use coplan::solve::Settings;
use std::path::Path;

/// `weight Σ_j y_j²` over every point.
struct KeepLow {
    weight: f64,
}

impl Objective for KeepLow {
    fn value_gradient(&self, points: &[Vec3], gradient: &mut [Vec3]) -> f64 {
        let mut value = 0.0;
        for (p, g) in points.iter().zip(gradient.iter_mut()) {
            value += self.weight * p.y * p.y;
            *g = Vec3::new(0.0, 2.0 * self.weight * p.y, 0.0);
        }
        value
    }
    fn hessian_model(&self) -> Vec<(f64, usize)> {
        // its Hessian is 2 w on the y diagonal; the model is per coordinate, so give the
        // solver w (a conservative average over the coordinates)
        vec![(self.weight, 0)]
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    let scenario = Scenario::from_file(&path)?;
    let settings = Settings::for_scenario(&scenario);
    let objective = Sum::new(vec![
        coplan::objective::for_scenario(&scenario),
        Box::new(KeepLow { weight: 0.01 }),
    ]);
    // the whole optimizer with this objective: the timed and routed starts, ADMM, the
    // refinement (a few trust-region rounds: KeepLow's model is not its exact Hessian) and the
    // window repair; KeepLow states no per-agent split, so the agents are solved together
    let outcome = coplan::pipeline::optimize_with(&scenario, &settings, &objective, None, |_| {})?;
    let (_, report) = coplan::pipeline::plan_file(&scenario, &outcome, &settings, 1e-4);
    println!(
        "status {}, objective {:.3}, max violation {:.1e} m, {} refinement rounds, secure: {}",
        outcome.status.as_str(),
        outcome.objective,
        outcome.max_violation,
        outcome.refine_rounds,
        report.secure()
    );
    assert!(report.constraints_ok() && report.secure());
    Ok(())
}
