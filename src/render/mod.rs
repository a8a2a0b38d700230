//! Figures. For now an SVG of the map, trajectories, observation links and reachability ellipses
//! (top view); PNG and animated HTML are issue 6.

pub mod svg;
