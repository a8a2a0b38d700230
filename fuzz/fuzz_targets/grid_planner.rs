//! The grid schedule planner on tiny generated grids: it returns (found, infeasible or a clear
//! error), and a found schedule passes the independent brute-force checker.
// `tests/fuzz_corpus.rs` includes this file to replay the committed corpus on stable.
#![cfg_attr(not(test), no_main)]

#[cfg(not(test))]
libfuzzer_sys::fuzz_target!(|data: &[u8]| check(data));

/// One input: returns, or panics on a broken invariant.
pub fn check(data: &[u8]) {
    if data.len() < 8 {
        return;
    }
    let n = 3 + (data[0] % 3) as usize; // 3x3 to 5x5 cells of 1 m
    let steps = 4 + (data[1] % 8) as usize;
    let cell = |b: u8| ((b as usize) % n) as f64 + 0.5;
    let text = format!(
        "name = \"g\"\n[time]\nhorizon = {steps}.0\nsteps = {steps}\n[motion]\nvmax = 1.0\n[sensing]\nobservation_radius = 1.0\n[world]\nboundary = [[0,0],[{n},0],[{n},{n}],[0,{n}]]\n[[world.forbidden]]\nname = \"z\"\npoint = [{}, {}]\n[[agents]]\nname = \"a\"\nstart = [{}, {}]\ngoal = [{}, {}]\n[[agents]]\nname = \"b\"\nstart = [{}, {}]\ngoal = [{}, {}]\n[grid]\ncell = 1.0\n",
        cell(data[2]), cell(data[3]), cell(data[4]), 0.5, cell(data[5]), n as f64 - 0.5,
        cell(data[6]), 0.5, cell(data[7]), n as f64 - 0.5,
    );
    let Ok(s) = coplan::scenario::Scenario::from_str(&text, "g.toml", false) else {
        return;
    };
    if let Ok(coplan::schedule::ScheduleOutcome::Found(plan)) =
        coplan::schedule::plan_schedule(&s, &Default::default())
    {
        let bad = coplan::schedule::check::check(
            &s,
            &plan.grid,
            &plan.paths,
            &plan.co_observations,
            &plan.sensor_observations,
            &plan.extra_sensors,
        );
        assert!(
            bad.is_empty(),
            "the brute-force checker rejects a found schedule: {bad:?}"
        );
    }
}
