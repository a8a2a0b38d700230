//! Fleet families of growing size for `benches/scale.rs` (issue 23): each a scenario TOML for
//! `agents × steps`, built around a plan the geometry makes feasible (straight paths at a fixed
//! fraction of the top speed, every meeting within range at its window, zones placed beyond
//! the reach of the intervals the meetings leave), so that a verdict other than secure points at
//! the optimizer. The time step is 0.5 s everywhere.

use std::fmt::Write as _;

/// A fleet family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fleet {
    /// Lanes 3 m apart, neighbours meeting in alternating 2 s windows, square zones and
    /// obstacles between the lanes (the bench's family since issue 13).
    Lanes,
    /// Lanes 1.5 m apart with chained meetings of alternating parity, point zones between
    /// lanes (close enough that straight lanes are not secure: the optimizer must bend them),
    /// small boxes between lanes, one larger box per ten lanes, a zone strip beside the fleet.
    TightLanes,
    /// Warehouse aisles 2 m apart between box racks broken by cross-aisles, cages (forbidden
    /// boxes) in the cross-aisles, neighbours meeting across the racks.
    Aisles,
    /// Two flows crossing at right angles: eastbound rows and northbound columns 2 m apart,
    /// each flow chained by meetings, and each row's agent meeting its column's agent where
    /// they cross; point zones at the centres of interior cells.
    Crossing,
    /// Lanes 3 m apart with mixed top speeds (0.6, 1.0, 1.4 m/s), a sparse schedule (2 s
    /// windows every 4 s), and cameras (sensors with agent lists) along every lane observing each
    /// agent every 2 s; zones only between the lanes of slower agents.
    MixedSensors,
    /// 3-D drones on two altitude layers between towers (tall boxes), meeting their
    /// neighbours, box zones on the ground and a no-fly ceiling above the world.
    Towers,
    /// A hall (38 × 44 m at 12 robots) with two sub-teams, one driving north in the west half
    /// and one south in the east half, 2.5 m apart, each chained by its own meetings; box racks
    /// across two lanes of every four (their robots go round the rack's ends) and one in the
    /// band between the teams, and three box zones in that band (issue 23's 12-robot hall).
    Hall,
}

impl Fleet {
    /// Every family, in report order.
    pub const ALL: [Fleet; 7] = [
        Fleet::Lanes,
        Fleet::TightLanes,
        Fleet::Aisles,
        Fleet::Crossing,
        Fleet::MixedSensors,
        Fleet::Towers,
        Fleet::Hall,
    ];

    /// The family's name in the bench's table.
    pub fn name(self) -> &'static str {
        match self {
            Fleet::Lanes => "lanes",
            Fleet::TightLanes => "tight-lanes",
            Fleet::Aisles => "aisles",
            Fleet::Crossing => "crossing",
            Fleet::MixedSensors => "mixed-sensors",
            Fleet::Towers => "towers-3d",
            Fleet::Hall => "hall",
        }
    }

    /// The family of a name.
    pub fn from_name(name: &str) -> Option<Fleet> {
        Fleet::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The scenario of `agents × steps`.
    pub fn toml(self, agents: usize, steps: usize) -> String {
        match self {
            Fleet::Lanes => {
                // the zone and obstacle counts of the bench's sizes since issue 13
                let (zones, obstacles) = match agents {
                    3 => (1, 0),
                    10 => (3, 3),
                    30 => (6, 6),
                    50 => (8, 10),
                    100 => (12, 10),
                    _ => ((agents / 8).max(1), agents / 10),
                };
                lanes(agents, steps, zones, obstacles)
            }
            Fleet::TightLanes => tight_lanes(agents, steps),
            Fleet::Aisles => aisles(agents, steps),
            Fleet::Crossing => crossing(agents, steps),
            Fleet::MixedSensors => mixed_sensors(agents, steps),
            Fleet::Towers => towers(agents, steps),
            Fleet::Hall => hall(agents, steps),
        }
    }
}

