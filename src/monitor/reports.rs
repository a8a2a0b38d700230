//! Sighting reports as CSV: the header `t,observer,agent,x,y` (`,z` in 3-D), then one row per
//! sighting. Each row is checked whole: a finite time, a known observer (an agent's name,
//! `sensor:K`, a sensor's `name`, or `base`), a known agent, finite coordinates within the
//! scenario's limits, the right number of fields.

use super::{Observer, Sighting};
use crate::geometry::Vec3;
use crate::scenario::{Scenario, MAX_COORDINATE};

/// The reports' header (2-D; 3-D adds `,z`).
pub const REPORT_HEADER: &str = "t,observer,agent,x,y";

/// A report the monitor cannot take: the line (1-based, the header is line 1) and what is
/// wrong, with the field.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ReportError {
    /// A row that does not parse or names nobody known.
    #[error("line {line}: {field}: {message}")]
    Row {
        /// The line number.
        line: usize,
        /// The field at fault (`t`, `observer`, `agent`, `x`, ...; `-` for the whole row).
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A sighting earlier than one already taken.
    #[error(
        "t: {t} is earlier than the last report's time {after}: reports must come in time order"
    )]
    OutOfOrder {
        /// The sighting's time.
        t: f64,
        /// The latest time taken before it.
        after: f64,
    },
}

/// Checks the header line (line 1).
pub fn check_header(line: &str, s: &Scenario) -> Result<(), ReportError> {
    let expected = if s.dim == 3 {
        format!("{REPORT_HEADER},z")
    } else {
        REPORT_HEADER.to_string()
    };
    let got: String = line.trim().chars().filter(|c| !c.is_whitespace()).collect();
    if got != expected {
        return Err(ReportError::Row {
            line: 1,
            field: "-".into(),
            message: format!("the header is `{}`, expected `{expected}`", line.trim()),
        });
    }
    Ok(())
}

/// One row (`line` its number), as a sighting.
pub fn parse_sighting(text: &str, line: usize, s: &Scenario) -> Result<Sighting, ReportError> {
    let fields: Vec<&str> = text.trim().split(',').map(str::trim).collect();
    let want = 3 + s.dim;
    if fields.len() != want {
        return Err(ReportError::Row {
            line,
            field: "-".into(),
            message: format!(
                "has {} fields, expected {want} (t,observer,agent and {} coordinates)",
                fields.len(),
                s.dim
            ),
        });
    }
    sighting_from_fields(fields[0], fields[1], fields[2], &fields[3..], line, s)
}

/// A sighting from its fields as text (a CSV row's, or a program's: names may then hold
/// commas), each checked as [`parse_sighting`] checks a row's; `line` names it in errors.
pub fn sighting_from_fields(
    t: &str,
    observer: &str,
    agent: &str,
    coordinates: &[&str],
    line: usize,
    s: &Scenario,
) -> Result<Sighting, ReportError> {
    let err = |field: &str, message: String| ReportError::Row {
        line,
        field: field.into(),
        message,
    };
    if coordinates.len() != s.dim {
        return Err(err(
            "-",
            format!("{} coordinates, expected {}", coordinates.len(), s.dim),
        ));
    }
    let number = |text: &str, name: &str, limit: f64| -> Result<f64, ReportError> {
        let v: f64 = text
            .trim()
            .parse()
            .map_err(|_| err(name, format!("`{text}` is not a number")))?;
        if !v.is_finite() || v.abs() > limit {
            return Err(err(
                name,
                format!("{v} is not a finite number within ±{limit:e}"),
            ));
        }
        Ok(v)
    };
    let t = number(t, "t", 1e12)?;
    if t < 0.0 {
        return Err(err("t", format!("{t} is negative")));
    }
    let observer = observer_named(observer, s).ok_or_else(|| {
        err(
            "observer",
            format!("`{observer}` is no agent, sensor or `base` of the scenario"),
        )
    })?;
    let agent = s
        .agents
        .iter()
        .position(|a| a.name == agent)
        .ok_or_else(|| err("agent", format!("`{agent}` is no agent of the scenario")))?;
    let mut position = Vec3::zeros();
    for (k, name) in ["x", "y", "z"].iter().enumerate().take(s.dim) {
        position[k] = number(coordinates[k], name, MAX_COORDINATE)?;
    }
    Ok(Sighting {
        t,
        observer,
        agent,
        position,
    })
}

/// The observer a report names: an agent, `sensor:K`, a sensor's name, or `base`.
pub fn observer_named(name: &str, s: &Scenario) -> Option<Observer> {
    if name == "base" {
        return Some(Observer::Base);
    }
    if let Some(a) = s.agents.iter().position(|a| a.name == name) {
        return Some(Observer::Agent(a));
    }
    if let Some(k) = name
        .strip_prefix("sensor:")
        .and_then(|k| k.parse::<usize>().ok())
        .filter(|&k| k < s.sensors.len())
    {
        return Some(Observer::Sensor(k));
    }
    s.sensors
        .iter()
        .position(|k| k.name == name)
        .map(Observer::Sensor)
}
