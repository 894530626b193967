//! `Supervisor::update` allocates nothing: a counting global allocator over 10⁵ closed-loop steps,
//! including controller switches and a fault, then a drill cycle with pecks (this binary's only
//! test, so nothing else allocates concurrently).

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
    // Beyond the paper: ESO + feed-forward + integral + delay + adaptive friction compensation,
    // and least-squares MRAC with the friction regressor (its guard trips on the fault below).
    let mut precision_set = ParamSet::defaults(&feed_controller::params::PARAMS);
    for (name, value) in [
        ("observer.kind", Value::string("extended_state")),
        ("pole_placement.feedforward", Value::Bool(true)),
        ("pole_placement.integral", Value::Bool(true)),
        ("friction_compensation.mode", Value::string("adaptive")),
        ("delay_compensation_s", Value::Double(1e-4)),
        ("observer.hold_deadband_m", Value::Double(3e-6)),
        ("mrac.adaptation_law", Value::string("least_squares")),
        ("mrac.friction_regressor", Value::Bool(true)),
    ] {
        precision_set.set(name, &value).unwrap();
    }
    let precise_pp = ControllerConfig::from_params(&precision_set).unwrap();
    let mut ls = precise_pp;
    ls.controller = ControllerKind::Mrac;
    let mut sup = Supervisor::new(&pp).unwrap();
    sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
    let mut set = ParamSet::defaults(&feed_plant_sim::PARAMS);
    set.set("mode", &Value::string("lockstep")).unwrap();
    let mut plant = Plant::new(&PlantConfig::from_params(&set).unwrap()).unwrap();
    let dt = pp.period_s;
    set.set("workpiece.thickness_m", &Value::Double(0.05)).unwrap();
    let drill_plant = PlantConfig::from_params(&set).unwrap();

    COUNTING.with(|c| c.set(true));

    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let mut checksum = 0.0;
    let (mut last_t, mut last_u) = (-dt, 0.0);
    for k in 0..100_000usize {
        match k {
            20_000 => sup.reconfigure(&rd3).unwrap(),
            40_000 => sup.reconfigure(&paper).unwrap(),
            60_000 => sup.reconfigure(&pp).unwrap(),
            75_000 => sup.reconfigure(&precise_pp).unwrap(),
            85_000 => sup.reconfigure(&ls).unwrap(),
            95_000 => sup.reset_adaptation(),
            _ => {}
        }
        // Every 7th sample lost (the laws are advanced over the gap), a gap of 30 periods.
        if k % 7 == 3 || (50_000..50_030).contains(&k) {
            plant.step(last_u);
            continue;
        }
        // A NaN, and a measurement jump that makes the least-squares guard trip.
        let y = match k {
            70_000 => f64::NAN,
            90_000 => plant.measured_position_m() + 0.05,
            _ => plant.measured_position_m(),
        };
        let t = k as f64 * dt;
        let out = sup.update(t, t - last_t, y);
        last_t = t;
        last_u = out.command_v;
        plant.step(out.command_v);
        checksum += out.command_v;
    }
    // A drill cycle with pecks against the plant's workpiece, started, run and read without
    // allocating (only the result's message, a String, would).
    sup.reconfigure(&precise_pp).unwrap();
    // The plant's re-configuration (a test fixture here) is not the code under test.
    COUNTING.with(|c| c.set(false));
    plant.reconfigure(&drill_plant).unwrap();
    COUNTING.with(|c| c.set(true));
    sup.set_setpoint(0.0).unwrap();
    let mut k = 100_000usize;
    // Settle at the setpoint first (the switch from MRAC is bumpless, not instantaneous).
    while k < 102_000 {
        let out = sup.update(k as f64 * dt, dt, plant.measured_position_m());
        plant.step(out.command_v);
        k += 1;
    }
    let goal = feed_controller::drill::DrillGoal {
        surface_position_m: plant.measured_position_m() + 0.005,
        depth_m: 0.003,
        feed_rate_m_s: 0.002,
        approach_clearance_m: 0.0,
        rapid_velocity_m_s: 0.0,
        dwell_time_s: 0.1,
        retract_position_m: plant.measured_position_m(),
        peck_depth_m: 0.001,
    };
    sup.start_cycle(&goal).unwrap();
    let result = loop {
        let out = sup.update(k as f64 * dt, dt, plant.measured_position_m());
        plant.step(out.command_v);
        checksum += sup.cycle_feedback().map_or(0.0, |f| f.position_m);
        k += 1;
        if let Some(r) = sup.take_cycle_result() {
            break r;
        }
        assert!(k < 200_000, "the cycle did not end");
    };
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    COUNTING.with(|c| c.set(false));
    assert!(result.success(), "{}", result.message());
    assert!(checksum.is_finite());
    assert!(sup.mrac_rd3().guard_trips() >= 1, "the guard was not exercised");
    assert_eq!(allocations, 0, "{allocations} allocations in 10^5 cycles");
}
