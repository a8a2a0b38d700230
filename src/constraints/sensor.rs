//! Sensor observations: a scheduled agent comes within a static sensor's radius in its window.
//!
//! The same map and set as a waypoint with the sensor's position and radius:
//! stacked `D = [x_j]_{j ∈ window}`, ζ = `{ some block j has |x_j − s| ≤ r_s }`
//! ([`super::waypoint::WindowedVisit`], realizing [`super::Realizes::Sensor`]).