/// `[[world.X]]` entry named `name` with a square of half-size `h` about `(x, y)`.
fn square(kind: &str, name: &str, x: f64, y: f64, h: f64) -> String {
    format!(
        "[[world.{kind}]]\nname = \"{name}\"\npolygon = [[{},{}],[{},{}],[{},{}],[{},{}]]\n",
        x - h,
        y - h,
        x + h,
        y - h,
        x + h,
        y + h,
        x - h,
        y + h
    )
}

/// A rectangle `[x0, x1] × [y0, y1]`.
fn rectangle(kind: &str, name: &str, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> String {
    format!(
        "[[world.{kind}]]\nname = \"{name}\"\npolygon = [[{x0},{y0}],[{x1},{y0}],[{x1},{y1}],[{x0},{y1}]]\n"
    )
}

/// The header: name, time, speed, sensing and a rectangular boundary.
fn header(name: &str, steps: usize, vmax: f64, radius: f64, w: f64, h: f64) -> String {
    let horizon = steps as f64 * 0.5;
    format!(
        "name = \"{name}\"\n[time]\nhorizon = {horizon}\nsteps = {steps}\n[motion]\nvmax = {vmax}\n\
         [sensing]\nobservation_radius = {radius}\n[world]\nboundary = [[0,0],[{w},0],[{w},{h}],[0,{h}]]\n"
    )
}

/// Agents `a0 …` driving north on their lanes (x = `lane(i)`) from `y0` to `y1`, with their own
/// top speed where `vmax(i)` gives one.
fn northbound(
    agents: usize,
    lane: impl Fn(usize) -> f64,
    y0: f64,
    y1: f64,
    vmax: impl Fn(usize) -> Option<f64>,
) -> String {
    let mut t = String::new();
    for i in 0..agents {
        let x = lane(i);
        let _ = write!(
            t,
            "[[agents]]\nname = \"a{i}\"\nstart = [{x}, {y0}]\ngoal = [{x}, {y1}]\n"
        );
        if let Some(v) = vmax(i) {
            let _ = writeln!(t, "vmax = {v}");
        }
    }
    t
}

/// Chained meetings of `agents` (named `prefix{i}`) in `window`-second windows every `every`
/// seconds, alternating between the pairs `(2k, 2k+1)` and `(2k+1, 2k+2)`.
fn chained(prefix: &str, agents: usize, horizon: f64, window: f64, every: f64) -> String {
    let mut t = String::new();
    let (mut w, mut parity) = (0.0, 0);
    while w + window <= horizon {
        for i in (parity..agents.saturating_sub(1)).step_by(2) {
            let _ = write!(
                t,
                "[[schedule]]\nagents = [\"{prefix}{i}\", \"{prefix}{}\"]\nwindow = [{w}, {}]\n",
                i + 1,
                w + window
            );
        }
        w += every;
        parity = 1 - parity;
    }
    t
}

/// The lanes family of issue 13 (`zones` square zones and `obstacles` square obstacles).
pub fn lanes(agents: usize, steps: usize, zones: usize, obstacles: usize) -> String {
    let horizon = steps as f64 * 0.5;
    let height = 0.5 * horizon + 2.0;
    let lane = |i: usize| 1.5 + 3.0 * i as f64;
    let mut t = header(
        &format!("fleet-{agents}x{steps}"),
        steps,
        1.0,
        3.5,
        3.0 * agents as f64,
        height,
    );
    let gaps = agents.saturating_sub(1).max(1);
    for k in 0..zones {
        let x = lane((k * gaps) / zones.max(1)) + 1.5;
        let y = height * (k + 1) as f64 / (zones + 1) as f64;
        t += &square("forbidden", &format!("z{k}"), x, y, 0.1);
    }
    for k in 0..obstacles {
        let x = lane((k * gaps + gaps / 2) / obstacles.max(1) % gaps) + 1.5;
        let y = height * (k as f64 + 0.5) / obstacles as f64;
        t += &square("obstacles", &format!("o{k}"), x, y, 0.2);
    }
    t += &northbound(agents, lane, 1.0, height - 1.0, |_| None);
    t += &chained("a", agents, horizon, 2.0, 2.0);
    t + "[objective]\nkind = \"length\"\n"
}

fn tight_lanes(agents: usize, steps: usize) -> String {
    let horizon = steps as f64 * 0.5;
    let height = 0.5 * horizon + 2.0;
    let lane = |i: usize| 4.75 + 1.5 * i as f64;
    let width = 4.0 + 1.5 * agents as f64;
    let mut t = header(
        &format!("tight-lanes-{agents}x{steps}"),
        steps,
        1.0,
        2.0,
        width,
        height,
    );
    // a zone strip beside the fleet, beyond the reach of every interval
    t += &rectangle("forbidden", "strip", (0.2, 1.0), (0.0, height));
    for i in 0..agents.saturating_sub(1) {
        let x = lane(i) + 0.75;
        // a point zone between every second pair of interior lanes (the edge agents meet one
        // neighbour only, every 4 s), a small box between the others
        let y = height * (0.25 + 0.5 * ((i * 7) % 10) as f64 / 10.0);
        if i % 2 == 0 && i >= 1 && i + 2 < agents {
            let _ = write!(
                t,
                "[[world.forbidden]]\nname = \"p{i}\"\npoint = [{x}, {y}]\n"
            );
        } else {
            t += &square("obstacles", &format!("b{i}"), x, y, 0.1);
        }
        if i % 10 == 5 {
            t += &square("obstacles", &format!("o{i}"), x, height - y, 0.3);
        }
    }
    t += &northbound(agents, lane, 1.0, height - 1.0, |_| None);
    t += &chained("a", agents, horizon, 2.0, 2.0);
    t + "[objective]\nkind = \"length\"\n"
}

/// `[[world.X]]` entry named `name`: the box `[x0, x1] × [y0, y1]` (a `box`, not a polygon).
fn axis_box(kind: &str, name: &str, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> String {
    format!(
        "[[world.{kind}]]\nname = \"{name}\"\nbox = {{ min = [{x0}, {y0}], max = [{x1}, {y1}] }}\n"
    )
}

fn hall(agents: usize, steps: usize) -> String {
    let horizon = steps as f64 * 0.5;
    let vmax = 1.0;
    let height = 0.5 * vmax * horizon + 6.5;
    let (west, east) = (agents.div_ceil(2), agents / 2);
    let spacing = 2.5;
    let band = 6.0;
    let west_lane = |i: usize| 2.0 + spacing * i as f64;
    let band_x0 = west_lane(west.saturating_sub(1)) + 0.5 * band - 2.0;
    let east_lane = |i: usize| band_x0 + band + 2.0 + spacing * (east.saturating_sub(1) - i) as f64;
    let width = east_lane(0) + 2.0;
    let mut t = header(
        &format!("hall-{agents}x{steps}"),
        steps,
        vmax,
        3.0,
        width,
        height,
    );
    let (y0, y1) = (3.0, height - 3.0);
    // racks across two lanes of every four of each team, 1 m deep: those robots go round
    // their ends
    let teams = [
        ("w", west, &west_lane as &dyn Fn(usize) -> f64, 0.45),
        ("e", east, &east_lane, 0.55),
    ];
    for (team, count, lane, at) in teams {
        for i in (1..count.saturating_sub(1)).step_by(4) {
            let (xa, xb) = (lane(i).min(lane(i + 1)), lane(i).max(lane(i + 1)));
            let y = (at * height).round();
            t += &axis_box(
                "obstacles",
                &format!("rack-{team}{i}"),
                (xa - 0.8, xb + 0.8),
                (y, y + 1.0),
            );
        }
    }
    // the band between the teams: a rack along it and three zones
    let mid = band_x0 + 0.5 * band;
    t += &axis_box(
        "obstacles",
        "rack-band",
        (mid - 0.5, mid + 0.5),
        (0.25 * height, 0.45 * height),
    );
    for (k, yc) in [0.1, 0.6, 0.9].into_iter().enumerate() {
        let y = yc * height;
        t += &axis_box(
            "forbidden",
            &format!("zone{k}"),
            (mid - 1.0, mid + 1.0),
            (y - 1.0, y + 1.0),
        );
    }
    for i in 0..west {
        let x = west_lane(i);
        let _ = write!(
            t,
            "[[agents]]\nname = \"w{i}\"\nstart = [{x}, {y0}]\ngoal = [{x}, {y1}]\n"
        );
    }
    for i in 0..east {
        let x = east_lane(i);
        let _ = write!(
            t,
            "[[agents]]\nname = \"e{i}\"\nstart = [{x}, {y1}]\ngoal = [{x}, {y0}]\n"
        );
    }
    t += &chained("w", west, horizon, 2.0, 2.0);
    t += &chained("e", east, horizon, 2.0, 2.0);
    t + "[objective]\nkind = \"length\"\n"
}

fn aisles(agents: usize, steps: usize) -> String {
    let horizon = steps as f64 * 0.5;
    let vmax = 0.5;
    let height = 0.5 * vmax * horizon + 2.0;
    let aisle = |i: usize| 1.0 + 2.0 * i as f64;
    let width = 2.0 * agents as f64;
    let mut t = header(
        &format!("aisles-{agents}x{steps}"),
        steps,
        vmax,
        2.5,
        width,
        height,
    );
    // racks between the aisles, 6 m apart in y with 2 m cross-aisles
    let blocks = ((height - 1.0) / 6.0).floor() as usize;
    for i in 0..agents.saturating_sub(1) {
        let (x0, x1) = (aisle(i) + 0.5, aisle(i) + 1.5);
        for k in 0..blocks {
            let (y0, y1) = (1.0 + 6.0 * k as f64, 5.0 + 6.0 * k as f64);
            if y1 < height - 1.0 {
                t += &rectangle("obstacles", &format!("r{i}-{k}"), (x0, x1), (y0, y1));
            }
            // a cage in every second cross-aisle, alternating columns, between interior aisles
            let cy = 6.0 + 6.0 * k as f64;
            if (i + k) % 2 == 0 && cy < height - 1.5 && i >= 1 && i + 2 < agents {
                t += &square("forbidden", &format!("c{i}-{k}"), aisle(i) + 1.0, cy, 0.1);
            }
        }
    }
    t += &northbound(agents, aisle, 0.5, height - 0.5, |_| None);
    t += &chained("a", agents, horizon, 2.0, 2.0);
    t + "[objective]\nkind = \"length\"\n"
}

fn crossing(agents: usize, steps: usize) -> String {
    let horizon = steps as f64 * 0.5;
    let side = 0.5 * horizon + 2.0;
    let line = |k: usize| 2.0 + 2.0 * k as f64;
    let east = agents / 2;
    let north = agents - east;
    let mut t = header(
        &format!("crossing-{agents}x{steps}"),
        steps,
        1.0,
        2.5,
        side,
        side,
    );
    // point zones at the centres of interior cells (every second one)
    for r in 1..east.saturating_sub(2) {
        for c in 1..north.saturating_sub(2) {
            let (x, y) = (line(c) + 1.0, line(r) + 1.0);
            if (r + c) % 2 == 0 && x < side - 1.5 && y < side - 1.5 {
                let _ = write!(
                    t,
                    "[[world.forbidden]]\nname = \"z{r}-{c}\"\npoint = [{x}, {y}]\n"
                );
            }
        }
    }
    for k in 0..east {
        let y = line(k).min(side - 1.0);
        let _ = write!(
            t,
            "[[agents]]\nname = \"e{k}\"\nstart = [1, {y}]\ngoal = [{}, {y}]\n",
            side - 1.0
        );
    }
    for k in 0..north {
        let x = line(k).min(side - 1.0);
        let _ = write!(
            t,
            "[[agents]]\nname = \"n{k}\"\nstart = [{x}, 1]\ngoal = [{x}, {}]\n",
            side - 1.0
        );
    }
    t += &chained("e", east, horizon, 2.0, 2.0);
    t += &chained("n", north, horizon, 2.0, 2.0);
    // row k and column k cross at (line(k), line(k)) at the same time, (line(k) − 1) / 0.5 s
    for k in 0..east.min(north) {
        let at = (line(k) - 1.0) / 0.5;
        if at + 1.0 < horizon {
            let _ = write!(
                t,
                "[[schedule]]\nagents = [\"e{k}\", \"n{k}\"]\nwindow = [{}, {}]\n",
                (at - 1.0).max(0.0),
                at + 1.0
            );
        }
    }
    t + "[objective]\nkind = \"length\"\n"
}

fn mixed_sensors(agents: usize, steps: usize) -> String {
    let horizon = steps as f64 * 0.5;
    let speed = 0.3; // every agent drives at half the slowest top speed
    let height = speed * horizon + 2.0;
    let lane = |i: usize| 1.5 + 3.0 * i as f64;
    let mut t = header(
        &format!("mixed-sensors-{agents}x{steps}"),
        steps,
        1.0,
        3.5,
        3.0 * agents as f64,
        height,
    );
    // zones between the lanes of a 0.6 and a 1.0 m/s agent (lanes 3k and 3k + 1): beyond the
    // reach of 2 s intervals of both
    for i in (0..agents.saturating_sub(1)).step_by(3) {
        let y = height * (0.3 + 0.4 * ((i / 3) % 2) as f64);
        t += &square("forbidden", &format!("z{i}"), lane(i) + 1.5, y, 0.1);
    }
    t += &northbound(agents, lane, 1.0, height - 1.0, |i| {
        Some([0.6, 1.0, 1.4][i % 3])
    });
    t += &chained("a", agents, horizon, 2.0, 4.0);
    // a camera on every lane every 2 s of travel, watching its agent as it passes
    for i in 0..agents {
        let mut time = 1.0;
        while time + 1.0 < horizon {
            let y = 1.0 + speed * time;
            let _ = write!(
                t,
                "[[sensors]]\nposition = [{}, {y}]\nradius = 1.0\nwindow = [{}, {}]\nagents = [\"a{i}\"]\n",
                lane(i) + 0.5,
                time - 0.5,
                time + 0.5
            );
            time += 2.0;
        }
    }
    t + "[objective]\nkind = \"length\"\n"
}

fn towers(agents: usize, steps: usize) -> String {
    let horizon = steps as f64 * 0.5;
    let height = 0.5 * horizon + 2.0;
    let per_layer = agents.div_ceil(2);
    let lane = |i: usize| 1.5 + 3.0 * i as f64;
    let width = 3.0 * per_layer as f64;
    let mut t = format!(
        "name = \"towers-{agents}x{steps}\"\n[time]\nhorizon = {horizon}\nsteps = {steps}\n\
         [motion]\nvmax = 1\n[sensing]\nobservation_radius = 4\n[world]\n\
         boundary_box = {{ min = [0, 0, 0], max = [{width}, {height}, 6.5] }}\n"
    );
    // towers between the lanes, every 8 m
    for i in 0..per_layer.saturating_sub(1) {
        let mut y = 4.0 + 2.0 * (i % 3) as f64;
        while y + 2.0 < height {
            let x = lane(i) + 1.5;
            let _ = write!(
                t,
                "[[world.obstacles]]\nname = \"t{i}-{}\"\nbox = {{ min = [{}, {}, 0], max = [{}, {}, 5] }}\n",
                y as usize,
                x - 0.3,
                y - 0.3,
                x + 0.3,
                y + 0.3
            );
            y += 8.0;
        }
    }
    t += "[[world.forbidden]]\nname = \"ceiling\"\nhalfspace = { normal = [0, 0, 1], offset = 6.3 }\n";
    for k in 0..(per_layer / 4).max(1) {
        let x = lane(4 * k) + 1.5;
        let y = height * (k + 1) as f64 / ((per_layer / 4).max(1) + 1) as f64;
        let _ = write!(
            t,
            "[[world.forbidden]]\nname = \"z{k}\"\nbox = {{ min = [{}, {}, 0], max = [{}, {}, 0.3] }}\n",
            x - 0.2,
            y - 0.2,
            x + 0.2,
            y + 0.2
        );
    }
    // two layers: z = 2 and z = 4, agent 2k + layer on lane k
    for i in 0..agents {
        let (k, z) = (i / 2, if i % 2 == 0 { 2.0 } else { 4.0 });
        let _ = write!(
            t,
            "[[agents]]\nname = \"a{i}\"\nstart = [{}, 1, {z}]\ngoal = [{}, {}, {z}]\n",
            lane(k),
            lane(k),
            height - 1.0
        );
    }
    // chained in index order: the two layers of a lane, then the next lane's
    t += &chained("a", agents, horizon, 2.0, 2.0);
    t + "[objective]\nkind = \"length\"\n"
}
