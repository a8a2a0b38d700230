//! A self-contained SVG of a plan: boundary, obstacles, forbidden zones, sensors, trajectories,
//! observation links and reachability ellipses coloured by margin (top view for 3-D).

use crate::geometry::box_index::BoxIndex;
use crate::geometry::{ReachabilityEllipse, Vec3, Zone};
use crate::plan::PlanFile;
use crate::scenario::{Boundary, Scenario};
use crate::verify::attack::Witness;
use std::fmt::Write;

fn vec_of(p: &[f64]) -> Vec3 {
    Vec3::new(p[0], p[1], p.get(2).copied().unwrap_or(0.0))
}

/// Renders the plan and attack witness paths (dashed). A 3-D scenario gets the top view and,
/// below it, the side view (x, z).
pub fn render_with_attacks(s: &Scenario, plan: &PlanFile, attacks: &[Witness]) -> String {
    if s.dim == 3 {
        let top = render_view(s, plan, attacks, View::Top);
        let side = render_view(s, plan, attacks, View::Side);
        return stack(&top, &side);
    }
    render_view(s, plan, attacks, View::Top)
}

#[derive(Clone, Copy, PartialEq)]
enum View {
    Top,
    Side,
}

/// Two SVG documents one above the other.
fn stack(top: &str, bottom: &str) -> String {
    let size = |d: &str| -> (f64, f64) {
        let w = d
            .split("width=\"")
            .nth(1)
            .and_then(|r| r.split('"').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or(800.0);
        let h = d
            .split("height=\"")
            .nth(1)
            .and_then(|r| r.split('"').next())
            .and_then(|v| v.parse().ok())
            .unwrap_or(600.0);
        (w, h)
    };
    let ((w1, h1), (w2, h2)) = (size(top), size(bottom));
    let (w, h) = (w1.max(w2), h1 + h2);
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.0} {h:.0}\">\n<g>{}</g>\n<g transform=\"translate(0 {h1:.0})\">{}</g>\n</svg>\n",
        inner(top),
        inner(bottom)
    )
}

fn inner(doc: &str) -> &str {
    let start = doc.find('>').map(|i| i + 1).unwrap_or(0);
    let end = doc.rfind("</svg>").unwrap_or(doc.len());
    &doc[start..end]
}

fn render_view(s: &Scenario, plan: &PlanFile, attacks: &[Witness], view: View) -> String {
    let mut c = Canvas::new(s, view);
    c.header(s, plan);
    c.boundary_and_ticks(s);
    c.obstacles_and_zones(s);
    c.sensors(s);
    c.ellipses(s, plan);
    c.trajectories(plan);
    c.observations(s, plan);
    c.time_ticks(s, plan);
    c.closest_approaches(s, plan);
    c.attacks(attacks, plan.agents.len());
    c.footer(plan);
    c.out
}

/// One view's drawing surface: the drawn plane, its scale, and the SVG text so far.
struct Canvas {
    view: View,
    /// The lower-left and upper-right corners of the drawn plane (metres).
    lo: Vec3,
    hi: Vec3,
    /// Pixels per metre, the padding, the document's size (pixels).
    px: f64,
    pad: f64,
    width: f64,
    height: f64,
    out: String,
    /// The anchor points of the small labels placed so far (observation times, time ticks),
    /// so that a later one goes where it overlaps none ([`Canvas::free_spot`]).
    labels: Vec<(f64, f64)>,
}

/// A small label's box (pixels): wider than `t=12.5` at font size 10, taller than a line.
const LABEL_BOX: (f64, f64) = (34.0, 11.0);

const BOUNDARY_STYLE: &str = r##"fill="none" stroke="#222" stroke-width="2""##;

/// A forbidden zone's fill and outline.
const FORBIDDEN_STYLE: &str =
    r##"fill="#fdae6b" fill-opacity="0.7" stroke="#e6550d" stroke-dasharray="4 2""##;

/// The limits of the robots' centres with `[motion] radius` (the shrunk boundary, the grown
/// obstacles): thin and dashed, so that the walls drawn are the scenario's own.
const CENTRE_LIMIT_STYLE: &str =
    r##"fill="none" stroke="#555" stroke-width="0.8" stroke-dasharray="3 3""##;

