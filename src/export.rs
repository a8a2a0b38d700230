//! Plans in the formats other tools read: CSV rows `agent,t,x,y[,z]`, and one ROS 2
//! `nav_msgs/Path`-shaped message per agent (JSON; `header.stamp` in `sec`/`nanosec`, identity
//! orientations), both at the scenario's time steps.

use crate::plan::LoadedPlan;
use crate::scenario::Scenario;
use serde::Serialize;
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

/// `{agent name: nav_msgs/Path}` (keys sorted by name) with every pose stamped at `j dt` (in
/// frame `frame`).
pub fn ros_paths(s: &Scenario, plan: &LoadedPlan, frame: &str) -> RosPaths {
    let header = |t: f64| {
        let sec = t.floor();
        Header {
            frame_id: frame.to_string(),
            stamp: Time {
                nanosec: ((t - sec) * 1e9).round() as i64,
                sec: sec as i64,
            },
        }
    };
    s.agents
        .iter()
        .zip(&plan.trajectories)
        .map(|(agent, points)| {
            let poses = points
                .iter()
                .enumerate()
                .map(|(j, p)| PoseStamped {
                    header: header(j as f64 * s.dt),
                    pose: Pose {
                        orientation: Quaternion {
                            w: 1.0,
                            x: 0.0,
                            y: 0.0,
                            z: 0.0,
                        },
                        position: Point {
                            x: p.x,
                            y: p.y,
                            z: p.z,
                        },
                    },
                })
                .collect();
            (
                agent.name.clone(),
                NavPath {
                    header: header(0.0),
                    poses,
                },
            )
        })
        .collect()
}

/// The ROS 2 export: each agent's `nav_msgs/Path`, by agent name.
pub type RosPaths = std::collections::BTreeMap<String, NavPath>;

/// `nav_msgs/Path` (fields in alphabetical order, as serialized).
#[derive(Serialize)]
pub struct NavPath {
    /// The path's header (stamped at t = 0).
    pub header: Header,
    /// One stamped pose per step.
    pub poses: Vec<PoseStamped>,
}

/// `std_msgs/Header`.
#[derive(Serialize)]
pub struct Header {
    /// The coordinate frame.
    pub frame_id: String,
    /// The time stamp.
    pub stamp: Time,
}

/// `builtin_interfaces/Time`.
#[derive(Serialize)]
pub struct Time {
    /// Nanoseconds past `sec`.
    pub nanosec: i64,
    /// Whole seconds.
    pub sec: i64,
}

/// `geometry_msgs/PoseStamped`.
#[derive(Serialize)]
pub struct PoseStamped {
    /// Stamped at the step's time.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

/// `geometry_msgs/Pose` (identity orientation).
#[derive(Serialize)]
pub struct Pose {
    /// The orientation (identity).
    pub orientation: Quaternion,
    /// The position.
    pub position: Point,
}

/// `geometry_msgs/Quaternion`.
#[derive(Serialize)]
pub struct Quaternion {
    /// Real part.
    pub w: f64,
    /// i.
    pub x: f64,
    /// j.
    pub y: f64,
    /// k.
    pub z: f64,
}

/// `geometry_msgs/Point`.
#[derive(Serialize)]
pub struct Point {
    /// x, metres.
    pub x: f64,
    /// y, metres.
    pub y: f64,
    /// z, metres.
    pub z: f64,
}
