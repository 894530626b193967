//! The step path allocates nothing: a counting global allocator watches many steps.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use feed_plant_sim::{Plant, PlantConfig};

struct CountingAllocator;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only the test's own thread counts: the harness's threads (output capture, the timeout
    // reporter) may allocate meanwhile and are not the code under test.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn stepping_allocates_nothing() {
    let config = PlantConfig { noise_stddev_m: 1e-6, ..PlantConfig::default() };
    let mut plant = Plant::new(&config).unwrap();
    COUNTING.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut sum = 0.0;
    for k in 0..20_000 {
        let u = 2.0 * (k as f64 * 1e-3 * std::f64::consts::TAU).sin();
        let u = if k % 1000 == 7 { f64::NAN } else { u };
        sum += plant.step(u).position_m + plant.measured_position_m();
    }
    let _ = plant.set_disturbance_v(0.5);
    plant.step(0.0);
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "allocations during stepping");
}
