//! The ADMM iteration allocates nothing: a counting global allocator, read at every iteration's
//! progress report, sees no allocation between two iterations once the window choices are
//! locked (before that, a change of the realized observations rebuilds the reachability
//! constraints, which allocates by design).

use coplan::scenario::{Formulation, Scenario};
use coplan::solve::{admm::Decomposition, Settings};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations in each iteration after the choices lock, for `iterations` ADMM iterations.
fn allocations_per_iteration(
    file: &str,
    formulation: Formulation,
    decomposition: Decomposition,
    iterations: usize,
) -> Vec<usize> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let s = Scenario::from_file(&path).unwrap();
    let mut settings = Settings::for_scenario(&s);
    settings.admm.formulation = formulation;
    settings.admm.decomposition = decomposition;
    settings.refine = false;
    settings.timed_initial_guess = false;
    // never converged, never stalled: every iteration runs
    settings.admm.tolerance = 1e-300;
    settings.admm.dual_tolerance = 1e-300;
    settings.admm.max_iterations = iterations;
    settings.admm.max_polish_iterations = 20;
    settings.admm.stall_window = iterations;
    settings.admm.feasible_patience = iterations;
    let lock_after = settings.admm.lock_after;
    // room for every report, so that recording one does not allocate
    let mut counts = Vec::with_capacity(2 * (iterations + 20));
    coplan::pipeline::optimize(&s, &settings, None, |p| {
        counts.push((p.iteration, ALLOCATIONS.load(Ordering::Relaxed)));
    })
    .unwrap();
    counts
        .windows(2)
        .filter(|w| w[0].0 > lock_after)
        .map(|w| w[1].1 - w[0].1)
        .collect()
}

#[test]
fn an_admm_iteration_allocates_nothing() {
    use Decomposition::{Coupled, PerAgent};
    for (file, formulation, decomposition) in [
        ("scenarios/paper.toml", Formulation::Focal, Coupled),
        ("scenarios/paper.toml", Formulation::Paper, Coupled),
        ("scenarios/drones3d.toml", Formulation::Focal, Coupled),
        ("scenarios/drones3d.toml", Formulation::Paper, Coupled),
        (
            "scenarios/warehouse_waypoints.toml",
            Formulation::Focal,
            Coupled,
        ),
        // one factorization per agent, the blocks in parallel
        ("scenarios/drones3d.toml", Formulation::Focal, PerAgent),
        (
            "scenarios/warehouse_waypoints.toml",
            Formulation::Focal,
            PerAgent,
        ),
    ] {
        let per = allocations_per_iteration(file, formulation, decomposition, 120);
        assert!(per.len() >= 50, "{file}: {} iterations checked", per.len());
        let total: usize = per.iter().sum();
        assert!(
            total == 0,
            "{file} ({formulation:?}, {decomposition:?}): {total} allocations in {} iterations: {per:?}",
            per.len()
        );
    }
}
