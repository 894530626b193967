//! A live switch of the control law (or a re-tune), at every instant of the paper's sine: at the
//! switch sample the command takes the step the outgoing law takes there (its compensation held),
//! and over the second after it the axis tracks no worse
//! than the worse of the two configurations running alone over that second, never saturating.
//! Switch instants 2.000–2.498 s, every 2 ms (a whole period of the sine's velocity, reversals and
//! peaks included).

use feed_sim::{params_file, ClosedLoop, SimArgs, SimSetup};

const AFTER_STEPS: usize = 1000;
const LIMIT_V: f64 = 10.0;


struct Sample {
    command_v: f64,
    error_mm: f64,
    compensation_v: f64,
}

/// Every sample of a 3.5 s run starting with `from`, changed by `change`
/// (NODE.NAME=VALUE) at `switch_s`, or from the start.
fn run(files: &[&str], from: &str, change: Option<&str>, switch_s: Option<f64>) -> Vec<Sample> {
    let mut sets = vec![format!("feed_controller.controller={from}")];
    sets.extend(change.filter(|_| switch_s.is_none()).map(String::from));
    let args = SimArgs {
        params_files: files.iter().map(|f| params_file(f)).collect(),
        sets,
        at: change.zip(switch_s).map(|(c, t)| vec![format!("{t}:{c}")]).unwrap_or_default(),
        duration_s: Some(3.5),
        ..SimArgs::default()
    };
    let mut sim = ClosedLoop::new(&SimSetup::from_args(&args).unwrap()).unwrap();
    (0..sim.steps_for(3.5))
        .map(|_| sim.step().output)
        .map(|o| Sample {
            command_v: o.command_v,
            error_mm: (o.reference_m - o.position_m).abs() * 1e3,
            compensation_v: o.friction_compensation_v + o.thrust_compensation_v,
        })
        .collect()
}

/// `step_bound`: the most the command may step from one period to the next over the second after
/// the change, relative to the largest step of either configuration alone there (none: not
/// bounded, for a switch of laws, where the new law's own response sets the steps).
fn check(files: &[&str], from: &str, change: &str, step_bound: Option<f64>) {
    let alone = [run(files, from, None, None), run(files, from, Some(change), None)];
    let (mut worst_ratio, mut worst_step) = ((0.0f64, 0.0), (0.0f64, 0.0));
    for i in 0..250 {
        let switch_s = 2.0 + 0.002 * i as f64;
        let k = (switch_s * 1000.0).round() as usize;
        let switched = run(files, from, Some(change), Some(switch_s));
        let label = format!("{files:?} {from}, {change} at {switch_s:.3} s");
        let [from_run, _] = &alone;
        let continued = from_run[k].command_v - from_run[k].compensation_v + from_run[k - 1].compensation_v;
        assert!((switched[k].command_v - continued).abs() < 1e-9, "{label}: {} V at the switch, not the outgoing law's {continued} V", switched[k].command_v);
        let window = k..k + AFTER_STEPS;
        let peak = |v: &[Sample]| v[window.clone()].iter().map(|s| s.error_mm).fold(0.0, f64::max);
        let ratio = peak(&switched) / peak(&alone[0]).max(peak(&alone[1]));
        assert!(ratio <= 1.1, "{label}: |r − y| peaks at {:.3} mm over the next second, {ratio:.2}× the laws' own", peak(&switched));
        assert!(switched[window.clone()].iter().all(|s| s.command_v.abs() < LIMIT_V), "{label}: saturates");
        let largest_step = |v: &[Sample]| window.clone().map(|j| (v[j].command_v - v[j - 1].command_v).abs()).fold(0.0, f64::max);
        let step = largest_step(&switched);
        if let Some(bound) = step_bound {
            let own = largest_step(&alone[0]).max(largest_step(&alone[1]));
            assert!(step <= bound * own, "{label}: the command steps {step:.2} V, {:.1}× the largest step alone", step / own);
        }
        if ratio > worst_ratio.0 {
            worst_ratio = (ratio, switch_s);
        }
        if step > worst_step.0 {
            worst_step = (step, switch_s);
        }
    }
    println!(
        "{files:?} {from}, {change}: worst |r − y| ratio {:.3} (switch at {:.3} s), largest command step {:.2} V (at {:.3} s)",
        worst_ratio.0, worst_ratio.1, worst_step.0, worst_step.1
    );
}

/// precision.yaml's least-squares MRAC taking over mid-stroke restarted at θ* with P(0): in 67 of
/// 500 instants its estimate ran off (c0 halved within 0.1 s), ±10 V and 35 mm off the sine.
#[test]
fn precision_yaml_switches_either_way_at_any_instant() {
    check(&["precision.yaml"], "pole_placement", "feed_controller.controller=mrac", None);
    check(&["precision.yaml"], "mrac", "feed_controller.controller=pole_placement", None);
}

/// Re-tuned, least squares kept a restarted estimate with its friction terms at 0: ±13 V steps.
#[test]
fn precision_yaml_least_squares_retunes_at_any_instant() {
    check(&["precision.yaml"], "mrac", "feed_controller.mrac.ls.dead_zone_v=0.021", Some(1.5));
}

#[test]
fn the_papers_design_switches_either_way_at_any_instant() {
    check(&[], "pole_placement", "feed_controller.controller=mrac", None);
    check(&[], "mrac", "feed_controller.controller=pole_placement", None);
}