/// The boundary as the scenario writes it (before `[motion] radius` shrank it).
fn drawn_boundary(s: &Scenario) -> &Boundary {
    s.footprint.as_ref().map_or(&s.boundary, |f| &f.boundary)
}

impl Canvas {
    fn new(s: &Scenario, view: View) -> Self {
        let flat = |p: &Vec3| flatten(view, p);
        let (blo, bhi) = drawn_boundary(s).bounding_box();
        let (lo, hi) = (flat(&blo), flat(&bhi));
        let (w, h) = (hi.x - lo.x, hi.y - lo.y);
        let px = 640.0 / w.max(h);
        let pad = 50.0;
        Self {
            view,
            lo,
            hi,
            px,
            pad,
            width: w * px + 2.0 * pad + 150.0,
            // below the plot: tick labels, the axis name, the halfspaces line, the view's name
            height: h * px + pad + 76.0,
            out: String::new(),
            labels: Vec::new(),
        }
    }

    /// The drawn plane's point of `p`.
    fn flat(&self, p: &Vec3) -> Vec3 {
        flatten(self.view, p)
    }

    /// The pixel position of `p`.
    fn tx(&self, p: &Vec3) -> (f64, f64) {
        let q = self.flat(p);
        (
            self.pad + (q.x - self.lo.x) * self.px,
            self.pad + (self.hi.y - q.y) * self.px,
        )
    }

    fn line(&mut self, text: std::fmt::Arguments) {
        let _ = self.out.write_fmt(text);
        self.out.push('\n');
    }

    fn polygon(&mut self, pts: &[Vec3], style: &str) {
        let d = self.points(pts.iter());
        self.line(format_args!(r#"<polygon points="{d}" {style}/>"#));
    }

    /// `x,y` pixel pairs separated by spaces.
    fn points<'p>(&self, pts: impl Iterator<Item = &'p Vec3>) -> String {
        pts.map(|p| {
            let (x, y) = self.tx(p);
            format!("{x:.1},{y:.1}")
        })
        .collect::<Vec<_>>()
        .join(" ")
    }

    /// The document's opening, the background and the title with the plan's verdict.
    fn header(&mut self, s: &Scenario, plan: &PlanFile) {
        let (width, height, pad) = (self.width, self.height, self.pad);
        self.line(format_args!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif" font-size="12">"#
        ));
        self.line(format_args!(
            r#"<rect width="100%" height="100%" fill="white"/>"#
        ));
        let verdict = plan
            .solver
            .as_ref()
            .map(|b| b.verdict.as_str())
            .unwrap_or("unverified");
        self.line(format_args!(
            r#"<text x="{pad}" y="20" font-size="15">{} — {:?} — {}</text>"#,
            xml(&s.name),
            s.objective.kind,
            verdict
        ));
    }

    /// A boundary's outline in `style`.
    fn boundary(&mut self, b: &Boundary, style: &str) {
        match b {
            Boundary::Polygon(p) => self.polygon(p.vertices(), style),
            Boundary::Box { min, max } => self.polygon(
                &zone_outline(&Zone::Box {
                    min: *min,
                    max: *max,
                }),
                style,
            ),
        }
    }

