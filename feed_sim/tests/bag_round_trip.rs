//! A feed_sim run recorded with `--bag` and read back by feed_report (the code `feed_report BAG`
//! runs) reproduces feed_sim's own summary metrics exactly.

use feed_sim::bag::SimRecorder;
use feed_sim::{run, SimArgs, SimSetup};

#[test]
fn metrics_from_the_bag_equal_feed_sims_own() {
    let args = SimArgs {
        sets: vec!["feed_controller.controller=mrac".into()],
        at: vec!["1.5:feed_controller.controller=pole_placement".into()],
        duration_s: Some(3.0),
        ..SimArgs::default()
    };
    let setup = SimSetup::from_args(&args).unwrap();
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("feed_sim_round_trip");
    let _ = std::fs::remove_dir_all(&dir);
    let mut recorder = SimRecorder::create(&dir, &setup).unwrap();
    let sim = run(&setup, |step| recorder.record(step).unwrap()).unwrap();
    recorder.finish().unwrap();

    let from_bag = feed_report::bag::series_from_bag(&dir, None, setup.plant_params.f64("command_limit_v")).unwrap();
    assert_eq!(from_bag.series.len(), sim.series.len());
    let replayed = feed_report::Metrics::compute(&from_bag.series, feed_report::DEFAULT_WINDOW_S).unwrap();
    let mut own = serde_json::to_value(&sim.summary.metrics).unwrap();
    let mut replayed = serde_json::to_value(&replayed).unwrap();
    // The one thing a bag adds: loop latency from log times, which offline are the stamps (0 s).
    assert_eq!(replayed["latency_s"]["max_s"], 0.0);
    assert!(own["latency_s"].is_null());
    own.as_object_mut().unwrap().remove("latency_s");
    replayed.as_object_mut().unwrap().remove("latency_s");
    assert_eq!(own, replayed, "bag metrics differ from feed_sim's");
    assert_eq!(from_bag.controller, "pole_placement");
    assert_eq!(sim.summary.metrics.segments.len(), 2, "both phases are in the metrics");
}
