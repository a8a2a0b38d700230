//! A self-contained HTML animation (no network): the agents moving over time on a canvas sized
//! to the window, a time slider, play/pause, the reachability ellipse of each agent's current
//! interval, attack witness paths (dashed, up to the current time), axes in metres (2-D), a
//! legend, hover details (agent, step, position, margin). 3-D plans get a rotatable view (drag).

use crate::geometry::{Vec3, Zone};
use crate::plan::PlanFile;
use crate::scenario::{Boundary, Scenario};
use crate::verify::attack::Witness;

/// A zone as the page draws it; a halfspace as the polygon where it meets the world's box
/// ([`halfspace_polygon`]), or as its equation when it misses the box.
fn zone_json(z: &Zone, world: (Vec3, Vec3), dim: usize) -> serde_json::Value {
    match z {
        Zone::Point(p) => serde_json::json!({"kind": "point", "p": [p.x, p.y, p.z]}),
        Zone::Halfspace { normal, offset } => {
            match halfspace_polygon(normal, *offset, world, dim) {
                Some(v) => serde_json::json!({"kind": "polygon", "v": v}),
                None => {
                    serde_json::json!({"kind": "halfspace", "n": [normal.x, normal.y, normal.z], "d": offset})
                }
            }
        }
        Zone::Polygon(poly) => {
            serde_json::json!({"kind": "polygon", "v": poly.vertices().iter().map(|v| [v.x, v.y, 0.0]).collect::<Vec<_>>()})
        }
        Zone::Box { min, max } => {
            serde_json::json!({"kind": "box", "min": [min.x, min.y, min.z], "max": [max.x, max.y, max.z]})
        }
    }
}

/// What the page draws of the halfspace `n·x ≥ d` in the world's box `[lo, hi]`: in 2-D, the
/// part of the box's rectangle it covers (the rectangle clipped by the halfplane); in 3-D, its
/// boundary plane's section of the box (the points where the plane crosses the box's twelve
/// edges, in order round their centre), which is what a ceiling or a wall looks like in the
/// rotatable view. `None` when it misses the box (or, in 2-D, covers none of it).
fn halfspace_polygon(
    n: &Vec3,
    d: f64,
    (lo, hi): (Vec3, Vec3),
    dim: usize,
) -> Option<Vec<[f64; 3]>> {
    let corner = |k: usize| {
        Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        )
    };
    let g = |p: &Vec3| n.dot(p) - d;
    let mut pts: Vec<Vec3> = Vec::new();
    if dim == 2 {
        // the rectangle's corners in order, clipped by g ≥ 0
        let ring = [corner(0), corner(1), corner(3), corner(2)];
        for k in 0..4 {
            let (a, b) = (ring[k], ring[(k + 1) % 4]);
            let (ga, gb) = (g(&a), g(&b));
            if ga >= 0.0 {
                pts.push(a);
            }
            if (ga >= 0.0) != (gb >= 0.0) {
                pts.push(a + (b - a) * (ga / (ga - gb)));
            }
        }
        return (pts.len() >= 3).then(|| pts.iter().map(|p| [p.x, p.y, 0.0]).collect());
    }
    // the twelve edges: corner pairs differing in one bit
    for a in 0..8 {
        for bit in [1, 2, 4] {
            let b = a | bit;
            if b == a {
                continue;
            }
            let (pa, pb) = (corner(a), corner(b));
            let (ga, gb) = (g(&pa), g(&pb));
            if ga == 0.0 {
                pts.push(pa);
            } else if (ga > 0.0) != (gb > 0.0) && gb != 0.0 {
                pts.push(pa + (pb - pa) * (ga / (ga - gb)));
            }
        }
    }
    if pts.len() < 3 {
        return None;
    }
    // in order round the centre, in the plane's own axes
    let c = pts.iter().fold(Vec3::zeros(), |s, p| s + p) / pts.len() as f64;
    let u = (pts[0] - c).normalize();
    let v = n.normalize().cross(&u);
    pts.sort_by(|p, q| {
        let (a, b) = (
            (p - c).dot(&v).atan2((p - c).dot(&u)),
            (q - c).dot(&v).atan2((q - c).dot(&u)),
        );
        a.total_cmp(&b)
    });
    pts.dedup_by(|p, q| (*p - *q).norm() < 1e-12);
    Some(pts.iter().map(|p| [p.x, p.y, p.z]).collect())
}

