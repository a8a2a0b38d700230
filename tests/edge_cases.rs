//! Numerical edge cases (issue 10): coincident foci, foci exactly 2a apart, a < c, a zone that
//! touches an ellipse exactly, zero-length segments, collinear polygon vertices, 1e6 m and 1e-6 m
//! scales, one agent, a window of one step, a one-step horizon. Each either plans and verifies or
//! is refused with a clear error; nothing panics or returns NaN.

use coplan::geometry::{focal::min_focal_sum, ConvexPolygon, ReachabilityEllipse, Vec3, Zone};
use coplan::plan::LoadedPlan;
use coplan::scenario::Scenario;
use coplan::verify::audit;

fn zones() -> Vec<Zone> {
    vec![
        Zone::Point(Vec3::new(1.0, 1.0, 0.0)),
        Zone::Halfspace {
            normal: Vec3::new(0.0, 1.0, 0.0),
            offset: 1.0,
        },
        Zone::Polygon(
            ConvexPolygon::new(&[[0.5, 0.5], [1.5, 0.5], [1.5, 1.5], [0.5, 1.5]]).unwrap(),
        ),
        Zone::Box {
            min: Vec3::new(0.5, 0.5, -0.5),
            max: Vec3::new(1.5, 1.5, 0.5),
        },
    ]
}

#[test]
fn coincident_foci_and_degenerate_ellipses_stay_finite() {
    let x = Vec3::new(0.2, 0.1, 0.0);
    for z in zones() {
        let f = min_focal_sum(&z, &x, &x);
        assert!(
            f.phi.is_finite() && f.gradient.iter().all(|g| g.is_finite()),
            "{z:?}"
        );
        // with coincident foci φ is twice the distance to the zone
        assert!(
            (f.phi - 2.0 * z.distance(&x)).abs() < 1e-9,
            "{z:?}: {}",
            f.phi
        );
    }
    // foci exactly 2a apart (a segment), and farther than 2a (a < c, mid-iteration)
    for a in [1.0, 0.5] {
        let e = ReachabilityEllipse::new(Vec3::zeros(), Vec3::new(2.0, 0.0, 0.0), a);
        let p = e.project(&Vec3::new(1.0, 1.0, 0.0));
        assert!(p.point.iter().all(|v| v.is_finite()), "a = {a}");
    }
}

#[test]
fn the_focal_minimum_is_convex_so_its_linearization_is_a_lower_bound() {
    // the refinement's inner approximation rests on this (src/solve/refine/mod.rs)
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let v = |r: &mut rand_chacha::ChaCha8Rng| {
        Vec3::new(r.random_range(-3.0..3.0), r.random_range(-3.0..3.0), 0.0)
    };
    for z in zones() {
        for _ in 0..2000 {
            let (x1, x2, y1, y2) = (v(&mut rng), v(&mut rng), v(&mut rng), v(&mut rng));
            let f = min_focal_sum(&z, &x1, &x2);
            let lin = f.phi
                + (0..3).map(|k| f.gradient[k] * (y1[k] - x1[k])).sum::<f64>()
                + (0..3)
                    .map(|k| f.gradient[3 + k] * (y2[k] - x2[k]))
                    .sum::<f64>();
            let at_y = min_focal_sum(&z, &y1, &y2).phi;
            assert!(
                at_y >= lin - 1e-9,
                "{z:?}: φ(y) = {at_y} below its linearization {lin}"
            );
        }
    }
}

fn scenario(text: &str) -> Scenario {
    Scenario::from_str(text, "edge.toml", false).unwrap()
}

fn plan_of(s: &Scenario, trajectories: Vec<Vec<Vec3>>) -> LoadedPlan {
    LoadedPlan::of_trajectories(s, trajectories)
}

#[test]
fn a_zone_touching_the_reach_exactly_is_an_attack_at_full_speed() {
    // one agent from (0,0) to (2,0) in 4 s at 1 m/s: reach 4 = 2a; the point (3, 0) has focal
    // sum exactly 4: an attacker at full speed touches it
    let s = scenario("name = \"touch\"\n[time]\nhorizon = 4.0\nsteps = 4\n[motion]\nvmax = 1.0\n[world]\nboundary = [[-1,-2],[4,-2],[4,2],[-1,2]]\n[[world.forbidden]]\nname = \"z\"\npoint = [3.0, 0.0]\n[[agents]]\nname = \"a\"\nstart = [0, 0]\ngoal = [2, 0]\n");
    let t: Vec<Vec3> = (0..=4)
        .map(|j| Vec3::new(0.5 * j as f64, 0.0, 0.0))
        .collect();
    let r = audit(&s, &plan_of(&s, vec![t]), 1e-9);
    assert!(r.constraints_ok());
    assert_eq!(r.worst_margin(), 0.0);
    assert!(
        !r.secure(),
        "a closed zone reached at exactly vmax is reached"
    );
    let w = &r.attacks[0].witness;
    assert!(w
        .iter()
        .any(|(_, p)| (p - Vec3::new(3.0, 0.0, 0.0)).norm() < 1e-12));
}

