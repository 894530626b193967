//! A live switch of the control law, at every instant of the paper's sine: the command continues
//! at the switch sample, and over the second after it the axis tracks no worse than the worse of
//! the two laws running alone over that second, never saturating. Switch instants 2.000–2.498 s,
//! every 2 ms (a whole period of the sine's velocity, reversals and peaks included).

use feed_sim::{ClosedLoop, SimArgs, SimSetup};

const AFTER_STEPS: usize = 1000;
const LIMIT_V: f64 = 10.0;

fn params_file(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch_scripts/params").join(name)
}

/// (command, |r − y|) of every sample of a 3.5 s run starting with `from`, switched to `to` at
/// `switch_s` (none: `from` throughout).
fn run(files: &[&str], from: &str, switch: Option<(f64, &str)>) -> Vec<(f64, f64)> {
    let args = SimArgs {
        params_files: files.iter().map(|f| params_file(f)).collect(),
        sets: vec![format!("feed_controller.controller={from}")],
        at: switch.map(|(t, to)| vec![format!("{t}:feed_controller.controller={to}")]).unwrap_or_default(),
        duration_s: Some(3.5),
        ..SimArgs::default()
    };
    let mut sim = ClosedLoop::new(&SimSetup::from_args(&args).unwrap()).unwrap();
    (0..sim.steps_for(3.5)).map(|_| sim.step().output).map(|o| (o.command_v, (o.reference_m - o.position_m).abs() * 1e3)).collect()
}

fn check(files: &[&str], from: &str, to: &str) {
    let alone = [run(files, from, None), run(files, to, None)];
    let (mut worst_ratio, mut worst_step) = ((0.0f64, 0.0), (0.0f64, 0.0));
    for i in 0..250 {
        let switch_s = 2.0 + 0.002 * i as f64;
        let k = (switch_s * 1000.0).round() as usize;
        let switched = run(files, from, Some((switch_s, to)));
        let label = format!("{files:?} {from} → {to} at {switch_s:.3} s");
        assert!((switched[k].0 - switched[k - 1].0).abs() < 1e-9, "{label}: the command steps at the switch");
        let window = k..k + AFTER_STEPS;
        let peak = |v: &[(f64, f64)]| v[window.clone()].iter().map(|s| s.1).fold(0.0, f64::max);
        let ratio = peak(&switched) / peak(&alone[0]).max(peak(&alone[1]));
        assert!(ratio <= 1.1, "{label}: |r − y| peaks at {:.3} mm over the next second, {ratio:.2}× the laws' own", peak(&switched));
        assert!(switched[window.clone()].iter().all(|s| s.0.abs() < LIMIT_V), "{label}: saturates");
        let step = window.clone().map(|j| (switched[j].0 - switched[j - 1].0).abs()).fold(0.0, f64::max);
        if ratio > worst_ratio.0 {
            worst_ratio = (ratio, switch_s);
        }
        if step > worst_step.0 {
            worst_step = (step, switch_s);
        }
    }
    println!(
        "{files:?} {from} → {to}: worst |r − y| ratio {:.3} (switch at {:.3} s), largest command step {:.2} V (at {:.3} s)",
        worst_ratio.0, worst_ratio.1, worst_step.0, worst_step.1
    );
}

/// precision.yaml's least-squares MRAC taking over mid-stroke restarted at θ* with P(0): in 67 of
/// 500 instants its estimate ran off (c0 halved within 0.1 s), ±10 V and 35 mm off the sine.
#[test]
fn precision_yaml_switches_either_way_at_any_instant() {
    check(&["precision.yaml"], "pole_placement", "mrac");
    check(&["precision.yaml"], "mrac", "pole_placement");
}

#[test]
fn the_papers_design_switches_either_way_at_any_instant() {
    check(&[], "pole_placement", "mrac");
    check(&[], "mrac", "pole_placement");
}