/// The HTML page for a plan and the attack witness paths `attacks` (timed points, as the
/// attacks file has them: drawn as far as the slider's time).
pub fn render(s: &Scenario, plan: &PlanFile, attacks: &[Witness]) -> String {
    // the boundary as written (with `[motion] radius`, not the shrunk limit of the centres)
    let written = s.footprint.as_ref().map_or(&s.boundary, |f| &f.boundary);
    let (lo, hi) = written.bounding_box();
    let boundary = match written {
        Boundary::Polygon(p) => p.vertices().iter().map(|v| [v.x, v.y]).collect::<Vec<_>>(),
        Boundary::Box { min, max } => vec![
            [min.x, min.y],
            [max.x, min.y],
            [max.x, max.y],
            [min.x, max.y],
        ],
    };
    let data = serde_json::json!({
        "name": s.name, "dim": s.dim, "dt": s.dt, "steps": s.steps,
        "bbox": [[lo.x, lo.y, lo.z], [hi.x, hi.y, hi.z]], "boundary": boundary,
        // the obstacles as written (with `[motion] radius`, not the grown limits of the centres)
        "obstacles": s.footprint.as_ref().map_or(&s.obstacles, |f| &f.obstacles).iter().map(|o| serde_json::json!({"name": o.name, "zone": zone_json(&o.zone, (lo, hi), s.dim)})).collect::<Vec<_>>(),
        "forbidden": s.forbidden.iter().map(|o| serde_json::json!({"name": o.name, "zone": zone_json(&o.zone, (lo, hi), s.dim)})).collect::<Vec<_>>(),
        "sensors": s.sensors.iter().map(|x| serde_json::json!({"name": x.name, "p": [x.position.x, x.position.y, x.position.z], "r": x.radius})).collect::<Vec<_>>(),
        "waypoints": s.waypoints.iter().map(|w| serde_json::json!({"agent": w.agent, "p": [w.position.x, w.position.y, w.position.z], "r": w.radius, "window": w.window})).collect::<Vec<_>>(),
        "plan": plan,
        "colours": (0..plan.agents.len()).map(super::agent_colour).collect::<Vec<_>>(),
        "attacks": attacks.iter().map(|w| w.iter().map(|(t, p)| [*t, p.x, p.y, p.z]).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "verdict": plan.solver.as_ref().map(|b| b.verdict.clone()).unwrap_or_else(|| "unverified".into()),
    });
    TEMPLATE
        .replace("__TITLE__", &s.name.replace('<', "&lt;"))
        .replace("__DATA__", &data.to_string().replace("</", "<\\/"))
}

const TEMPLATE: &str = r##"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>coplan — __TITLE__</title>
<style>
body{font-family:sans-serif;margin:12px;color:#222}
#bar{display:flex;gap:12px;align-items:center;margin:8px 0}
#t{width:420px}
canvas{border:1px solid #ccc;background:#fff;display:block}
#tip{position:absolute;pointer-events:none;background:#fffbe6;border:1px solid #aaa;padding:4px 6px;font-size:12px;display:none}
</style></head><body>
<h3 id="title"></h3>
<div id="bar"><button id="play">play</button><input id="t" type="range" min="0" value="0" step="1"><span id="time"></span><span id="hint"></span></div>
<canvas id="c" width="900" height="700"></canvas><div id="tip"></div>
<script>
"use strict";
const D = __DATA__;
const P = D.plan, cv = document.getElementById("c"), ctx = cv.getContext("2d");
const slider = document.getElementById("t"), tip = document.getElementById("tip");
const colours = D.colours; // one per agent, distinct (render::agent_colour)
document.getElementById("title").textContent = D.name + " — " + D.verdict + " — " + P.agents.length + " agents";
slider.max = D.steps;
// the canvas fills the window (at least 600 px wide), 0.78 of it tall
cv.width = Math.max(600, Math.min(window.innerWidth - 30, 1600)); cv.height = Math.round(0.78 * cv.width);
const LEGEND = 170; // pixels kept on the right for the legend
let yaw = 0, pitch = 0, playing = false, drag = null;
if (D.dim === 3) { yaw = 0.6; pitch = 0.5; document.getElementById("hint").textContent = "drag to rotate"; }
const lo = D.bbox[0], hi = D.bbox[1];
const ctr = [(lo[0]+hi[0])/2, (lo[1]+hi[1])/2, (lo[2]+hi[2])/2];
const span = Math.max(hi[0]-lo[0], hi[1]-lo[1], (hi[2]-lo[2]) || 0) || 1;
const scale = 0.85 * Math.min(cv.width - LEGEND, cv.height) / span;
function p3(p) { return [p[0], p[1], p.length > 2 ? p[2] : 0]; }
function proj(p) {
  const q = p3(p); let x = q[0]-ctr[0], y = q[1]-ctr[1], z = q[2]-ctr[2];
  const cy = Math.cos(yaw), sy = Math.sin(yaw); let x1 = cy*x - sy*y, y1 = sy*x + cy*y;
  const cp = Math.cos(pitch), sp = Math.sin(pitch); let y2 = cp*y1 - sp*z;
  return [(cv.width - LEGEND)/2 + scale*x1, cv.height/2 - scale*y2];
}
function poly(pts, fill, stroke) {
  ctx.beginPath(); pts.forEach((p, i) => { const q = proj(p); i ? ctx.lineTo(q[0], q[1]) : ctx.moveTo(q[0], q[1]); });
  ctx.closePath(); if (fill) { ctx.fillStyle = fill; ctx.fill(); } if (stroke) { ctx.strokeStyle = stroke; ctx.stroke(); }
}
function zonePts(z) {
  if (z.kind === "polygon") return z.v;
  if (z.kind === "box") { const a = z.min, b = z.max; return [[a[0],a[1],a[2]],[b[0],a[1],a[2]],[b[0],b[1],a[2]],[a[0],b[1],a[2]]]; }
  return [];
}
function drawZone(o, fill, stroke) {
  const z = o.zone;
  if (z.kind === "point") { const q = proj(z.p); ctx.fillStyle = stroke; ctx.beginPath(); ctx.arc(q[0], q[1], 5, 0, 7); ctx.fill(); ctx.fillText(o.name, q[0]+6, q[1]); return; }
  if (z.kind === "halfspace") { ctx.fillStyle = stroke; ctx.fillText(o.name + ": halfspace n=[" + z.n.map(v => v.toFixed(2)) + "], d=" + z.d.toFixed(2), 10, cv.height - 10); return; }
  const pts = zonePts(z); poly(pts, fill, stroke);
  const c = pts.reduce((a, p) => [a[0]+p[0]/pts.length, a[1]+p[1]/pts.length, a[2]+(p[2]||0)/pts.length], [0,0,0]);
  const q = proj(c); ctx.fillStyle = "#222"; ctx.fillText(o.name, q[0]-10, q[1]);
}
function ellipse(r, colour) {
  const f1 = p3(r.foci[0]), f2 = p3(r.foci[1]), a = r.semi_major;
  const c = Math.hypot(f2[0]-f1[0], f2[1]-f1[1], f2[2]-f1[2]) / 2, b = Math.sqrt(Math.max(a*a - c*c, 0));
  const o = [(f1[0]+f2[0])/2, (f1[1]+f2[1])/2, (f1[2]+f2[2])/2];
  let u = [f2[0]-f1[0], f2[1]-f1[1], f2[2]-f1[2]]; const n = Math.hypot(...u) || 1; u = u.map(v => v/n);
  if (!c) u = [1,0,0];
  const v = Math.abs(u[2]) < 0.9 ? [-u[1], u[0], 0] : [0, -u[2], u[1]]; const vn = Math.hypot(...v); const w = v.map(x => x/vn);
  ctx.beginPath();
  for (let i = 0; i <= 64; i++) { const t = i/64*2*Math.PI; const p = [0,1,2].map(k => o[k] + a*Math.cos(t)*u[k] + b*Math.sin(t)*w[k]); const q = proj(p); i ? ctx.lineTo(q[0], q[1]) : ctx.moveTo(q[0], q[1]); }
  ctx.strokeStyle = colour; ctx.stroke();
}
function axes() {
  if (D.dim !== 2) return;
  const stepM = Math.max(1, Math.ceil(span / 8));
  ctx.fillStyle = "#444"; ctx.strokeStyle = "#ddd";
  for (let x = Math.ceil(lo[0] / stepM) * stepM; x <= hi[0] + 1e-9; x += stepM) {
    const q = proj([x, lo[1], 0]); ctx.fillText(String(x), q[0] - 4, q[1] + 16);
  }
  for (let y = Math.ceil(lo[1] / stepM) * stepM; y <= hi[1] + 1e-9; y += stepM) {
    const q = proj([lo[0], y, 0]); ctx.fillText(String(y), q[0] - 26, q[1] + 4);
  }
  const c = proj([(lo[0] + hi[0]) / 2, lo[1], 0]); ctx.fillText("x (m)", c[0] - 12, c[1] + 32);
  const m = proj([lo[0], (lo[1] + hi[1]) / 2, 0]); ctx.fillText("y (m)", m[0] - 44, m[1] - 12);
}
function legend() {
  const x = cv.width - LEGEND + 10; let y = 24;
  const row = (draw1, label) => { draw1(x, y); ctx.fillStyle = "#222"; ctx.fillText(label, x + 28, y + 4); y += 18; };
  P.agents.forEach((a, i) => row((x0, y0) => { ctx.strokeStyle = colours[i % colours.length]; ctx.lineWidth = 3; ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x0 + 20, y0); ctx.stroke(); ctx.lineWidth = 1; }, a.name));
  y += 6;
  row((x0, y0) => { ctx.fillStyle = "rgba(253,174,107,0.7)"; ctx.fillRect(x0, y0 - 6, 20, 12); }, "forbidden zone");
  row((x0, y0) => { ctx.fillStyle = "rgba(120,120,120,0.6)"; ctx.fillRect(x0, y0 - 6, 20, 12); }, "obstacle");
  row((x0, y0) => { ctx.strokeStyle = "#333"; ctx.beginPath(); ctx.ellipse(x0 + 10, y0, 10, 5, 0, 0, 7); ctx.stroke(); }, "reachable set");
  row((x0, y0) => { ctx.strokeStyle = "#d62728"; ctx.beginPath(); ctx.ellipse(x0 + 10, y0, 10, 5, 0, 0, 7); ctx.stroke(); }, "reaches a zone");
  row((x0, y0) => { ctx.setLineDash([3, 3]); ctx.strokeStyle = "#000"; ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x0 + 20, y0); ctx.stroke(); ctx.setLineDash([]); }, "observation");
  if ((D.attacks || []).length) row((x0, y0) => { ctx.setLineDash([7, 4]); ctx.strokeStyle = "#111"; ctx.lineWidth = 2.5; ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x0 + 20, y0); ctx.stroke(); ctx.setLineDash([]); ctx.lineWidth = 1; }, "attack witness (" + D.attacks.length + ")");
}
function attacks(tNow) {
  // each witness path faint in full, solid as far as the slider's time
  (D.attacks || []).forEach(w => {
    ctx.setLineDash([7, 4]); ctx.strokeStyle = "#111"; ctx.lineWidth = 2.5;
    for (const until of [Infinity, tNow]) {
      ctx.globalAlpha = until === Infinity ? 0.25 : 1; ctx.beginPath();
      let started = false;
      for (let k = 0; k < w.length; k++) {
        if (w[k][0] > until) break;
        const q = proj([w[k][1], w[k][2], w[k][3]]); started ? ctx.lineTo(q[0], q[1]) : ctx.moveTo(q[0], q[1]); started = true;
      }
      ctx.stroke();
    }
    ctx.globalAlpha = 1; ctx.setLineDash([]); ctx.lineWidth = 1;
  });
}
function draw() {
  const j = +slider.value;
  document.getElementById("time").textContent = "t = " + (j*D.dt).toFixed(2) + " s (step " + j + ")";
  ctx.clearRect(0, 0, cv.width, cv.height); ctx.font = "12px sans-serif"; ctx.lineWidth = 1;
  poly(D.boundary.map(p => [p[0], p[1], lo[2]]), null, "#222");
  axes();
  D.obstacles.forEach(o => drawZone(o, "rgba(120,120,120,0.6)", "#444"));
  D.forbidden.forEach(o => drawZone(o, "rgba(253,174,107,0.7)", "#e6550d"));
  D.sensors.forEach((s, k) => { const q = proj(s.p); ctx.strokeStyle = "#3182bd"; ctx.beginPath(); ctx.arc(q[0], q[1], s.r*scale, 0, 7); ctx.stroke(); ctx.fillStyle = "#3182bd"; ctx.fillText(s.name, q[0], q[1]); });
  (D.waypoints || []).forEach((w, i) => { const q = proj(w.p); const col = colours[w.agent % colours.length]; ctx.fillStyle = col; ctx.beginPath(); ctx.moveTo(q[0], q[1]-6); ctx.lineTo(q[0]+6, q[1]); ctx.lineTo(q[0], q[1]+6); ctx.lineTo(q[0]-6, q[1]); ctx.closePath(); ctx.fill(); ctx.fillText("wp" + i + " " + w.window[0] + "-" + w.window[1] + " s", q[0]+8, q[1]+12); });
  (P.reachability || []).forEach(r => { if (r.from_step <= j && j <= r.to_step) ellipse(r, r.min_clearance < 0 ? "#d62728" : "#333"); });
  P.agents.forEach((a, i) => {
    const col = colours[i % colours.length]; ctx.strokeStyle = col; ctx.globalAlpha = 0.35; ctx.lineWidth = 2;
    ctx.beginPath(); a.trajectory.forEach((p, k) => { const q = proj(p); k ? ctx.lineTo(q[0], q[1]) : ctx.moveTo(q[0], q[1]); }); ctx.stroke();
    ctx.globalAlpha = 1; ctx.beginPath(); a.trajectory.slice(0, j+1).forEach((p, k) => { const q = proj(p); k ? ctx.lineTo(q[0], q[1]) : ctx.moveTo(q[0], q[1]); }); ctx.stroke();
    const q = proj(a.trajectory[j]); ctx.fillStyle = col; ctx.beginPath(); ctx.arc(q[0], q[1], 6, 0, 7); ctx.fill(); ctx.fillText(a.name, q[0]+8, q[1]-8);
    ctx.lineWidth = 1;
  });
  (P.observations || []).forEach(o => {
    if (o.step !== j) return; const a = P.agents.find(x => x.name === o.agent); if (!a) return;
    let q = null; if (o.by.startsWith("sensor:")) { const s = D.sensors[+o.by.slice(7)]; if (s) q = s.p; } else { const b = P.agents.find(x => x.name === o.by); if (b) q = b.trajectory[j]; }
    if (!q) return; const p1 = proj(a.trajectory[j]), p2 = proj(q); ctx.setLineDash([3, 3]); ctx.strokeStyle = "#000"; ctx.beginPath(); ctx.moveTo(p1[0], p1[1]); ctx.lineTo(p2[0], p2[1]); ctx.stroke(); ctx.setLineDash([]);
  });
  attacks(j * D.dt);
  legend();
}
slider.addEventListener("input", draw);
document.getElementById("play").addEventListener("click", () => { playing = !playing; document.getElementById("play").textContent = playing ? "pause" : "play"; });
setInterval(() => { if (playing) { slider.value = (+slider.value + 1) % (D.steps + 1); draw(); } }, 120);
cv.addEventListener("mousedown", e => { if (D.dim === 3) drag = [e.clientX, e.clientY]; });
window.addEventListener("mouseup", () => { drag = null; });
cv.addEventListener("mousemove", e => {
  if (drag) { yaw += (e.clientX - drag[0]) * 0.01; pitch += (e.clientY - drag[1]) * 0.01; drag = [e.clientX, e.clientY]; draw(); return; }
  const r = cv.getBoundingClientRect(), mx = e.clientX - r.left, my = e.clientY - r.top, j = +slider.value; let best = null;
  P.agents.forEach(a => { const q = proj(a.trajectory[j]); const d = Math.hypot(q[0]-mx, q[1]-my); if (d < 12 && (!best || d < best.d)) best = {d, a}; });
  if (!best) { tip.style.display = "none"; return; }
  const a = best.a, p = a.trajectory[j];
  const iv = (P.reachability || []).find(x => x.agent === a.name && x.from_step <= j && j <= x.to_step);
  tip.innerHTML = a.name + "<br>step " + j + " (t = " + (j*D.dt).toFixed(2) + " s)<br>position [" + p.map(v => v.toFixed(3)).join(", ") + "]" + (iv ? "<br>interval " + iv.from_step + "-" + iv.to_step + ", margin " + iv.min_clearance.toFixed(3) + " m" : "");
  tip.style.left = (e.pageX + 12) + "px"; tip.style.top = (e.pageY + 12) + "px"; tip.style.display = "block";
});
draw();
document.body.dataset.ready = "1";
document.body.dataset.agents = String(P.agents.length);
document.body.dataset.attacks = String((D.attacks || []).length);
</script></body></html>
"##;

