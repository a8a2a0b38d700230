//! A custom objective: the paper's path length plus a penalty on flying high (`w Σ z²` in
//! 3-D, here `w Σ y²` on the paper's map: keep to the bottom of the field), optimized by the
//! ADMM solver with every constraint of the scenario, then verified.
//! `cargo run --release --example custom_objective`

use coplan::admm::Settings;
use coplan::geometry::Vec3;
use coplan::objective::{Objective, Sum};
use coplan::scenario::Scenario;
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
    let settings = Settings {
        refine: false, // the refinement knows the built-in objectives only
        ..Settings::for_scenario(&scenario)
    };
    let objective = Sum::new(vec![
        coplan::pipeline::objective_for(&scenario),
        Box::new(KeepLow { weight: 0.01 }),
    ]);
    // straight lines from start to goal as the initial guess
    let n = scenario.steps + 1;
    let initial: Vec<Vec3> = scenario
        .agents
        .iter()
        .flat_map(|a| (0..n).map(move |j| a.start.lerp(&a.goal, j as f64 / (n - 1) as f64)))
        .collect();
    let solution = coplan::admm::solve(&scenario, &settings, &objective, &initial, |_| {})?;
    let (_, report) = coplan::pipeline::plan_file(&scenario, &solution, &settings, 1e-4);
    println!(
        "status {:?}, objective {:.3}, max violation {:.1e} m, secure: {}",
        solution.status,
        solution.objective,
        solution.max_violation,
        report.secure()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn runs() {
        super::main().unwrap();
    }
}
