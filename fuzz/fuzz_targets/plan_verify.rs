//! The plan reader and the verifier on arbitrary plan files against a small scenario, with the
//! invariant: a plan called secure has every interval clear of the zone by an independent
//! sampled focal-sum test (points of the zone, focal sums above the reach).
// `tests/fuzz_corpus.rs` includes this file to replay the committed corpus on stable.
#![cfg_attr(not(test), no_main)]
use coplan::geometry::Vec3;

const SCENARIO: &str = "name = \"fz\"\n[time]\nhorizon = 4.0\nsteps = 4\n[motion]\nvmax = 1.0\n[sensing]\nobservation_radius = 1.0\n[world]\nboundary = [[0,0],[4,0],[4,4],[0,4]]\n[[world.obstacles]]\nname = \"rock\"\npolygon = [[2.5,2.5],[3,2.5],[3,3]]\n[[world.forbidden]]\nname = \"z\"\npolygon = [[1.5,3.2],[2.5,3.2],[2.5,3.8],[1.5,3.8]]\n[[agents]]\nname = \"a\"\nstart = [0.5, 0.5]\ngoal = [3.5, 0.5]\n[[agents]]\nname = \"b\"\nstart = [0.5, 1.5]\ngoal = [3.5, 1.5]\n[[schedule]]\nagents = [\"a\", \"b\"]\nwindow = [1.0, 3.0]\n[[sensors]]\nposition = [2.0, 0.5]\nradius = 0.5\nwindow = [2.0, 2.0]\nagents = [\"a\"]\n";

#[cfg(not(test))]
libfuzzer_sys::fuzz_target!(|data: &[u8]| check(data));

/// One input: returns, or panics on a broken invariant.
pub fn check(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let s = coplan::scenario::Scenario::from_str(SCENARIO, "fz.toml", false).expect("valid");
    let Ok(plan) = coplan::plan::PlanFile::parse(text, "fuzz.json", &s) else {
        return;
    };
    let r = coplan::verify::audit(&s, &plan, 1e-6);
    if r.secure() {
        let zone = &s.forbidden[0].zone;
        for iv in &r.intervals {
            let reach = 2.0 * iv.semi_major;
            for i in 0..=10 {
                for j in 0..=6 {
                    let sample = Vec3::new(1.5 + i as f64 / 10.0, 3.2 + 0.6 * j as f64 / 6.0, 0.0);
                    // onto the closed zone (the grid's last row may round just outside)
                    let p = zone.nearest_point(&sample);
                    let sum = (p - iv.foci[0]).norm() + (p - iv.foci[1]).norm();
                    assert!(sum > reach - 1e-9, "secure, yet {p:?} is within reach");
                }
            }
        }
    }
}