fn run(text: &str) -> (Scenario, coplan::verify::Report) {
    let s = scenario(text);
    let settings = coplan::solve::Settings::for_scenario(&s);
    let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
    assert!(sol
        .positions
        .iter()
        .all(|p| p.iter().all(|v| v.is_finite())));
    let (_, report) = coplan::pipeline::plan_file(&s, &sol, &settings, 1e-6 * s.world_size());
    (s, report)
}

fn scaled(scale: f64) -> String {
    let p = |x: f64, y: f64| format!("[{}, {}]", x * scale, y * scale);
    format!(
        "name = \"scale\"\n[time]\nhorizon = 20.0\nsteps = 20\n[motion]\nvmax = {}\n[sensing]\nobservation_radius = {}\n[world]\nboundary = [{}, {}, {}, {}]\n[[world.obstacles]]\nname = \"rock\"\npolygon = [{}, {}, {}]\n[[world.forbidden]]\nname = \"z\"\npoint = {}\n[[agents]]\nname = \"a\"\nstart = {}\ngoal = {}\n[[agents]]\nname = \"b\"\nstart = {}\ngoal = {}\n[[schedule]]\nagents = [\"a\", \"b\"]\nwindow = [8.0, 12.0]\n[objective]\nkind = \"length\"\n",
        1.0 * scale,
        1.0 * scale,
        p(0.0, 0.0),
        p(10.0, 0.0),
        p(10.0, 10.0),
        p(0.0, 10.0),
        p(4.0, 4.0),
        p(6.0, 4.0),
        p(5.0, 6.0),
        p(9.0, 9.5),
        p(1.0, 1.0),
        p(9.0, 1.0),
        p(1.0, 3.0),
        p(9.0, 3.0),
    )
}

#[test]
fn kilometre_and_micrometre_scales_plan_secure() {
    for scale in [1e-6, 1.0, 1e5] {
        let (_, r) = run(&scaled(scale));
        assert!(
            r.constraints_ok() && r.secure(),
            "scale {scale}: {:?}",
            r.failures().collect::<Vec<_>>()
        );
    }
}

#[test]
fn one_agent_one_step_and_one_step_windows() {
    // a one-step horizon: no free point, start and goal only
    let (_, r) = run("name = \"one\"\n[time]\nhorizon = 1.0\nsteps = 1\n[motion]\nvmax = 1.0\n[world]\nboundary = [[0,0],[4,0],[4,4],[0,4]]\n[[agents]]\nname = \"a\"\nstart = [1, 1]\ngoal = [1.5, 1]\n[objective]\nkind = \"length\"\n");
    assert!(r.constraints_ok());
    // a window of a single step, collinear boundary vertices, an agent standing still
    // (zero-length segments) next to an obstacle
    let (s, r) = run("name = \"still\"\n[time]\nhorizon = 4.0\nsteps = 8\n[motion]\nvmax = 1.0\n[sensing]\nobservation_radius = 1.0\n[world]\nboundary = [[0,0],[2,0],[4,0],[4,4],[0,4]]\n[[world.obstacles]]\nname = \"rock\"\npolygon = [[1.6,1.6],[2.4,1.6],[2.4,2.4],[1.6,2.4]]\n[[agents]]\nname = \"a\"\nstart = [1, 1]\ngoal = [1, 1]\n[[agents]]\nname = \"b\"\nstart = [1.5, 1]\ngoal = [3, 1]\n[[schedule]]\nagents = [\"a\", \"b\"]\nwindow = [2.0, 2.0]\n[objective]\nkind = \"length\"\n");
    assert_eq!(s.schedule[0].steps, (4, 4));
    assert!(
        r.constraints_ok() && r.secure(),
        "{:?}",
        r.failures().collect::<Vec<_>>()
    );
}