    /// The workspace boundary and the axis ticks (every metre, or coarser).
    fn boundary_and_ticks(&mut self, s: &Scenario) {
        self.boundary(drawn_boundary(s), BOUNDARY_STYLE);
        if s.footprint.is_some() {
            self.boundary(&s.boundary, CENTRE_LIMIT_STYLE);
        }
        let (lo, hi) = (self.lo, self.hi);
        let step = ((hi.x - lo.x).max(hi.y - lo.y) / 8.0).ceil().max(1.0);
        let mut t = (lo.x / step).ceil() * step;
        while t <= hi.x + 1e-9 {
            // (the drawn plane's point: y and z both given, for either view)
            let (x, y) = self.tx(&Vec3::new(t, lo.y, lo.y));
            self.line(format_args!(
                r##"<text x="{x:.1}" y="{:.1}" text-anchor="middle" fill="#444">{t}</text>"##,
                y + 16.0
            ));
            t += step;
        }
        let mut t = (lo.y / step).ceil() * step;
        while t <= hi.y + 1e-9 {
            let (x, y) = self.tx(&Vec3::new(lo.x, t, t));
            self.line(format_args!(
                r##"<text x="{:.1}" y="{:.1}" text-anchor="end" fill="#444">{t}</text>"##,
                x - 6.0,
                y + 4.0
            ));
            t += step;
        }
        // the axes' names, in metres
        let vertical = if self.view == View::Side { "z" } else { "y" };
        let mid = 0.5 * (lo + hi);
        let (xb, yb) = self.tx(&Vec3::new(mid.x, lo.y, lo.y));
        let (xl, yl) = self.tx(&Vec3::new(lo.x, mid.y, mid.y));
        self.line(format_args!(
            r##"<text x="{xb:.1}" y="{:.1}" text-anchor="middle" fill="#444">x (m)</text><text x="{:.1}" y="{yl:.1}" text-anchor="middle" fill="#444" transform="rotate(-90 {:.1} {yl:.1})">{vertical} (m)</text>"##,
            yb + 32.0,
            xl - 34.0,
            xl - 34.0
        ));
    }

