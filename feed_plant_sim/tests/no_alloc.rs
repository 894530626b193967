//! The step path allocates nothing: a counting global allocator watches many steps.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use feed_plant_sim::{Plant, PlantConfig};

struct CountingAllocator;

thread_local! {
    // Only the test's own thread counts, into its own counter: the harness's threads (output
    // capture, the timeout reporter) and the other tests, running in parallel, may allocate
    // meanwhile and are not the code under test.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
    }
}

/// Allocations counted on this thread so far.
fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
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
    let before = allocations();
    let mut sum = 0.0;
    for k in 0..20_000 {
        let u = 2.0 * (k as f64 * 1e-3 * std::f64::consts::TAU).sin();
        let u = if k % 1000 == 7 { f64::NAN } else { u };
        sum += plant.step(u).position_m + plant.measured_position_m();
    }
    let _ = plant.set_disturbance_v(0.5);
    plant.step(0.0);
    // The real-time node's per-step delay (the command's arrival) discretises on the stack.
    for k in 0..1000 {
        sum += plant.step_with_delay(1.0, (k % 9) as f64 * 1e-4).position_m;
    }
    let after = allocations();
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "allocations during stepping");
}

/// The real-time node's deadline thread: apply the latest command, step, catch up after late
/// wake-ups (a bounded catch-up and a skip after a long stall), hand the samples over to the
/// publishing thread. Drained here on the same thread, so the consumer side counts too.
#[cfg(feature = "node")]
#[test]
fn no_alloc_realtime_cycle() {
    use feed_plant_sim::node::realtime::{LoopCore, LoopEvent, CATCH_UP_MAX_PERIODS};
    use feed_plant_sim::node::slot::{CommandSlot, Outbox, SampleRing};

    const PERIOD_NS: i64 = 1_000_000;
    let plant = Plant::new(&PlantConfig::default()).unwrap();
    let (slot, ring, outbox) = (CommandSlot::new(), SampleRing::new(), Outbox::new());
    let mut core = LoopCore::new(plant, PERIOD_NS, 0);
    let (mut stalls, mut published, mut skipped_said) = (0u64, 0u64, 0u64);
    let mut events = |e: LoopEvent| {
        if let LoopEvent::Stalled { skipped, .. } = e {
            stalls += 1;
            skipped_said += skipped;
        }
    };
    core.hand_over(0, &ring, &outbox, 0, &mut events);
    COUNTING.with(|c| c.set(true));
    let before = allocations();
    let mut k = 0i64;
    for cycle in 0..20_000i64 {
        let now = k * PERIOD_NS;
        slot.write(core.last_stamp_ns(), 1.0 * (cycle as f64 * 1e-3).sin(), 1.0 * ((cycle + 1) as f64 * 1e-3).sin(), now + 200_000);
        core.step(slot.read(), now + 300_000, &mut events);
        k += 1;
        let deadline = k * PERIOD_NS;
        let late = match cycle % 5000 {
            4999 => 300 * PERIOD_NS, // a long stall: 50 periods caught up, the rest skipped
            999 | 1999 | 2999 => 3 * PERIOD_NS + 10_000,
            _ => 20_000,
        };
        let mut out = |core: &mut LoopCore, k: i64| {
            core.hand_over(k * PERIOD_NS, &ring, &outbox, deadline + late, &mut |_| {});
        };
        k = core.after_wake(k, deadline, deadline + late, None, &mut out, &mut events);
        core.hand_over(k * PERIOD_NS, &ring, &outbox, deadline + late, &mut events);
        while let Some(s) = outbox.pop() {
            published += 1;
            assert!(s.position_m.is_finite());
        }
    }
    let after = allocations();
    COUNTING.with(|c| c.set(false));
    assert_eq!(after - before, 0, "allocations in the deadline thread's cycle");
    let stats = core.stats();
    assert_eq!(stalls, 4, "late wake-ups of 10 periods or more are stalls, a few periods are not");
    assert_eq!(core.stats().stalls, 4);
    assert_eq!(stats.skipped, 4 * (300 - CATCH_UP_MAX_PERIODS as u64));
    assert_eq!(skipped_said, stats.skipped);
    assert_eq!(stats.cycles, 20_000 + 4 * 3 * 3 + 4 * CATCH_UP_MAX_PERIODS as u64);
    assert_eq!(published, stats.cycles + 1, "every sample (the first one too) is published, none dropped");
    assert_eq!(stats.dropped_samples, 0);
}