#[test]
fn an_offset_polygon_holds_the_disc_neighbourhood_and_a_shrunk_one_keeps_its_distance() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let p = ConvexPolygon::new(&[[0.0, 0.0], [3.0, 0.0], [4.0, 2.0], [1.0, 3.0]]).unwrap();
    let (grown, shrunk) = (p.offset(0.3).unwrap(), p.offset(-0.3).unwrap());
    for _ in 0..5000 {
        let q = Vec3::new(
            rng.random_range(-1.0..5.0),
            rng.random_range(-1.0..4.0),
            0.0,
        );
        if p.signed_distance(&q) <= 0.3 {
            assert!(
                grown.signed_distance(&q) <= 1e-9,
                "{q:?} within 0.3 m but outside the grown polygon"
            );
        }
        if shrunk.contains(&q) {
            assert!(
                p.signed_distance(&q) <= -0.3 + 1e-9,
                "{q:?} in the shrunk polygon, too near the edge"
            );
        }
    }
    assert!(p.offset(-5.0).is_err(), "shrunk past its inradius");
}

#[test]
fn a_robot_radius_keeps_the_centres_away_from_obstacles_and_the_boundary() {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml"),
    )
    .unwrap()
    .replace("vmax = 0.5", "vmax = 0.5\nradius = 0.2");
    assert!(text.contains("radius = 0.2"));
    let original = scenario(
        &std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper.toml"),
        )
        .unwrap(),
    );
    let (s, r) = run(&text);
    assert!(
        r.constraints_ok() && r.secure(),
        "{:?}",
        r.failures().collect::<Vec<_>>()
    );
    let settings = coplan::solve::Settings::for_scenario(&s);
    let sol = coplan::pipeline::optimize(&s, &settings, None, |_| {}).unwrap();
    for p in &sol.positions {
        for o in &original.obstacles {
            assert!(
                o.zone.signed_distance(p) >= 0.2 - 1e-3,
                "{p:?} within the footprint of {}",
                o.name
            );
        }
        assert!(
            original.boundary.signed_distance(p) <= -0.2 + 1e-3,
            "{p:?} too near the boundary"
        );
    }
    // a separation is accepted now (tests/separation.rs), a negative one is not
    let sep = text.replace("radius = 0.2", "separation = -0.4");
    let e = Scenario::from_str(&sep, "sep.toml", false).unwrap_err();
    assert_eq!(e.field, "motion.separation");
}

/// A forbidden zone outside the workspace is allowed but warned about (it protects nothing);
/// the bundled scenarios have no such zone.
#[test]
fn a_forbidden_zone_outside_the_boundary_is_warned_about() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let paper = std::fs::read_to_string(dir.join("paper.toml")).unwrap();
    let i = paper.find("[[agents]]").unwrap();
    let text = format!(
        "{}[[world.forbidden]]\nname = \"far\"\npoint = [30.0, 3.0]\n\n[[world.forbidden]]\nname = \"touching\"\nbox = {{ min = [8.0, 2.0], max = [9.0, 3.0] }}\n\n{}",
        &paper[..i],
        &paper[i..]
    );
    let s = coplan::scenario::Scenario::from_str(&text, "far.toml", false).unwrap();
    let w = s.warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].starts_with("world.forbidden[2] (far): lies 22.000 m outside"),
        "{w:?}"
    );
    // every bundled scenario
    let files = std::fs::read_dir(&dir)
        .unwrap()
        .map(|f| f.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"));
    for f in files {
        let s = coplan::scenario::Scenario::from_file(&f).unwrap();
        assert!(s.warnings().is_empty(), "{}: {:?}", s.name, s.warnings());
    }
}

/// Issue 28, item 9: in 3-D the exploration field lies on the plane `[objective] altitude`
/// (the world's bottom by default, which kept drones at z ≈ 0.1 m): a survey altitude lifts
/// them; a height outside the world is refused, naming the field.
#[test]
fn the_exploration_field_altitude_lifts_the_drones() {
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/drones3d.toml"),
    )
    .unwrap();
    let mean_z = |extra: &str| {
        let t = text.replacen("[objective]", &format!("[objective]\n{extra}"), 1);
        let mut s = coplan::scenario::Scenario::from_str(&t, "d.toml", false).unwrap();
        let settings = coplan::solve::Settings::for_scenario(&s);
        let planned = coplan::pipeline::plan(&mut s, &settings, None, 1e-4, |_| {}).unwrap();
        assert!(planned.secure(), "{extra}");
        let z: Vec<f64> = planned.solution.positions.iter().map(|p| p.z).collect();
        z.iter().sum::<f64>() / z.len() as f64
    };
    let (low, high) = (mean_z(""), mean_z("altitude = 2.5"));
    assert!(low < 0.5 && high > 1.5, "{low} {high}");
    let t = text.replacen("[objective]", "[objective]\naltitude = 9.0", 1);
    let e = coplan::scenario::Scenario::from_str(&t, "d.toml", false).unwrap_err();
    assert_eq!(e.field, "objective.altitude", "{e}");
}
