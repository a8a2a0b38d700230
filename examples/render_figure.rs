//! Plan the paper scenario and draw it: SVG, PNG (embedded font) and the animated HTML page,
//! written next to each other in `coplan-example` in the system's temporary directory (each run
//! replaces the last one's).
//! `cargo run --release --example render_figure`

use coplan::scenario::Scenario;
use coplan::solve::Settings;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml");
    let scenario = Scenario::from_file(&path)?;
    let settings = Settings::for_scenario(&scenario);
    let solution = coplan::pipeline::optimize(&scenario, &settings, None, |_| {})?;
    let (plan, _) = coplan::pipeline::plan_file(&scenario, &solution, &settings, 1e-4);
    let dir = std::env::temp_dir().join("coplan-example");
    std::fs::create_dir_all(&dir)?;
    for ext in ["svg", "png", "html"] {
        let bytes = coplan::render::figure(&scenario, &plan, &[], ext)?;
        let out = dir.join(format!("paper.{ext}"));
        coplan::plan::write_atomic(&out, &bytes)?;
        println!("wrote {} ({} bytes)", out.display(), bytes.len());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn runs() {
        super::main().unwrap();
    }
}