#[cfg(test)]
mod halfspace_tests {
    use super::*;

    /// The polygon's signed area times two in the plane with normal `n` (positive for one
    /// turning direction throughout when the points are in order round a convex polygon).
    fn turns(pts: &[[f64; 3]], n: &Vec3) -> Vec<f64> {
        let p: Vec<Vec3> = pts.iter().map(|a| Vec3::new(a[0], a[1], a[2])).collect();
        (0..p.len())
            .map(|k| {
                let (a, b, c) = (p[k], p[(k + 1) % p.len()], p[(k + 2) % p.len()]);
                (b - a).cross(&(c - b)).dot(n)
            })
            .collect()
    }

    #[test]
    fn a_halfspace_is_its_part_of_the_world_box() {
        let (lo, hi) = (Vec3::zeros(), Vec3::new(10.0, 10.0, 4.0));
        // 2-D: the strip x ≥ 8 of the square
        let strip = halfspace_polygon(
            &Vec3::new(1.0, 0.0, 0.0),
            8.0,
            (lo, Vec3::new(10.0, 10.0, 0.0)),
            2,
        )
        .expect("drawn");
        assert_eq!(strip.len(), 4);
        assert!(strip.iter().all(|p| p[0] >= 8.0 - 1e-12 && p[2] == 0.0));
        // 3-D: a ceiling at 3.5 m is the square at that height
        let ceiling =
            halfspace_polygon(&Vec3::new(0.0, 0.0, 1.0), 3.5, (lo, hi), 3).expect("drawn");
        assert_eq!(ceiling.len(), 4);
        assert!(ceiling.iter().all(|p| (p[2] - 3.5).abs() < 1e-12));
        let t = turns(&ceiling, &Vec3::new(0.0, 0.0, 1.0));
        assert!(
            t.iter().all(|v| *v > 0.0) || t.iter().all(|v| *v < 0.0),
            "in order: {t:?}"
        );
        // an oblique plane through the unit cube: a hexagon, in order, on the plane
        let n = Vec3::new(1.0, 1.0, 1.0);
        let hex = halfspace_polygon(&n, 1.5, (lo, Vec3::new(1.0, 1.0, 1.0)), 3).expect("drawn");
        assert_eq!(hex.len(), 6);
        assert!(hex.iter().all(|p| (p[0] + p[1] + p[2] - 1.5).abs() < 1e-12));
        let t = turns(&hex, &n);
        assert!(
            t.iter().all(|v| *v > 0.0) || t.iter().all(|v| *v < 0.0),
            "in order: {t:?}"
        );
        // a plane beyond the box is not drawn
        assert!(halfspace_polygon(&Vec3::new(0.0, 0.0, 1.0), 9.0, (lo, hi), 3).is_none());
        assert!(halfspace_polygon(
            &Vec3::new(1.0, 0.0, 0.0),
            11.0,
            (lo, Vec3::new(10.0, 10.0, 0.0)),
            2
        )
        .is_none());
    }
}
