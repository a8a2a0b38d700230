//! Non-convex obstacles and forbidden zones in scenario files (`outline`): split into convex parts
//! (`NAME#1`, ...), planned around, verified, and refused with the file's field when they are not
//! simple polygons.

use coplan::geometry::Vec3;
use coplan::pipeline;
use coplan::scenario::Scenario;
use coplan::solve::Settings;

/// An L-shaped wall between the agents' starts and goals, and a U-shaped forbidden zone beside
/// r2's goal.
fn scenario(extra_agent: &str) -> String {
    format!(
        r#"
name = "nonconvex"
[time]
horizon = 30.0
steps = 60
[motion]
vmax = 0.6
[sensing]
observation_radius = 1.2
[world]
boundary = [[0, 0], [10, 0], [10, 10], [0, 10]]
[[world.obstacles]]
name = "wall"
outline = [[3, 3], [7, 3], [7, 4], [4, 4], [4, 7], [3, 7]]
[[world.forbidden]]
name = "vault"
outline = [[6, 6], [9, 6], [9, 9], [8, 9], [8, 7], [7, 7], [7, 9], [6, 9]]
[[agents]]
name = "r1"
start = [1, 1]
goal = [1, 9]
[[agents]]
name = "r2"
start = [9, 1]
goal = [5, 9]
{extra_agent}
[[schedule]]
agents = ["r1", "r2"]
window = [10.0, 20.0]
"#
    )
}

#[test]
fn non_convex_zones_load_as_convex_parts() {
    let s = Scenario::from_str(&scenario(""), "nonconvex.toml", false).unwrap();
    let names: Vec<&str> = s.obstacles.iter().map(|z| z.name.as_str()).collect();
    assert_eq!(names, ["wall#1", "wall#2"]);
    assert!(s.forbidden.len() >= 3, "{:?}", s.forbidden);
    assert!(s
        .forbidden
        .iter()
        .all(|z| z.name.starts_with("vault#") && z.source == 0));
    // the notch is not part of the zone (it is inside the zone's convex hull); the arms are
    let notch = Vec3::new(7.5, 8.5, 0.0);
    assert!(s.forbidden.iter().all(|z| !z.zone.contains(&notch)));
    let arm = Vec3::new(6.5, 8.5, 0.0);
    assert!(s.forbidden.iter().any(|z| z.zone.contains(&arm)));
}

#[test]
fn errors_name_the_file_entry() {
    // a goal inside the wall's vertical arm (its second part)
    let text = scenario("[[agents]]\nname = \"r3\"\nstart = [1, 5]\ngoal = [3.5, 6]\n");
    let e = Scenario::from_str(&text, "in_wall.toml", false).unwrap_err();
    assert_eq!(e.field, "agents[2].goal", "{e}");
    assert!(e.message.contains("wall#"), "{e}");
    // a bow tie is not a polygon coplan can split
    let text = scenario("").replace(
        "[[3, 3], [7, 3], [7, 4], [4, 4], [4, 7], [3, 7]]",
        "[[3, 3], [7, 7], [7, 3], [3, 7], [2, 5]]",
    );
    let e = Scenario::from_str(&text, "bowtie.toml", false).unwrap_err();
    assert_eq!(e.field, "world.obstacles[0].outline", "{e}");
    assert!(e.message.contains("not simple"), "{e}");
    // `polygon` stays convex (the contract): a non-convex one is refused, with the way out
    let text = scenario("").replacen("outline = [[3, 3]", "polygon = [[3, 3]", 1);
    let e = Scenario::from_str(&text, "polygon.toml", false).unwrap_err();
    assert_eq!(e.field, "world.obstacles[0].polygon", "{e}");
    assert!(
        e.message.contains("not convex") && e.message.contains("`outline`"),
        "{e}"
    );
    // a convex outline is one zone under its own name
    let text = scenario("").replace(
        "outline = [[3, 3], [7, 3], [7, 4], [4, 4], [4, 7], [3, 7]]",
        "outline = [[3, 3], [7, 3], [7, 4], [3, 4]]",
    );
    let s = Scenario::from_str(&text, "convex.toml", false).unwrap();
    assert_eq!(s.obstacles[0].name, "wall");
    // a part's name that collides with another zone's is reported at the zone's own entry
    let text = scenario("").replace(
        "name = \"vault\"\noutline = [[6, 6], [9, 6], [9, 9], [8, 9], [8, 7], [7, 7], [7, 9], [6, 9]]",
        "name = \"wall#2\"\npolygon = [[6, 6], [9, 6], [9, 9], [6, 9]]",
    );
    let e = Scenario::from_str(&text, "dup.toml", false).unwrap_err();
    assert!(e.field.starts_with("world.forbidden[0]"), "{e}");
}

