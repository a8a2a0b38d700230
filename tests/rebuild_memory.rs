//! A rebuild of ADMM's workspace (the reachability intervals following the realized
//! observations, a screening update) frees the old workspace before it builds the next one: a
//! counting global allocator tracks the live bytes, and between two iterations' progress
//! reports the peak stays well under twice what was live at the first of them.
//!
//! Measured on the two scenarios below, whose first iterations rebuild every other one: the
//! largest rise of the peak over the live bytes is 0.13 and 0.42 of them with the old
//! workspace freed first and the rows in flat arrays of exact length (session 22; 0.10 and
//! 0.49 with the rows in small vectors), 0.73 and 1.16 when the old workspace was still
//! alive during the build (before session 21; on the hall fleet at 1000 × 400 that was the
//! whole run's peak, 4.5 GB against 2.8 GB).

use coplan::scenario::Scenario;
use coplan::solve::Settings;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grow(by: usize) {
    let now = LIVE.fetch_add(by, Ordering::Relaxed) + by;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grow(layout.size());
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size >= layout.size() {
            grow(new_size - layout.size());
        } else {
            LIVE.fetch_sub(layout.size() - new_size, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// `(live bytes at a report, peak live bytes until the next report)` for every pair of
/// consecutive progress reports of an ADMM run on `file`.
fn live_and_peak(file: &str) -> Vec<(usize, usize)> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let s = Scenario::from_file(&path).unwrap();
    let mut settings = Settings::for_scenario(&s);
    settings.refine = false;
    settings.timed_initial_guess = false;
    settings.admm.max_iterations = 200;
    // room for every report, so that recording one does not allocate
    let mut reports = Vec::with_capacity(1000);
    coplan::pipeline::optimize(&s, &settings, None, |_| {
        let live = LIVE.load(Ordering::Relaxed);
        let peak = PEAK.swap(live, Ordering::Relaxed);
        reports.push((live, peak));
    })
    .unwrap();
    reports.windows(2).map(|w| (w[0].0, w[1].1)).collect()
}

#[test]
fn a_rebuild_frees_the_old_workspace_first() {
    for file in [
        "scenarios/warehouse_waypoints.toml",
        "scenarios/drones3d.toml",
    ] {
        let intervals = live_and_peak(file);
        let rise = |&(live, peak): &(usize, usize)| (peak as f64 - live as f64) / live as f64;
        let rebuilds = intervals.iter().filter(|i| rise(i) > 0.05).count();
        let worst = intervals.iter().map(rise).fold(0.0, f64::max);
        // the run rebuilds (else the test would prove nothing)
        assert!(rebuilds >= 5, "{file}: {rebuilds} intervals that allocate");
        assert!(
            worst < 0.6,
            "{file}: the peak rose by {worst:.2} of the live bytes between two reports"
        );
    }
}
