//! Offline, exact: after an interruption longer than the measurement timeout the axis comes back
//! gently (issue 13). The supervisor runs the paper sine on the linear plant; the loop then stops
//! for a while (the drive holds the last command for its 0.1 s watchdog, then 0 V) while the
//! time-based reference moves on; the first sample after it arrives one long interval later.
//! Before the restart from the measurement the axis caught up at full voltage (the issue's
//! campaign: 43–48 saturated cycles after a 0.75 s stop).

use feed_controller::params::{ControllerConfig, PARAMS};
use feed_controller::reference::ReferenceProfile;
use feed_controller::supervisor::Supervisor;
use feed_params::{ParamSet, Value};
use feed_plant_sim::{Plant, PlantConfig};

const DT: f64 = 1e-3;
const WATCHDOG_CYCLES: usize = 100;

fn plant() -> Plant {
    let mut set = ParamSet::defaults(&feed_plant_sim::PARAMS);
    set.set("mode", &Value::string("lockstep")).unwrap();
    set.set("friction.coulomb", &Value::Double(0.0)).unwrap();
    set.set("friction.stribeck", &Value::Double(0.0)).unwrap();
    Plant::new(&PlantConfig::from_params(&set).unwrap()).unwrap()
}

/// What the loop did over a stretch: saturated cycles, peak |r − y|, peak |Δu| between cycles.
#[derive(Debug, Default)]
struct Stretch {
    saturated: usize,
    peak_error_m: f64,
    peak_step_v: f64,
}

struct Rig {
    sup: Supervisor,
    plant: Plant,
    k: usize,
    last_u: f64,
}

impl Rig {
    fn new() -> Rig {
        let mut sup = Supervisor::new(&ControllerConfig::from_params(&ParamSet::defaults(&PARAMS)).unwrap()).unwrap();
        sup.set_profile(&ReferenceProfile::PAPER_SINE).unwrap();
        Rig { sup, plant: plant(), k: 0, last_u: 0.0 }
    }

    /// `n` cycles; the first one `interval_s` after the previous sample.
    fn run(&mut self, n: usize, mut interval_s: f64) -> Stretch {
        let mut s = Stretch::default();
        for _ in 0..n {
            let out = self.sup.update(self.k as f64 * DT, interval_s, self.plant.measured_position_m());
            interval_s = DT;
            s.saturated += usize::from(out.saturated);
            s.peak_error_m = s.peak_error_m.max(out.tracking_error_m.abs());
            s.peak_step_v = s.peak_step_v.max((out.command_v - self.last_u).abs());
            self.last_u = out.command_v;
            self.plant.step(out.command_v);
            self.k += 1;
        }
        s
    }

    /// The loop stops for `cycles`: the drive holds the last command, then its watchdog 0 V.
    fn stall(&mut self, cycles: usize) {
        for i in 0..cycles {
            self.plant.step(if i < WATCHDOG_CYCLES { self.last_u } else { 0.0 });
            self.k += 1;
        }
        self.last_u = 0.0;
    }
}

#[test]
fn after_a_stall_the_axis_comes_back_within_the_motion_limits() {
    let mut rig = Rig::new();
    rig.run(2000, DT);
    let normal = rig.run(1000, DT);
    assert_eq!(normal.saturated, 0);
    for stall_s in [0.2, 0.75, 2.0, 5.0] {
        let cycles = (stall_s / DT) as usize;
        rig.stall(cycles);
        let back = rig.run(1500, cycles as f64 * DT + DT);
        let settled = rig.run(1000, DT);
        eprintln!("stall {stall_s} s: normal {normal:?}, back {back:?}, settled {settled:?}");
        assert_eq!(back.saturated, 0, "stall {stall_s} s: saturated cycles on the way back");
        // No full-voltage jump: the restart begins at 0 V and ramps (the observer restarts at
        // rest while the axis still coasts: a few volts).
        assert!(back.peak_step_v < 4.0, "stall {stall_s} s: the command stepped {} V", back.peak_step_v);
        assert!(
            settled.peak_error_m < 1.05 * normal.peak_error_m,
            "stall {stall_s} s: {} m once settled, {} m before",
            settled.peak_error_m,
            normal.peak_error_m
        );
    }
}