#[test]
fn plans_around_the_parts_are_secure_and_verified() {
    let mut s = Scenario::from_str(&scenario(""), "nonconvex.toml", false).unwrap();
    let settings = Settings::for_scenario(&s);
    let planned = pipeline::plan(&mut s, &settings, None, 1e-4, |_| {}).unwrap();
    assert!(
        planned.secure(),
        "{:?}",
        planned.report.failures().collect::<Vec<_>>()
    );
    // every point of every trajectory outside the L (checked against the polygon itself: the
    // L is the union of [3,7]x[3,4] and [3,4]x[3,7])
    let in_l = |p: &Vec3| {
        let a = p.x > 3.0 && p.x < 7.0 && p.y > 3.0 && p.y < 4.0;
        let b = p.x > 3.0 && p.x < 4.0 && p.y > 3.0 && p.y < 7.0;
        a || b
    };
    let n = s.steps + 1;
    for a in 0..s.agents.len() {
        for p in &planned.solution.positions[a * n..(a + 1) * n] {
            assert!(!in_l(p), "{} at {p:?}", s.agents[a].name);
        }
    }
}

/// The same L given as two overlapping rectangles, as a user might write it: planned secure
/// (before obstacles knew their neighbours, ADMM stalled with r2 inside the vertical bar: each
/// rectangle's chosen face led into the other).
#[test]
fn overlapping_rectangles_are_planned_around() {
    let text = scenario("").replace(
        "name = \"wall\"\noutline = [[3, 3], [7, 3], [7, 4], [4, 4], [4, 7], [3, 7]]",
        "name = \"bar\"\npolygon = [[3, 3], [7, 3], [7, 4], [3, 4]]\n[[world.obstacles]]\nname = \"post\"\npolygon = [[3, 3], [4, 3], [4, 7], [3, 7]]",
    );
    let mut s = Scenario::from_str(&text, "rectangles.toml", false).unwrap();
    assert_eq!(s.obstacles.len(), 2);
    let settings = Settings::for_scenario(&s);
    let planned = pipeline::plan(&mut s, &settings, None, 1e-4, |_| {}).unwrap();
    assert!(
        planned.secure(),
        "{:?}",
        planned.report.failures().collect::<Vec<_>>()
    );
}

/// Alternating projections onto the outsides of two parts that share an edge, from a point on
/// that edge: with neighbours the point leaves both parts; each part alone would send it into
/// the other.
#[test]
fn a_point_between_two_parts_is_projected_out_of_both() {
    use coplan::geometry::decompose::overlapping_convex_parts;
    use coplan::geometry::Zone;
    use coplan::solve::constraints::obstacle::OutsideObstacle;
    use coplan::solve::constraints::ConstraintSet;
    let parts =
        overlapping_convex_parts(&[[3., 3.], [7., 3.], [7., 4.], [4., 4.], [4., 7.], [3., 7.]])
            .unwrap();
    assert_eq!(parts.len(), 2);
    let zones: Vec<Zone> = parts.into_iter().map(Zone::Polygon).collect();
    let margin = 0.03;
    let start = Vec3::new(3.5, 3.5, 0.0); // on the shared diagonal
    for with_neighbours in [true, false] {
        let mut sets: Vec<OutsideObstacle> = (0..2)
            .map(|i| {
                let others = if with_neighbours {
                    vec![zones[1 - i].clone()]
                } else {
                    Vec::new()
                };
                OutsideObstacle::with_neighbours(zones[i].clone(), others, &start, margin)
            })
            .collect();
        let mut v = [start.x, start.y, 0.0];
        for _ in 0..20 {
            for set in sets.iter_mut() {
                set.project(&mut v);
            }
        }
        let p = Vec3::new(v[0], v[1], 0.0);
        let clear = zones.iter().all(|z| z.signed_distance(&p) >= margin - 1e-9);
        assert_eq!(
            clear, with_neighbours,
            "{p:?} (neighbours: {with_neighbours})"
        );
    }
}