    /// Obstacles (grey), forbidden zones (orange; points as dots; a halfspace as the part of
    /// the view it covers, or, when it covers all of the view or none of it (a ceiling seen
    /// from above), as one line of text at the bottom: separate lines at one place
    /// overlapped).
    fn obstacles_and_zones(&mut self, s: &Scenario) {
        let written = s.footprint.as_ref().map_or(&s.obstacles, |f| &f.obstacles);
        for z in written {
            let pts = zone_outline(&z.zone);
            self.polygon(&pts, r##"fill="#888" fill-opacity="0.6" stroke="#444""##);
            self.label(&pts, &z.name);
        }
        if let Some(f) = &s.footprint {
            for z in &s.obstacles {
                self.polygon(&zone_outline(&z.zone), CENTRE_LIMIT_STYLE);
            }
            let (pad, y) = (self.pad, self.height - 42.0);
            self.line(format_args!(
                r##"<text x="{pad}" y="{y:.1}" fill="#555">dashed: the limits of the robots' centres (radius {} m)</text>"##,
                f.radius
            ));
        }
        let mut halfspaces: Vec<String> = Vec::new();
        for z in &s.forbidden {
            match &z.zone {
                Zone::Point(q) => {
                    let (x, y) = self.tx(q);
                    self.line(format_args!(
                        r##"<circle cx="{x:.1}" cy="{y:.1}" r="5" fill="#e6550d"/><text x="{:.1}" y="{y:.1}">{}</text>"##,
                        x + 7.0,
                        xml(&z.name)
                    ));
                }
                Zone::Halfspace { normal, offset } => {
                    if let Some(pts) = self.halfspace_region(s, normal, *offset) {
                        self.polygon(&pts, FORBIDDEN_STYLE);
                        self.label(&pts, &z.name);
                        continue;
                    }
                    halfspaces.push(format!(
                        "{}: n = [{}], offset {:.2}",
                        xml(&z.name),
                        normal
                            .iter()
                            .take(s.dim)
                            .map(|c| format!("{c:.2}"))
                            .collect::<Vec<_>>()
                            .join(", "),
                        offset
                    ))
                }
                _ => {
                    let pts = zone_outline(&z.zone);
                    self.polygon(&pts, FORBIDDEN_STYLE);
                    self.label(&pts, &z.name);
                }
            }
        }
        if !halfspaces.is_empty() {
            let (pad, y) = (self.pad, self.height - 26.0);
            let noun = if halfspaces.len() == 1 {
                "halfspace"
            } else {
                "halfspaces"
            };
            self.line(format_args!(
                r##"<text x="{pad}" y="{y:.1}" fill="#e6550d">forbidden {noun}: {}</text>"##,
                halfspaces.join("; ")
            ));
        }
    }

    /// The part of the view's rectangle that the forbidden halfspace `n·x ≥ d` reaches, as
    /// world points of the view; `None` when that is all of the rectangle or none of it.
    ///
    /// A point `(u, v)` of the view stands for every world point along the hidden axis (z from
    /// above, y from the side) within the world's extent `[h₀, h₁]`; the halfspace reaches it
    /// when `n_u u + n_v v + max(n_h h₀, n_h h₁) ≥ d`, a halfplane of the view, clipped here to
    /// the rectangle (one Sutherland-Hodgman pass).
    fn halfspace_region(&self, s: &Scenario, normal: &Vec3, offset: f64) -> Option<Vec<Vec3>> {
        let (blo, bhi) = drawn_boundary(s).bounding_box();
        let (nu, nv, nh, h) = match self.view {
            View::Top => (normal.x, normal.y, normal.z, (blo.z, bhi.z)),
            View::Side => (normal.x, normal.z, normal.y, (blo.y, bhi.y)),
        };
        let reach = (nh * h.0).max(nh * h.1);
        let g = |q: &(f64, f64)| nu * q.0 + nv * q.1 + reach - offset;
        let (lo, hi) = (self.lo, self.hi);
        let corners = [(lo.x, lo.y), (hi.x, lo.y), (hi.x, hi.y), (lo.x, hi.y)];
        let inside = corners.iter().filter(|c| g(c) >= 0.0).count();
        if inside == 0 || inside == 4 {
            return None;
        }
        let mut out = Vec::new();
        for k in 0..4 {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            let (ga, gb) = (g(&a), g(&b));
            if ga >= 0.0 {
                out.push(a);
            }
            if (ga >= 0.0) != (gb >= 0.0) {
                let t = ga / (ga - gb);
                out.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
            }
        }
        let world = |(u, v): (f64, f64)| match self.view {
            View::Top => Vec3::new(u, v, 0.0),
            View::Side => Vec3::new(u, 0.0, v),
        };
        Some(out.into_iter().map(world).collect())
    }

    /// Each sensor's range disc, with its name; each waypoint as a diamond in its agent's
    /// colour, its radius and its window.
    fn sensors(&mut self, s: &Scenario) {
        for sen in &s.sensors {
            let (x, y) = self.tx(&sen.position);
            let r = sen.radius * self.px;
            self.line(format_args!(
                r##"<circle cx="{x:.1}" cy="{y:.1}" r="{r:.1}" fill="#6baed6" fill-opacity="0.2" stroke="#3182bd"/><text x="{x:.1}" y="{y:.1}" text-anchor="middle">{}</text>"##,
                xml(&sen.name)
            ));
        }
        for (i, w) in s.waypoints.iter().enumerate() {
            let c = super::agent_colour(w.agent);
            let (x, y) = self.tx(&w.position);
            let r = (w.radius * self.px).max(1.0);
            self.line(format_args!(
                r##"<circle cx="{x:.1}" cy="{y:.1}" r="{r:.1}" fill="none" stroke="{c}" stroke-dasharray="2 2"/><path d="M {x:.1} {:.1} l 6 6 l -6 6 l -6 -6 z" fill="{c}" stroke="#222"><title>waypoints[{i}] {}, t = {}-{} s</title></path><text x="{:.1}" y="{:.1}" font-size="10" fill="{c}">wp{i} {}-{} s</text>"##,
                y - 6.0,
                xml(&s.agents[w.agent].name),
                w.window[0],
                w.window[1],
                x + 8.0,
                y + 12.0,
                w.window[0],
                w.window[1]
            ));
        }
    }

    /// The reachability ellipses, coloured by clearance and clipped to the plotted area (a
    /// long interval's ellipse can be far larger than the workspace): the orthographic outline
    /// of the spheroid has semi-axes `√(a²(1 − (u·d)²) + b²(u·d)²)` along the projected major
    /// axis and `b` across it (`d` the viewing direction).
    fn ellipses(&mut self, s: &Scenario, plan: &PlanFile) {
        let id = if self.view == View::Side {
            "side"
        } else {
            "top"
        };
        let (x0, y0) = self.tx(&Vec3::new(self.lo.x, self.hi.y, self.hi.y));
        let (x1, y1) = self.tx(&Vec3::new(self.hi.x, self.lo.y, self.lo.y));
        // the plot's frame exactly: an ellipse past it would run over the axes and the legend
        let m = 0.0;
        self.line(format_args!(
            r#"<clipPath id="plot-{id}"><rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}"/></clipPath><g clip-path="url(#plot-{id})">"#,
            x0.min(x1) - m,
            y0.min(y1) - m,
            (x1 - x0).abs() + 2.0 * m,
            (y1 - y0).abs() + 2.0 * m
        ));
        self.ellipse_outlines(s, plan);
        self.line(format_args!("</g>"));
    }

    fn ellipse_outlines(&mut self, s: &Scenario, plan: &PlanFile) {
        let d = if self.view == View::Side {
            Vec3::y()
        } else {
            Vec3::z()
        };
        for r in &plan.reachability {
            let (f1, f2) = (vec_of(&r.foci[0]), vec_of(&r.foci[1]));
            let e = ReachabilityEllipse::new(f1, f2, r.semi_major);
            let colour = if r.min_clearance < 0.0 {
                "#d62728"
            } else if r.min_clearance < 0.05 * s.world_size() {
                "#ff9900"
            } else {
                "#333"
            };
            let ud = e.nu_f.dot(&d);
            let major = (e.a * e.a * (1.0 - ud * ud) + e.b * e.b * ud * ud).sqrt();
            let (cx, cy) = self.tx(&e.centre);
            let pu = self.flat(&e.nu_f);
            let ang = -pu.y.atan2(pu.x).to_degrees();
            self.line(format_args!(
                r#"<ellipse cx="{cx:.1}" cy="{cy:.1}" rx="{:.1}" ry="{:.1}" transform="rotate({ang:.2} {cx:.1} {cy:.1})" fill="none" stroke="{colour}" stroke-width="1"><title>{} {}-{} clearance {:.3}</title></ellipse>"#,
                major * self.px,
                e.b * self.px,
                xml(&r.agent),
                r.from_step,
                r.to_step,
                r.min_clearance
            ));
        }
    }

    /// Every agent's trajectory, start (dot), goal (square), name, and legend entry.
    fn trajectories(&mut self, plan: &PlanFile) {
        for (i, a) in plan.agents.iter().enumerate() {
            let c = super::agent_colour(i);
            let pts: Vec<Vec3> = a.trajectory.iter().map(|p| vec_of(p)).collect();
            let d = self.points(pts.iter());
            self.line(format_args!(
                r#"<polyline points="{d}" fill="none" stroke="{c}" stroke-width="2"/>"#
            ));
            let (sx, sy) = self.tx(&pts[0]);
            let (gx, gy) = self.tx(pts.last().expect("non-empty"));
            self.line(format_args!(
                r#"<circle cx="{sx:.1}" cy="{sy:.1}" r="5" fill="{c}"/><rect x="{:.1}" y="{:.1}" width="9" height="9" fill="{c}"/>"#,
                gx - 4.5,
                gy - 4.5
            ));
            self.line(format_args!(
                r#"<text x="{:.1}" y="{:.1}" fill="{c}" font-weight="bold">{}</text>"#,
                sx + 7.0,
                sy - 6.0,
                xml(&a.name)
            ));
            let (lx, ly) = (self.width - 140.0, self.pad + 20.0 * i as f64);
            self.line(format_args!(
                r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="{c}" stroke-width="3"/><text x="{}" y="{}">{}</text>"#,
                lx + 20.0,
                lx + 26.0,
                ly + 4.0,
                xml(&a.name)
            ));
        }
    }

    /// A dashed link per observation the plan lists (one per pair and step: "a by b" and "b by
    /// a" are one link), labelled with its time where the label does not overlap another
    /// (tried above, below and beside the link's middle; left out when all three overlap).
    fn observations(&mut self, s: &Scenario, plan: &PlanFile) {
        let mut drawn: Vec<(String, String, usize)> = Vec::new();
        for ob in &plan.observations {
            let Some(a) = plan.agents.iter().find(|x| x.name == ob.agent) else {
                continue;
            };
            let pair = if ob.agent < ob.by {
                (ob.agent.clone(), ob.by.clone(), ob.step)
            } else {
                (ob.by.clone(), ob.agent.clone(), ob.step)
            };
            if drawn.contains(&pair) {
                continue;
            }
            drawn.push(pair);
            let p = vec_of(&a.trajectory[ob.step]);
            let q = if let Some(k) = ob.by.strip_prefix("sensor:") {
                k.parse::<usize>()
                    .ok()
                    .and_then(|k| s.sensors.get(k))
                    .map(|sen| sen.position)
            } else {
                plan.agents
                    .iter()
                    .find(|x| x.name == ob.by)
                    .map(|b| vec_of(&b.trajectory[ob.step]))
            };
            let Some(q) = q else {
                continue;
            };
            let ((x1, y1), (x2, y2)) = (self.tx(&p), self.tx(&q));
            self.line(format_args!(
                r##"<line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="#000" stroke-dasharray="2 2"/>"##
            ));
            let (mx, my) = ((x1 + x2) / 2.0, (y1 + y2) / 2.0);
            let spot = self.free_spot(&[
                (mx + 3.0, my - 3.0),
                (mx + 3.0, my + 11.0),
                (mx + 36.0, my + 4.0),
            ]);
            if let Some((x, y)) = spot {
                self.line(format_args!(
                    r##"<text x="{x:.1}" y="{y:.1}" font-size="10">t={:.1}</text>"##,
                    ob.step as f64 * s.dt
                ));
            }
        }
    }

    /// With `[motion] separation = d`: for every pair of agents that comes within `1.5 d`, a
    /// dashed grey measurement line between them at their closest approach (along the straight
    /// segments between steps, as the verifier measures it), with end ticks and no agent's
    /// colour (black and thicker when the pair is closer than `d`), labelled with the
    /// distance; a legend entry.
    fn closest_approaches(&mut self, s: &Scenario, plan: &PlanFile) {
        const SEPARATION_MARK: &str = "#555555";
        const SEPARATION_SHORT: &str = "#000000";
        let d = s.separation;
        if d <= 0.0 {
            return;
        }
        let mut drawn = 0;
        for (b, tb) in plan.agents.iter().enumerate() {
            for ta in &plan.agents[..b] {
                let (mut best, mut at) = (f64::INFINITY, (Vec3::zeros(), Vec3::zeros()));
                let steps = ta.trajectory.len().min(tb.trajectory.len());
                for j in 0..steps.saturating_sub(1) {
                    let (a0, a1) = (vec_of(&ta.trajectory[j]), vec_of(&ta.trajectory[j + 1]));
                    let (b0, b1) = (vec_of(&tb.trajectory[j]), vec_of(&tb.trajectory[j + 1]));
                    let (p, q) = (a0 - b0, a1 - b1);
                    let e = q - p;
                    let t = if e.norm_squared() > 0.0 {
                        (-p.dot(&e) / e.norm_squared()).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let dist = (p + e * t).norm();
                    if dist < best {
                        best = dist;
                        at = (a0 + (a1 - a0) * t, b0 + (b1 - b0) * t);
                    }
                }
                if best > 1.5 * d {
                    continue;
                }
                drawn += 1;
                let ((x1, y1), (x2, y2)) = (self.tx(&at.0), self.tx(&at.1));
                // a measurement, not a path: neutral grey, dashed, with end ticks (no agent's
                // colour); a pair too close is black, thicker, its label saying so
                let (colour, width, dash, note) = if best < d - 1e-4 {
                    (SEPARATION_SHORT, 3.0, "2 2", " (too close)")
                } else {
                    (SEPARATION_MARK, 1.5, "5 3", "")
                };
                self.line(format_args!(
                    r##"<g class="separation"><line x1="{x1:.1}" y1="{y1:.1}" x2="{x2:.1}" y2="{y2:.1}" stroke="{colour}" stroke-width="{width}" stroke-dasharray="{dash}"/><circle cx="{x1:.1}" cy="{y1:.1}" r="2.5" fill="white" stroke="{colour}"/><circle cx="{x2:.1}" cy="{y2:.1}" r="2.5" fill="white" stroke="{colour}"/><text x="{:.1}" y="{:.1}" font-size="10" fill="{colour}">{best:.2} m{note}</text></g>"##,
                    (x1 + x2) / 2.0 + 4.0,
                    (y1 + y2) / 2.0 + 12.0
                ));
            }
        }
        if drawn > 0 {
            let (x, y) = (
                self.width - 140.0,
                self.pad + 20.0 * plan.agents.len() as f64 + 10.0 + 68.0,
            );
            self.line(format_args!(
                r##"<line x1="{x}" y1="{y}" x2="{}" y2="{y}" stroke="{SEPARATION_MARK}" stroke-width="1.5" stroke-dasharray="5 3"/><text x="{}" y="{}">closest approach (≥ {d} m)</text>"##,
                x + 20.0,
                x + 26.0,
                y + 4.0
            ));
        }
    }

    /// A dot every second along each trajectory, labelled every 5 s in the agent's colour,
    /// where the label overlaps no label placed before and no other robot's path (tried
    /// right-below, right-above, left-below and left-above the dot; left out when none of the
    /// four is clear: with many robots a crowded spot keeps its dots and the labels that fit).
    fn time_ticks(&mut self, s: &Scenario, plan: &PlanFile) {
        let every = (1.0 / s.dt).round().max(1.0) as usize;
        let drawn: Vec<Vec<(f64, f64)>> = plan
            .agents
            .iter()
            .map(|a| a.trajectory.iter().map(|p| self.tx(&vec_of(p))).collect())
            .collect();
        let paths = PathIndex::new(&drawn);
        for (i, a) in plan.agents.iter().enumerate() {
            let c = super::agent_colour(i);
            for (j, p) in a.trajectory.iter().enumerate().step_by(every) {
                let (x, y) = self.tx(&vec_of(p));
                let t = j as f64 * s.dt;
                self.line(format_args!(
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="1.8" fill="{c}"/>"#
                ));
                if j == 0 || (t / 5.0 - (t / 5.0).round()).abs() >= 1e-9 {
                    continue;
                }
                let tries = [
                    (x + 3.0, y + 10.0),
                    (x + 3.0, y - 4.0),
                    (x - 24.0, y + 10.0),
                    (x - 24.0, y - 4.0),
                ];
                // not over another robot's path (its own runs through the dot anyway)
                // (the glyphs at font size 9: about 5.5 px a character, 8 px above the baseline)
                let text = format!("{t}s");
                let width = 5.5 * text.len() as f64;
                let clear: Vec<(f64, f64)> = tries
                    .into_iter()
                    .filter(|&(lx, ly)| {
                        !paths.crosses_other(i, (lx, ly - 8.0, lx + width, ly + 1.0))
                    })
                    .collect();
                if let Some((lx, ly)) = self.free_spot(&clear) {
                    self.line(format_args!(
                        r##"<text x="{lx:.1}" y="{ly:.1}" font-size="9" fill="{c}" class="tick">{text}</text>"##
                    ));
                }
            }
        }
    }

    /// The first of `tries` (label anchor points) that overlaps no label placed so far, now
    /// taken; `None` when every one overlaps.
    fn free_spot(&mut self, tries: &[(f64, f64)]) -> Option<(f64, f64)> {
        let (w, h) = LABEL_BOX;
        let spot = tries.iter().copied().find(|&(x, y)| {
            self.labels
                .iter()
                .all(|(lx, ly)| (lx - x).abs() > w || (ly - y).abs() > h)
        })?;
        self.labels.push(spot);
        Some(spot)
    }

    /// The attack witness paths, dashed in near-black (no agent has that colour), each with its
    /// time span in a tooltip, and a legend entry.
    fn attacks(&mut self, attacks: &[Witness], n_agents: usize) {
        for w in attacks {
            let d = self.points(w.iter().map(|(_, p)| p));
            let (t0, t1) = (
                w.first().map_or(0.0, |p| p.0),
                w.last().map_or(0.0, |p| p.0),
            );
            self.line(format_args!(
                r##"<polyline points="{d}" fill="none" stroke="#111" stroke-width="2.5" stroke-dasharray="7 4"><title>attack witness, t = {t0:.2}-{t1:.2} s</title></polyline>"##
            ));
        }
        if !attacks.is_empty() {
            // under the ellipse legend of the footer
            let (x, y) = (
                self.width - 140.0,
                self.pad + 20.0 * n_agents as f64 + 10.0 + 52.0,
            );
            self.line(format_args!(
                r##"<line x1="{x}" y1="{y}" x2="{}" y2="{y}" stroke="#111" stroke-width="2.5" stroke-dasharray="7 4"/><text x="{}" y="{}">attacks ({})</text>"##,
                x + 20.0,
                x + 26.0,
                y + 4.0,
                attacks.len()
            ));
        }
    }

    /// The view's name (side view), the ellipse colour legend and the closing tag.
    fn footer(&mut self, plan: &PlanFile) {
        let pad = self.pad;
        if self.view == View::Side {
            let y = self.height - 10.0;
            self.line(format_args!(
                r##"<text x="{pad}" y="{y:.1}" fill="#444">side view (x, z)</text>"##
            ));
        }
        let ly = pad + 20.0 * plan.agents.len() as f64 + 10.0;
        let lx = self.width - 140.0;
        self.line(format_args!(
            r##"<text x="{lx}" y="{ly}">ellipses: clear</text><text x="{lx}" y="{}" fill="#ff9900">tight</text><text x="{lx}" y="{}" fill="#d62728">overlap</text>"##,
            ly + 16.0,
            ly + 32.0
        ));
        self.out.push_str("</svg>\n");
    }

    /// The zone's name at the centroid of its outline.
    fn label(&mut self, pts: &[Vec3], name: &str) {
        if pts.is_empty() {
            return;
        }
        let c = pts.iter().fold(Vec3::zeros(), |a, b| a + b) / pts.len() as f64;
        let (x, y) = self.tx(&c);
        self.line(format_args!(
            r#"<text x="{x:.1}" y="{y:.1}" text-anchor="middle">{}</text>"#,
            xml(name)
        ));
    }
}

/// The drawn plane: `(x, y)` seen from above, or `(x, z)` seen from the side.
fn flatten(view: View, p: &Vec3) -> Vec3 {
    if view == View::Side {
        Vec3::new(p.x, p.z, 0.0)
    } else {
        Vec3::new(p.x, p.y, 0.0)
    }
}

/// The outline of a polygon or box zone (a box's top view: its four corners).
fn zone_outline(z: &Zone) -> Vec<Vec3> {
    match z {
        Zone::Polygon(p) => p.vertices().to_vec(),
        Zone::Box { min, max } => vec![
            Vec3::new(min.x, min.y, min.z),
            Vec3::new(max.x, min.y, min.z),
            Vec3::new(max.x, max.y, max.z),
            Vec3::new(min.x, max.y, max.z),
        ],
        _ => Vec::new(),
    }
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The robots' path segments on the canvas, in a [`BoxIndex`] of their bounding boxes, to ask
/// which of them cross a label's box without testing every segment.
struct PathIndex {
    /// Every segment: its agent and its two ends (canvas pixels, `z = 0`).
    segments: Vec<(usize, Vec3, Vec3)>,
    index: BoxIndex,
}

impl PathIndex {
    fn new(paths: &[Vec<(f64, f64)>]) -> Self {
        let at = |(x, y): (f64, f64)| Vec3::new(x, y, 0.0);
        let segments: Vec<(usize, Vec3, Vec3)> = paths
            .iter()
            .enumerate()
            .flat_map(|(a, path)| path.windows(2).map(move |w| (a, at(w[0]), at(w[1]))))
            .collect();
        let boxes: Vec<Zone> = segments
            .iter()
            .map(|(_, p, q)| Zone::Box {
                min: p.inf(q),
                max: p.sup(q),
            })
            .collect();
        Self {
            index: BoxIndex::new(&boxes),
            segments,
        }
    }

    /// Whether a path other than agent `own`'s meets the box `[x0, x1] × [y0, y1]`.
    fn crosses_other(&self, own: usize, (x0, y0, x1, y1): (f64, f64, f64, f64)) -> bool {
        let (min, max) = (Vec3::new(x0, y0, 0.0), Vec3::new(x1, y1, 0.0));
        let mut near = Vec::new();
        self.index.overlapping(&min, &max, &mut near);
        let label = Zone::Box { min, max };
        near.iter().any(|&i| {
            let (a, p, q) = &self.segments[i];
            *a != own && label.segment_intersects(p, q)
        })
    }
}
