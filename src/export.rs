//! Plans in the formats other tools read: CSV rows `agent,t,x,y[,z]`, and one ROS 2
//! `nav_msgs/Path`-shaped message per agent (JSON; `header.stamp` in `sec`/`nanosec`, identity
//! orientations), both at the scenario's time steps.

use crate::plan::LoadedPlan;
use crate::scenario::Scenario;
use std::fmt::Write as _;

/// `agent,t,x,y` (and `z` in 3-D), one row per agent and step, times in seconds.
pub fn csv(s: &Scenario, plan: &LoadedPlan) -> String {
    let mut out = String::from(if s.dim == 3 {
        "agent,t,x,y,z\n"
    } else {
        "agent,t,x,y\n"
    });
    for (agent, points) in s.agents.iter().zip(&plan.trajectories) {
        for (j, p) in points.iter().enumerate() {
            let t = j as f64 * s.dt;
            let _ = write!(out, "{},{t},{},{}", csv_field(&agent.name), p.x, p.y);
            if s.dim == 3 {
                let _ = write!(out, ",{}", p.z);
            }
            out.push('\n');
        }
    }
    out
}

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180).
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// `{agent name: nav_msgs/Path}` with every pose stamped at `j dt` (in frame `frame`).
pub fn ros_paths(s: &Scenario, plan: &LoadedPlan, frame: &str) -> serde_json::Value {
    let header = |t: f64| {
        let sec = t.floor();
        serde_json::json!({
            "stamp": {"sec": sec as i64, "nanosec": ((t - sec) * 1e9).round() as i64},
            "frame_id": frame,
        })
    };
    let paths: serde_json::Map<String, serde_json::Value> = s
        .agents
        .iter()
        .zip(&plan.trajectories)
        .map(|(agent, points)| {
            let poses: Vec<serde_json::Value> = points
                .iter()
                .enumerate()
                .map(|(j, p)| {
                    serde_json::json!({
                        "header": header(j as f64 * s.dt),
                        "pose": {
                            "position": {"x": p.x, "y": p.y, "z": p.z},
                            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                        },
                    })
                })
                .collect();
            (
                agent.name.clone(),
                serde_json::json!({"header": header(0.0), "poses": poses}),
            )
        })
        .collect();
    serde_json::Value::Object(paths)
}
