//! `Supervisor::update` allocates nothing: a counting global allocator over 10⁵ closed-loop steps,
//! including controller switches and a fault (this binary's only test, so nothing else allocates
//! concurrently).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use feed_controller::params::ControllerConfig;
use feed_controller::reference::ReferenceProfile;
use feed_controller::supervisor::{ControllerKind, MracStructure, Supervisor};
use feed_params::{ParamSet, Value};
use feed_plant_sim::{Plant, PlantConfig};

struct Counting;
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

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn update_and_reconfigure_allocate_nothing_over_100k_steps() {
    let pp = ControllerConfig::paper_defaults();
    let mut rd3 = pp;
    rd3.controller = ControllerKind::Mrac;
    let mut paper = rd3;
    paper.mrac_structure = MracStructure::Paper;
    let mut sup = Supervisor::new(&pp).unwrap();
    sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
    let mut set = ParamSet::defaults(&feed_plant_sim::PARAMS);
    set.set("mode", &Value::string("lockstep")).unwrap();
    let mut plant = Plant::new(&PlantConfig::from_params(&set).unwrap()).unwrap();
    let dt = pp.period_s;

    COUNTING.with(|c| c.set(true));

    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let mut checksum = 0.0;
    for k in 0..100_000usize {
        match k {
            20_000 => sup.reconfigure(&rd3).unwrap(),
            40_000 => sup.reconfigure(&paper).unwrap(),
            60_000 => sup.reconfigure(&pp).unwrap(),
            _ => {}
        }
        let y = if k == 70_000 { f64::NAN } else { plant.measured_position_m() };
        let out = sup.update(k as f64 * dt, dt, y);
        plant.step(out.command_v);
        checksum += out.command_v;
    }
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert!(checksum.is_finite());
    assert_eq!(allocations, 0, "{allocations} allocations in 10^5 cycles");
}
